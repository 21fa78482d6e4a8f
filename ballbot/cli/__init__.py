"""The ``ballbot`` command: one module per subcommand, parts wired in ``compose``.

    ballbot sim run FILE [--seed N] [--report PATH] [--rrd PATH] [--lighting L]
                       [--hal direct|serial] [--link-corruption P]
                                                      run a scenario headless, write a report
                                                      (and a rerun recording: the viz extra)
    ballbot sim suite FILE_OR_DIR... [--report-dir D] [--lighting L]
                                                      run several, print a table
    ballbot sim snapshot FILE --out DIR               the stereo pair at t = 0, as PNG
    ballbot detect IMAGE_OR_DIR... [--calib FILE] [--tilt-deg T] [--json PATH] [--draw DIR]
                                                      line and ball detectors on image files
    ballbot plan --start X,Y,DEG (--goal X,Y,DEG | --ball X,Y) [--obstacle X,Y,R ...]
                 [--headings 8|16 | --mprim FILE [--allow-tight-turns]] [--tables DIR]
                 [--json PATH] [--png PATH]           plan on the court (exit 1: no path)

Exit status: 0 success, 1 a criterion failed, 2 bad input (a bad scenario file, a missing
extra). The twin (``sim``) is imported only inside the sim subcommands, so the rest of the
stack runs on the robot without MuJoCo.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ballbot.cli import detect, plan, sim
from ballbot.cli.args import glue_negative_values
from ballbot.cli.errors import EXIT_BAD_INPUT, CliError

SUBCOMMANDS = (sim, detect, plan)  # each adds its parsers with add_commands(subparsers)


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    parser = argparse.ArgumentParser(prog="ballbot", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    for module in SUBCOMMANDS:
        module.add_commands(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(glue_negative_values(argv))
    try:
        return args.func(args)
    except CliError as error:
        print(f"ballbot: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("ballbot: interrupted", file=sys.stderr)
        return 130
