"""``ballbot sim run | suite | snapshot``: scenarios in the twin, headless.

The twin (``sim``) is imported only inside these commands, so that the rest of the command runs
on the robot, where MuJoCo does not exist; without the ``sim`` extra they say how to get it.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ballbot.cli import sweep
from ballbot.cli.args import bounded, seed
from ballbot.cli.compose import make_driver, rerun_telemetry
from ballbot.cli.errors import EXIT_FAILED, EXIT_OK, CliError, setting_error
from ballbot.cli.output import ProgressLine, check_outputs, fmt, unique_names, write_json
from ballbot.cli.record import add_record_arguments, recorded
from ballbot.config import ConfigError, SettingError
from ballbot.hal.serial_robot import SerialLinkError
from ballbot.mission.brief import Brief
from ballbot.scenario import MAX_LINK_CORRUPTION, Lighting, Scenario, load_scenario
from ballbot.scenario.loader import HAL_NAMES

LIGHTING_HELP = "override the scenarios' lighting preset"
SNAPSHOT_FILES = ("left.png", "right.png", "calibration.yaml")  # what sim.snapshot writes
HAL_HELP = (
    "direct: SimRobot; serial: SerialRobot over a pty to the firmware emulator on the car "
    "(firmware in the loop); avr: the same to the C firmware's binary in simavr (make "
    "firmware); default: each scenario's [link] hal (direct unless it says)"
)


def import_sim() -> Any:
    """The twin's runner, or a CliError naming the missing extra."""
    try:
        import sim.runner  # noqa: PLC0415 - the twin is optional: import it only here
    except ModuleNotFoundError as error:
        if error.name in ("mujoco", "dm_control"):
            raise CliError(
                f"the sim commands need the 'sim' extra ({error.name} is missing): "
                "pip install -e '.[sim]'"
            ) from None
        raise
    return sim.runner


def _twin_setup_errors() -> tuple[type[Exception], ...]:
    """What the twin raises when it cannot start: missing models, no offscreen GL."""
    from sim.rendering import RenderingUnavailable  # noqa: PLC0415 - the twin is optional
    from sim.scene import ModelsNotFound  # noqa: PLC0415

    return (ModelsNotFound, RenderingUnavailable)


def load(path: str) -> Scenario:
    """A scenario file, or a CliError naming the file and the key."""
    try:
        return load_scenario(path)
    except ConfigError as error:
        raise CliError(str(error)) from None


def summary(report: dict[str, Any]) -> str:
    """A run's report for people: the result, metrics, criteria, final pose."""
    rtf = report["real_time_factor"]
    lines = [
        f"scenario  {report['scenario']}  (seed {report['seed']}, {report['source']})",
        f"result    {'PASS' if report['success'] else 'FAIL'}   sim {report['sim_time_s']:.1f} s"
        f"   wall {report['wall_time_s']:.1f} s   {rtf if rtf is not None else '-'}x real time",
    ]
    if report["metrics"]:
        width = max(len(name) for name in report["metrics"])
        lines.append("metrics")
        lines += [f"  {name:<{width}}  {fmt(value)}" for name, value in report["metrics"].items()]
    if report.get("failure"):
        lines.append(f"failure   {report['failure']}")
    if report["criteria"]:
        lines.append("criteria")
        lines += [
            f"  [{'pass' if c['passed'] else 'FAIL'}] {c['name']}  (got {fmt(c['value'])})"
            for c in report["criteria"]
        ]
    tracking = report.get("tracking")
    if tracking:
        note = tracking["note"]
        said = f": {note}" if note and note != tracking["status"] else ""
        lines.append(f"driver    {tracking['status']}{said}")
    pose = report["truth"]["final_pose"]
    lines.append(
        f"final     x {pose[0]:.3f} m  y {pose[1]:.3f} m  heading {math.degrees(pose[2]):.1f} deg"
    )
    return "\n".join(lines)


def run_one(
    path: str,
    args: argparse.Namespace,
    report_path: Path | None,
    quiet: bool,
    rrd_path: Path | None = None,
    record_path: Path | None = None,
) -> dict:
    """Run one scenario file with the command's overrides; its report (written if asked).

    ``record_path``: an MCAP recording of what the stack consumed and sent (``ballbot replay``).
    """
    scenario = load(path)  # a bad file is reported even where the twin is not installed
    if getattr(args, "lighting", None):
        court = dataclasses.replace(scenario.court, lighting=Lighting(args.lighting))
        scenario = dataclasses.replace(scenario, court=court)
    runner = import_sim()
    hal = getattr(args, "hal", None)
    corruption = getattr(args, "link_corruption", None)
    try:
        scenario = runner.prepare_scenario(
            scenario, seed=args.seed, hal=hal, link_corruption=corruption
        )
        hal = scenario.link.hal
    except SettingError as error:
        raise setting_error(error, path) from None
    check_outputs([Path(path)], [report_path, rrd_path, record_path])
    progress = None if quiet else ProgressLine()
    telemetry = rerun_telemetry(rrd_path) if rrd_path is not None else None

    def driver(brief: Brief, rng: Any) -> Any:
        return make_driver(brief, rng, telemetry)

    compression = getattr(args, "record_compression", None) or "none"
    stack = {"start_s": 0.0}
    driver, recorder = recorded(driver, record_path, compression, source="sim", stack=stack)
    finished = False
    try:
        result = runner.run_scenario(
            scenario, driver, hal=hal, progress=progress, telemetry=telemetry
        )
        finished = True
    except _twin_setup_errors() as error:
        raise CliError(str(error)) from None
    except SerialLinkError as error:  # the link to the twin's firmware could not be set up
        raise CliError(f"{path}: {type(error).__name__}: {error}") from None
    finally:
        if progress is not None:
            progress.done()
        if telemetry is not None:
            telemetry.close(keep=finished)  # an abandoned run leaves the old recording
        if recorder is not None:
            recorder.close()  # what was recorded stays: a replay reads up to where it ended
    report = result.report()
    if report_path is not None:
        write_json(report_path, report)
    return report


