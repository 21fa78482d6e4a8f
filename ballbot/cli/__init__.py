"""The ``ballbot`` command: one module per subcommand, parts wired in ``compose``.

    ballbot sim run FILE [--seed N] [--report PATH] [--rrd PATH] [--lighting L]
                       [--hal direct|serial] [--link-corruption P] [--record FILE.mcap]
                                                      run a scenario headless, write a report
                                                      (and a rerun recording: the viz extra;
                                                      an MCAP log of the stack's HAL traffic)
    ballbot sim suite FILE_OR_DIR... [--report-dir D] [--lighting L] [--hal direct|serial]
                                                      run several, print a table
    ballbot sim snapshot FILE --out DIR               the stereo pair at t = 0, as PNG
    ballbot replay FILE.mcap [--report PATH] [--rrd PATH]
                                                      a recorded run through a fresh stack:
                                                      identical commands, or the first
                                                      divergence (exit 1)
    ballbot robot run CONFIG [--port PATH] [--duration S] [--record FILE.mcap]
                                                      the config's driver on the real robot
                                                      until Ctrl-C or SIGTERM (docs/deploy.md)
    ballbot robot check CONFIG [--port PATH] [--seconds S]
                                                      preflight: every device opened and
                                                      measured (exit 1: a problem)
    ballbot detect IMAGE_OR_DIR... [--calib FILE] [--tilt-deg T] [--json PATH] [--draw DIR]
                                                      line and ball detectors on image files
    ballbot plan --start X,Y,DEG (--goal X,Y,DEG | --ball X,Y) [--obstacle X,Y,R ...]
                 [--goal-tolerance-m M] [--goal-tolerance-deg D]
                 [--headings 8|16 | --mprim FILE [--allow-tight-turns]] [--tables DIR]
                 [--json PATH] [--png PATH]           plan on the court (exit 1: no path)
    ballbot calibrate stereo DIR --board COLSxROWS --square-mm S --out FILE.yaml
                                                      the stereo rig's calibration from
                                                      chessboard photos in DIR/left, DIR/right

Exit status: 0 success, 1 a criterion failed (or no path), 2 bad input (a bad scenario file, a
missing extra, an output that would overwrite an input), 3 an unexpected error (a bug), said
in one line; ``--debug`` (before the subcommand) shows its traceback. The twin (``sim``) is
imported only inside the sim subcommands, so the rest of the stack runs on the robot without
MuJoCo.
"""

from __future__ import annotations

import argparse
import os
import select
import sys
import traceback
from collections.abc import Sequence
from typing import NoReturn

from ballbot.cli import calibrate, detect, plan, replay, robot, sim
from ballbot.cli.args import glue_negative_values
from ballbot.cli.errors import EXIT_BAD_INPUT, EXIT_BROKEN_PIPE, EXIT_BUG, CliError

SUBCOMMANDS = (sim, replay, robot, detect, plan, calibrate)  # each: add_commands(subparsers)


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, as every other error of the command.

    Its subcommands' parsers are of the same class (argparse makes them so).
    """

    def error(self, message: str) -> NoReturn:
        """Print ``ballbot: <command>: <message>`` and exit with status 2."""
        command = self.prog.removeprefix("ballbot").strip()
        where = f"{command}: " if command else ""
        self.exit(EXIT_BAD_INPUT, f"ballbot: {where}{message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    parser = OneLineParser(prog="ballbot", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an unexpected error"
    )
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
    except BrokenPipeError as error:
        if _stdout_gone():  # the reader went away (``| head``): nothing more to say to it
            return EXIT_BROKEN_PIPE
        return _bug(error, args.debug)
    except Exception as error:  # noqa: BLE001 - a bug: one line, the traceback on request
        return _bug(error, args.debug)


def _bug(error: BaseException, debug: bool) -> int:
    """Say an unexpected error in one line (its traceback too with ``--debug``)."""
    if debug:
        traceback.print_exception(error)
    where = traceback.extract_tb(error.__traceback__)[-1]
    hint = "please report it" if debug else "re-run with --debug for the traceback"
    print(
        f"ballbot: unexpected error: {type(error).__name__}: {' '.join(str(error).split())} "
        f"(at {os.path.basename(where.filename)}:{where.lineno}; {hint})",
        file=sys.stderr,
    )
    return EXIT_BUG


def _stdout_gone() -> bool:
    """Whether stdout is a pipe whose reader has gone (poll says POLLERR).

    If so stdout is pointed at /dev/null, so that the interpreter's final flush does not fail
    again. A broken pipe elsewhere (a serial pty) is not this: it is a bug, said as one.
    """
    try:
        fd = sys.stdout.fileno()
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        gone = any(mask & select.POLLERR for _, mask in poller.poll(0))
    except (OSError, ValueError):
        return False
    if gone:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, fd)
        os.close(devnull)
    return gone
