"""``ballbot robot run | check CONFIG.toml``: the stack on the real robot, and its preflight.

``run`` assembles the robot from its config (``robot_config``) and runs the stack on it
(``robot_runtime``) until Ctrl-C or SIGTERM; ``check`` opens every device and measures it
(``robot_check``). A device that is missing, busy or refuses the mode is said in one line
(exit 2 for ``run``; a FAIL row and exit 1 for ``check``). Nothing here imports the twin.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ballbot.cli.args import bounded
from ballbot.cli.errors import EXIT_FAILED, EXIT_OK, CliError, setting_error
from ballbot.cli.output import check_outputs
from ballbot.cli.record import add_record_arguments
from ballbot.cli.robot_check import run_checks, table
from ballbot.cli.robot_config import RobotConfig, load_robot_config, with_port
from ballbot.cli.robot_runtime import RunSummary, default_record_path, run_robot
from ballbot.cli.systemd_notify import SystemdNotifier
from ballbot.config import ConfigError, SettingError
from ballbot.hal.serial_robot import SerialLinkError
from ballbot.hal.stereo_capture import CameraError

MAX_DURATION_S = 24 * 3600.0
PORT_HELP = "the base controller's serial port instead of the config's [base] port (a pty, say)"


def load(args: argparse.Namespace) -> RobotConfig:
    """The config named on the command line (with ``--port``), or a CliError naming the key."""
    try:
        return with_port(load_robot_config(args.config), args.port)
    except ConfigError as error:
        raise CliError(str(error)) from None


def summary(run: RunSummary, record_path: Path | None) -> list[str]:
    """The run's last lines: why it stopped, what it saw, the link's trouble."""
    link = run.link
    lines = [
        f"stopped   by {run.stopped_by} after {run.duration_s:.1f} s: car stopped, port, "
        "cameras closed",
        f"events    {run.odometry} odometry, {run.frames} stereo frames",
        f"link      {link.frames_sent} frames sent, {link.frames_received} received, "
        f"{link.dropped_crc + link.dropped_framing} broken, {link.lost} lost, "
        f"{link.reconnects} reconnects, {link.firmware_resets} firmware resets",
    ]
    cameras = link.cameras
    if cameras:
        lines.append(
            f"cameras   {cameras['pairs']} pairs, {cameras['skipped']} skipped, "
            f"dropped {cameras['left_dropped']}/{cameras['right_dropped']}, "
            f"stalls {cameras['left_stalls']}/{cameras['right_stalls']} (left/right)"
        )
    if record_path is not None:
        lines.append(f"log       {record_path}  (check: ballbot replay {record_path})")
    return lines


def cmd_run(args: argparse.Namespace) -> int:
    """Run the stack on the robot until a signal (or ``--duration``)."""
    config = load(args)
    record_path = Path(args.record) if args.record else default_record_path(config)
    check_outputs([Path(args.config)], [record_path])
    compression = args.record_compression or config.record.compression
    try:
        run = run_robot(
            config,
            record_path=record_path,
            compression=compression,
            duration_s=args.duration,
            notifier=SystemdNotifier.from_environ(),
            say=lambda line: print(line, flush=True),
        )
    except (ConfigError, CameraError, SerialLinkError) as error:
        raise CliError(f"{args.config}: {error}") from None
    except SettingError as error:
        raise setting_error(error, args.config) from None
    for line in summary(run, record_path):
        print(line)
    return EXIT_OK


def cmd_check(args: argparse.Namespace) -> int:
    """Open every device, measure it, print the table; exit 1 on any problem."""
    config = load(args)
    rows = run_checks(config, seconds=args.seconds)
    for line in table(rows):
        print(line)
    failed = [row.check for row in rows if not row.ok]
    if failed:
        print(f"robot check: {len(failed)} problem(s): {', '.join(failed)}")
        return EXIT_FAILED
    print(f"robot check: all {len(rows)} checks passed")
    return EXIT_OK


def add_commands(commands: Any) -> None:
    """``ballbot robot ...`` on the command's subparsers."""
    robot = commands.add_parser("robot", help="run the stack on the real robot").add_subparsers(
        dest="robot_command", required=True
    )
    run = robot.add_parser("run", help="run the config's driver on the robot until stopped")
    run.add_argument("config", help="robot config (TOML; deploy/examples/robot.toml)")
    run.add_argument("--port", help=PORT_HELP)
    run.add_argument(
        "--duration",
        type=bounded(0.0, MAX_DURATION_S),
        metavar="S",
        help="stop after S seconds (default: run until Ctrl-C or SIGTERM)",
    )
    add_record_arguments(run)
    run.set_defaults(func=cmd_run)

    check = robot.add_parser("check", help="preflight: open every device and measure it")
    check.add_argument("config", help="robot config (TOML)")
    check.add_argument("--port", help=PORT_HELP)
    check.add_argument(
        "--seconds",
        type=bounded(0.5, 60.0),
        default=2.0,
        metavar="S",
        help="measure the cameras' rates over S seconds (default 2)",
    )
    check.set_defaults(func=cmd_check)