def cmd_run(args: argparse.Namespace) -> int:
    """Run one scenario; print its summary; write the report."""
    report = run_one(
        args.file,
        args,
        Path(args.report) if args.report is not None else None,
        args.quiet,
        Path(args.rrd) if args.rrd is not None else None,
        Path(args.record) if args.record is not None else None,
    )
    print(summary(report))
    if args.report:
        print(f"report    {args.report}")
    if args.rrd:
        print(f"recording {args.rrd}  (view: rerun {args.rrd})")
    if args.record:
        print(f"log       {args.record}  (check: ballbot replay {args.record})")
    return EXIT_OK if report["success"] else EXIT_FAILED


def scenario_files(paths: Sequence[str]) -> list[Path]:
    """The scenario files named, directories expanded to their ``*.toml``."""
    files: list[Path] = []
    for name in paths:
        path = Path(name)
        if path.is_dir():
            files += sorted(path.glob("*.toml"))
        elif path.is_file():
            files.append(path)
        else:
            raise CliError(f"{name}: no such scenario file or directory")
    if not files:
        raise CliError(f"no scenario files (*.toml) in {', '.join(paths)}")
    return files


def _table(rows: list[tuple[str, ...]]) -> str:
    header = ("scenario", "result", "sim_s", "rtf", "failed criteria")
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    return "\n".join(
        "  ".join(str(cell).ljust(width) for cell, width in zip(row, widths, strict=True))
        for row in [header, *rows]
    )


def cmd_suite(args: argparse.Namespace) -> int:
    """Run several scenarios and print one table row each."""
    files = scenario_files(args.paths)
    for path in files:  # fail fast on a bad file, before minutes of simulation
        load(str(path))
    reports = (
        [Path(args.report_dir) / name for name in unique_names(files, ".json")]
        if args.report_dir
        else [None] * len(files)
    )
    check_outputs(files, reports)
    rows = []
    for path, report_path in zip(files, reports, strict=True):
        report = run_one(str(path), args, report_path, quiet=True)
        failed = [c["name"] for c in report["criteria"] if not c["passed"]]
        rows.append(
            (
                report["scenario"],
                "PASS" if report["success"] else "FAIL",
                f"{report['sim_time_s']:.1f}",
                f"{report['real_time_factor']}",
                "; ".join(failed),
            )
        )
        print(f"{rows[-1][0]:<22} {rows[-1][1]}", file=sys.stderr)
    print(_table(rows))
    return EXIT_OK if all(r[1] == "PASS" for r in rows) else EXIT_FAILED


def cmd_snapshot(args: argparse.Namespace) -> int:
    """Write the left and right camera images at t = 0."""
    scenario = load(args.file)
    out = Path(args.out)
    check_outputs([Path(args.file)], [out / name for name in SNAPSHOT_FILES])
    import_sim()
    from sim.snapshot import write_snapshot  # noqa: PLC0415 - part of the optional twin

    try:
        paths = write_snapshot(scenario, Path(args.out))
    except _twin_setup_errors() as error:
        raise CliError(str(error)) from None
    except OSError as error:
        raise CliError(f"cannot write snapshot to {args.out}: {error.strerror}") from None
    for path in paths:
        print(path)
    return EXIT_OK


def add_commands(commands: Any) -> None:
    """``ballbot sim ...`` on the command's subparsers."""
    sim = commands.add_parser("sim", help="run the digital twin").add_subparsers(
        dest="sim_command", required=True
    )
    run = sim.add_parser("run", help="run a scenario headless and judge it")
    run.add_argument("file", help="scenario file (TOML)")
    run.add_argument("--seed", type=seed, help="override the scenario's seed")
    run.add_argument("--report", help="write the JSON report here")
    run.add_argument("--quiet", action="store_true", help="no progress line")
    run.add_argument(
        "--rrd",
        metavar="PATH",
        help="write a rerun recording here (the viz extra): court, poses, particles, the left "
        "image with detected and expected lines, errors over sim time",
    )
    add_record_arguments(run)
    run.add_argument("--lighting", choices=[m.value for m in Lighting], help=LIGHTING_HELP)
    run.add_argument("--hal", choices=HAL_NAMES, default=None, help=HAL_HELP)
    run.add_argument(
        "--link-corruption",
        type=bounded(0.0, MAX_LINK_CORRUPTION),
        metavar="P",
        help="flip a random bit in a fraction P of the bytes, both directions (--hal serial, avr; "
        f"at most {MAX_LINK_CORRUPTION:g}: beyond it the link cannot even handshake)",
    )
    run.set_defaults(func=cmd_run)

    suite = sim.add_parser("suite", help="run several scenarios and print a table")
    suite.add_argument("paths", nargs="+", help="scenario files or directories")
    suite.add_argument("--seed", type=seed, help="override every scenario's seed")
    suite.add_argument("--report-dir", help="write one JSON report per scenario here")
    suite.add_argument("--lighting", choices=[m.value for m in Lighting], help=LIGHTING_HELP)
    suite.add_argument("--hal", choices=HAL_NAMES, default=None, help=HAL_HELP)
    suite.set_defaults(func=cmd_suite)

    snapshot = sim.add_parser("snapshot", help="write the stereo pair at t = 0 as PNG")
    snapshot.add_argument("file", help="scenario file (TOML)")
    snapshot.add_argument("--out", required=True, help="directory for left.png and right.png")
    snapshot.set_defaults(func=cmd_snapshot)

    sweep.add_commands(sim)
