"""``ballbot replay FILE.mcap``: a recorded run fed to a fresh stack, its commands checked.

The recording (``--record`` on ``sim run`` and ``robot run``) says what the stack was made
from; the stack is made again the same way (``compose.stack_driver``) and run in the same loop
over a ``ReplayRobot``, which hands it each recorded event on the recorded clock and compares
every command it sends with the recorded one, to the bit. Exit 0: identical; 1: diverged (the
first divergence is said: time, event, both commands); 2: not a recording.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ballbot.cli.compose import rerun_telemetry, stack_driver
from ballbot.cli.errors import EXIT_FAILED, EXIT_OK, CliError, setting_error
from ballbot.cli.output import check_outputs, write_json
from ballbot.config import SettingError
from ballbot.mission.driver import run_driver
from ballbot.mission.replay import ReplayRobot, replay_generator
from ballbot.telemetry.run_log import RunLog, RunLogError, read_run_log
from ballbot.telemetry.value_codec import ValueCodecError

REPLAY_POLL_S = 1.0  # the loop's wait, unused: a replayed poll never waits


def read(path: str) -> RunLog:
    """A recording, or a CliError naming the file."""
    try:
        return read_run_log(path)
    except (RunLogError, ValueCodecError) as error:
        raise CliError(str(error)) from None
    except OSError as error:
        raise CliError(f"cannot read {path}: {error.strerror or error}") from None


def replay(log: RunLog, telemetry: Any = None) -> tuple[ReplayRobot, dict[str, Any]]:
    """Replay ``log`` through a fresh stack; the robot (its divergence) and a report.

    Raises:
        RunLogError: the recording cannot be replayed (no rig, an unknown generator).
        SettingError: its brief names a driver this version does not have.
    """
    robot = ReplayRobot(log)
    rng = replay_generator(log.run["rng_state"])
    driver = stack_driver(log.run["brief"], rng, telemetry, log.run["stack"])
    run_driver(robot, driver, poll_s=REPLAY_POLL_S, should_stop=robot.finished)
    divergence = robot.divergence
    report = {
        "result": "identical" if divergence is None else "diverged",
        "source": log.run["source"],
        "complete_file": log.complete,
        "polls": robot.polls,
        "events": robot.events,
        "commands": robot.commands,
        "divergence": None
        if divergence is None
        else {
            "t_s": divergence.t_s,
            "poll": divergence.poll,
            "event": divergence.event,
            "recorded": divergence.recorded,
            "replayed": divergence.replayed,
        },
    }
    return robot, report


def cmd_replay(args: argparse.Namespace) -> int:
    """Replay one recording; say identical or the first divergence; write the report."""
    report_path = Path(args.report) if args.report else None
    rrd_path = Path(args.rrd) if args.rrd else None
    check_outputs([Path(args.file)], [report_path, rrd_path])
    log = read(args.file)
    telemetry = rerun_telemetry(rrd_path) if rrd_path is not None else None
    try:
        robot, report = replay(log, telemetry)
    except RunLogError as error:
        raise CliError(f"{args.file}: {error}") from None
    except SettingError as error:
        raise setting_error(error, args.file) from None
    finally:
        if telemetry is not None:
            telemetry.close(keep=True)
    cut = "" if log.complete else " (the file was cut off: replayed up to its last whole poll)"
    if robot.divergence is None:
        print(
            f"identical: {report['polls']} polls, {report['events']} events, "
            f"{report['commands']} commands the same to the bit{cut}"
        )
    else:
        print(f"{robot.divergence.said()}{cut}")
    if report_path is not None:
        write_json(report_path, {"recording": args.file, **report})
    return EXIT_OK if robot.divergence is None else EXIT_FAILED


def add_commands(commands: Any) -> None:
    """``ballbot replay`` on the command's subparsers."""
    parser = commands.add_parser(
        "replay", help="feed a recorded run to a fresh stack and check its commands to the bit"
    )
    parser.add_argument("file", help="a recording (.mcap) from sim run --record or robot run")
    parser.add_argument("--report", help="write the JSON report here")
    parser.add_argument("--rrd", metavar="PATH", help="a rerun recording of the replayed stack")
    parser.set_defaults(func=cmd_replay)
