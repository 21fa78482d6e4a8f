"""The ``ballbot`` command: the composition root that picks backends and wires the parts.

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
import dataclasses
import json
import math
import os
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ballbot.config import ConfigError
from ballbot.mission.script import ScriptedDriver
from ballbot.scenario import Lighting, Scenario, load_scenario
from ballbot.telemetry import Telemetry

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
DEFAULT_TABLES = Path("~/.cache/ballbot/planner")  # ballbot plan's one-time tables


def make_driver(scenario: Scenario, rng: Any, telemetry: Telemetry | None = None) -> Any:
    """The stack's driver for a scenario: its script, localizing if the scenario asks."""
    driver = ScriptedDriver(scenario.script)
    if not scenario.localization.enabled:
        return driver
    from ballbot.localization.localizer import Localizer  # noqa: PLC0415 - only when asked
    from ballbot.mission.localizing import LocalizingDriver  # noqa: PLC0415

    localizer = Localizer(
        scenario.robot.prior,
        rng,
        parked_at=scenario.robot.parked_at,
        particles=scenario.localization.particles,
        telemetry=telemetry,
    )
    return LocalizingDriver(driver, localizer)


# name -> constructor of the stack's driver for a scenario (more arrive with the autonomy).
DRIVERS: dict[str, Callable[..., Any]] = {"script": make_driver}  # (scenario, rng, telemetry)


class CliError(Exception):
    """Bad input the user can fix; printed as one line, exit status 2."""


def _import_sim() -> Any:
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


def _load(path: str) -> Scenario:
    try:
        return load_scenario(path)
    except ConfigError as error:
        raise CliError(str(error)) from None


class _ProgressLine:
    """Prints sim time and real-time factor to stderr while a run goes on."""

    def __init__(self, stream: Any = sys.stderr) -> None:
        self._stream = stream
        self._tty = hasattr(stream, "isatty") and stream.isatty()
        self._shown = False

    def __call__(self, progress: Any) -> None:
        line = (
            f"  sim {progress.sim_time_s:6.1f} / {progress.duration_s:.1f} s   "
            f"{progress.real_time_factor:5.1f}x real time"
        )
        self._stream.write(("\r" + line) if self._tty else (line + "\n"))
        self._stream.flush()
        self._shown = True

    def done(self) -> None:
        if self._shown and self._tty:
            self._stream.write("\n")


def _summary(report: dict[str, Any]) -> str:
    rtf = report["real_time_factor"]
    lines = [
        f"scenario  {report['scenario']}  (seed {report['seed']}, {report['source']})",
        f"result    {'PASS' if report['success'] else 'FAIL'}   sim {report['sim_time_s']:.1f} s"
        f"   wall {report['wall_time_s']:.1f} s   {rtf if rtf is not None else '-'}x real time",
    ]
    if report["metrics"]:
        width = max(len(name) for name in report["metrics"])
        lines.append("metrics")
        lines += [f"  {name:<{width}}  {_fmt(value)}" for name, value in report["metrics"].items()]
    if report["criteria"]:
        lines.append("criteria")
        lines += [
            f"  [{'pass' if c['passed'] else 'FAIL'}] {c['name']}  (got {_fmt(c['value'])})"
            for c in report["criteria"]
        ]
    pose = report["truth"]["final_pose"]
    lines.append(
        f"final     x {pose[0]:.3f} m  y {pose[1]:.3f} m  heading {math.degrees(pose[2]):.1f} deg"
    )
    return "\n".join(lines)


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.4g}"


def _write_json(path: Path, data: dict[str, Any]) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    except OSError as error:
        raise CliError(f"cannot write report {path}: {error.strerror}") from None


def _rerun_telemetry(path: Path) -> Any:
    """A rerun recording into ``path``, or a CliError that says how to get one."""
    try:
        from ballbot.telemetry.rerun_backend import RerunTelemetry  # noqa: PLC0415 - viz extra
    except ModuleNotFoundError as error:
        if error.name and error.name.split(".")[0] == "rerun":
            raise CliError(
                "--rrd needs the 'viz' extra (rerun-sdk is missing): pip install -e '.[viz]'"
            ) from None
        raise
    try:
        return RerunTelemetry(path)
    except (OSError, RuntimeError) as error:
        raise CliError(f"cannot write recording {path}: {error}") from None


def _run_one(
    path: str,
    args: argparse.Namespace,
    report_path: Path | None,
    quiet: bool,
    rrd_path: Path | None = None,
) -> dict:
    scenario = _load(path)  # a bad file is reported even where the twin is not installed
    if getattr(args, "lighting", None):
        court = dataclasses.replace(scenario.court, lighting=Lighting(args.lighting))
        scenario = dataclasses.replace(scenario, court=court)
    runner = _import_sim()
    hal = getattr(args, "hal", "direct")
    corruption = getattr(args, "link_corruption", None)
    try:
        scenario = runner.prepare_scenario(
            scenario, seed=args.seed, hal=hal, link_corruption=corruption
        )
    except ValueError as error:
        raise CliError(f"{path}: {error}: add --hal serial") from None
    progress = None if quiet else _ProgressLine()
    telemetry = _rerun_telemetry(rrd_path) if rrd_path is not None else None

    def driver(scenario: Scenario, rng: Any) -> Any:
        return DRIVERS["script"](scenario, rng, telemetry)

    try:
        result = runner.run_scenario(
            scenario, driver, hal=hal, progress=progress, telemetry=telemetry
        )
    except _twin_setup_errors() as error:
        raise CliError(str(error)) from None
    finally:
        if progress is not None:
            progress.done()
        if telemetry is not None:
            telemetry.close()
    report = result.report()
    if report_path is not None:
        _write_json(report_path, report)
    return report


def cmd_sim_run(args: argparse.Namespace) -> int:
    """Run one scenario; print its summary; write the report."""
    report = _run_one(
        args.file,
        args,
        Path(args.report) if args.report else None,
        args.quiet,
        Path(args.rrd) if args.rrd else None,
    )
    print(_summary(report))
    if args.report:
        print(f"report    {args.report}")
    if args.rrd:
        print(f"recording {args.rrd}  (view: rerun {args.rrd})")
    return EXIT_OK if report["success"] else EXIT_FAILED


def _scenario_files(paths: Sequence[str]) -> list[Path]:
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


def cmd_sim_suite(args: argparse.Namespace) -> int:
    """Run several scenarios and print one table row each."""
    files = _scenario_files(args.paths)
    for path in files:  # fail fast on a bad file, before minutes of simulation
        _load(str(path))
    rows = []
    for path in files:
        report_path = Path(args.report_dir) / f"{path.stem}.json" if args.report_dir else None
        report = _run_one(str(path), args, report_path, quiet=True)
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
    header = ("scenario", "result", "sim_s", "rtf", "failed criteria")
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    for row in [header, *rows]:
        print("  ".join(str(cell).ljust(width) for cell, width in zip(row, widths, strict=True)))
    return EXIT_OK if all(r[1] == "PASS" for r in rows) else EXIT_FAILED


def cmd_sim_snapshot(args: argparse.Namespace) -> int:
    """Write the left and right camera images at t = 0."""
    scenario = _load(args.file)
    _import_sim()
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


IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


def _image_files(paths: Sequence[str]) -> list[Path]:
    files: list[Path] = []
    for name in paths:
        path = Path(name)
        if path.is_dir():
            files += sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        else:
            files.append(path)  # a missing or unreadable file is reported when it is read
    return files


def _detection_json(detections: Any) -> dict[str, Any]:
    return {
        "balls": [
            {
                "box_xywh": list(b.box_xywh),
                "score": round(b.score, 4),
                "centre_px": [round(c, 2) for c in b.centre_px],
                "radius_px": round(b.radius_px, 2),
            }
            for b in detections.balls
        ],
        "lines": [[round(float(c), 1) for c in segment] for segment in detections.lines],
        "horizon_row": (
            None if detections.horizon_row is None else round(detections.horizon_row, 2)
        ),
    }


def cmd_detect(args: argparse.Namespace) -> int:
    """Run the detectors on image files; report each; skip the unreadable ones."""
    import cv2  # noqa: PLC0415 - only this command reads images

    from ballbot.hal.calibration_file import load_rig_calibration  # noqa: PLC0415
    from ballbot.perception.draw import draw_detections  # noqa: PLC0415
    from ballbot.perception.frame_detector import ImageSizeMismatch, detect_image  # noqa: PLC0415

    try:
        calibration = load_rig_calibration(args.calib) if args.calib else None
    except ConfigError as error:
        raise CliError(str(error)) from None
    results: dict[str, Any] = {}
    skipped = 0
    for path in _image_files(args.paths):
        image = cv2.imread(str(path), cv2.IMREAD_COLOR) if path.is_file() else None
        if image is None:
            print(f"ballbot: skipping {path}: not a readable image", file=sys.stderr)
            skipped += 1
            continue
        try:
            detections = detect_image(image, calibration, tilt_rad=math.radians(args.tilt_deg))
        except ImageSizeMismatch as error:
            print(f"ballbot: skipping {path}: {error}", file=sys.stderr)
            skipped += 1
            continue
        results[str(path)] = _detection_json(detections)
        print(f"{path}: {len(detections.balls)} balls, {len(detections.lines)} lines")
        if args.draw:
            out = Path(args.draw) / f"{path.stem}_detections.png"
            out.parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(out), draw_detections(image, detections))
    if args.json:
        _write_json(
            Path(args.json), {"calibration": args.calib, "images": results, "skipped": skipped}
        )
    if not results:
        raise CliError("no readable images among the inputs")
    return EXIT_OK


LIGHTING_HELP = "override the scenarios' lighting preset"


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    parser = argparse.ArgumentParser(prog="ballbot", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    sim = commands.add_parser("sim", help="run the digital twin").add_subparsers(
        dest="sim_command", required=True
    )

    run = sim.add_parser("run", help="run a scenario headless and judge it")
    run.add_argument("file", help="scenario file (TOML)")
    run.add_argument("--seed", type=_seed, help="override the scenario's seed")
    run.add_argument("--report", help="write the JSON report here")
    run.add_argument("--quiet", action="store_true", help="no progress line")
    run.add_argument(
        "--rrd",
        metavar="PATH",
        help="write a rerun recording here (the viz extra): court, poses, particles, the left "
        "image with detected and expected lines, errors over sim time",
    )
    run.add_argument("--lighting", choices=[m.value for m in Lighting], help=LIGHTING_HELP)
    run.add_argument(
        "--hal",
        choices=("direct", "serial"),
        default="direct",
        help="direct: SimRobot; serial: SerialRobot over a pty to the firmware emulator on "
        "the car (firmware in the loop)",
    )
    run.add_argument(
        "--link-corruption",
        type=_probability,
        metavar="P",
        help="flip a random bit in a fraction P of the bytes, both directions (--hal serial)",
    )
    run.set_defaults(func=cmd_sim_run)

    suite = sim.add_parser("suite", help="run several scenarios and print a table")
    suite.add_argument("paths", nargs="+", help="scenario files or directories")
    suite.add_argument("--seed", type=_seed, help="override every scenario's seed")
    suite.add_argument("--report-dir", help="write one JSON report per scenario here")
    suite.add_argument("--lighting", choices=[m.value for m in Lighting], help=LIGHTING_HELP)
    suite.set_defaults(func=cmd_sim_suite)

    snapshot = sim.add_parser("snapshot", help="write the stereo pair at t = 0 as PNG")
    snapshot.add_argument("file", help="scenario file (TOML)")
    snapshot.add_argument("--out", required=True, help="directory for left.png and right.png")
    snapshot.set_defaults(func=cmd_sim_snapshot)

    detect = commands.add_parser("detect", help="run the line and ball detectors on images")
    detect.add_argument("paths", nargs="+", help="image files (PNG/JPEG) or directories")
    detect.add_argument("--calib", help="rig calibration (OpenCV YAML, see ballbot sim snapshot)")
    detect.add_argument(
        "--tilt-deg",
        type=float,
        default=12.0,
        help="camera tilt for the calibrated path (default 12)",
    )
    detect.add_argument("--json", help="write detections here")
    detect.add_argument("--draw", help="write annotated images into this directory")
    detect.set_defaults(func=cmd_detect)

    plan = commands.add_parser("plan", help="plan a path on the court (state lattice, A*)")
    plan.add_argument(
        "--start", required=True, type=_numbers(3, "X,Y,THETA_DEG"), help="X,Y,THETA_DEG"
    )
    plan.add_argument("--goal", type=_numbers(3, "X,Y,THETA_DEG"), help="a pose: X,Y,THETA_DEG")
    plan.add_argument("--ball", type=_numbers(2, "X,Y"), help="or a ball to pick up: X,Y")
    plan.add_argument(
        "--obstacle",
        action="append",
        type=_numbers(3, "X,Y,R"),
        metavar="X,Y,R",
        help="a round obstacle (player, bag), metres; repeat for more",
    )
    plan.add_argument(
        "--headings",
        type=int,
        choices=(8, 16),
        default=None,
        help="lattice headings (default 8; 16 takes ~20 s and ~200 MB to set up)",
    )
    plan.add_argument("--mprim", help="motion primitives from an SBPL .mprim file")
    plan.add_argument(
        "--tables",
        metavar="DIR",
        help="keep the planner's one-time tables here, to read them back next time (default: "
        "$BALLBOT_TABLES, else ~/.cache/ballbot/planner; 'none': do not keep them)",
    )
    plan.add_argument(
        "--allow-tight-turns",
        action="store_true",
        help="plan with primitives tighter than the car's 0.7 m turning radius (to compare)",
    )
    plan.add_argument("--json", help="write the path and the search statistics here")
    plan.add_argument("--png", help="draw the court, the obstacles and the path here")
    plan.set_defaults(func=cmd_plan)
    return parser


def _numbers(count: int, what: str):
    """An argparse type: ``count`` comma-separated numbers."""

    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            values = ()
        if len(values) != count or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return values

    return parse


def _plan_json(result: Any, start: Any, goal: Any) -> dict[str, Any]:
    stats = result.stats
    out: dict[str, Any] = {
        "ok": result.ok,
        "failure": None
        if result.failure is None
        else {"kind": result.failure.kind.value, "message": result.failure.message},
        "start": [float(v) for v in start],
        "goal": {"poses": goal.poses.tolist(), "tolerance_m": goal.tolerance_m},
        "stats": {
            "expansions": stats.expansions,
            "generated": stats.generated,
            "edge_checks": stats.edge_checks,
            "swath_checks": stats.swath_checks,
            "time_ms": round(1e3 * stats.time_s, 3),
        },
        "path": None,
    }
    if result.path is not None:
        path = result.path
        out["path"] = {
            "length_m": round(path.length_m, 4),
            "cost": round(path.cost, 4),
            "poses": np.round(path.poses, 4).tolist(),
            "reverse": path.reverse.tolist(),
            "curvature": np.round(path.curvature, 5).tolist(),
        }
    return out


def cmd_plan(args: argparse.Namespace) -> int:
    """Plan on the court; print the result; write JSON and a PNG."""
    from ballbot.planning.costmap import Circle, CostMap  # noqa: PLC0415
    from ballbot.planning.draw import draw_plan  # noqa: PLC0415
    from ballbot.planning.planner import approach_ball, pose_goal  # noqa: PLC0415

    if (args.goal is None) == (args.ball is None):
        raise CliError("give exactly one of --goal X,Y,THETA_DEG and --ball X,Y")
    costmap = CostMap()
    for k, (x, y, r) in enumerate(args.obstacle or []):
        if r <= 0:
            raise CliError(f"--obstacle {x:g},{y:g},{r:g}: the radius must be positive")
        costmap.add(f"obstacle_{k}", Circle((x, y), r))
    if args.mprim and args.headings:
        raise CliError("--headings and --mprim: the primitive file sets the headings")
    planner = _planner(
        costmap, args.mprim, args.allow_tight_turns, args.headings or 8, _table_store(args.tables)
    )
    start = np.array([args.start[0], args.start[1], math.radians(args.start[2])])
    if args.goal is not None:
        goal = pose_goal(args.goal[0], args.goal[1], math.radians(args.goal[2]))
    else:
        goal = approach_ball((args.ball[0], args.ball[1]), lattice=planner.lattice)
    result = planner.plan(start, goal)
    report = _plan_json(result, start, goal)
    if result.ok:
        print(
            f"path      {result.path.length_m:.2f} m, cost {result.path.cost:.2f}, "
            f"{int(result.path.reverse.sum())} of {len(result.path.reverse)} steps reversing"
        )
    else:
        print(f"no path   {result.failure.kind.value}: {result.failure.message}")
    stats = report["stats"]
    print(f"search    {stats['expansions']} expansions, {stats['time_ms']:.1f} ms")
    if args.json:
        _write_json(Path(args.json), report)
        print(f"json      {args.json}")
    if args.png:
        _write_png(Path(args.png), draw_plan(costmap, [result.path], [start], [goal]))
        print(f"png       {args.png}")
    return EXIT_OK if result.ok else EXIT_FAILED


def _table_store(folder: str | None) -> Any:
    """Where ``ballbot plan`` keeps the planner's tables (None: nowhere)."""
    from ballbot.table_files import TableFiles  # noqa: PLC0415

    folder = folder or os.environ.get("BALLBOT_TABLES") or str(DEFAULT_TABLES)
    return None if folder == "none" else TableFiles(Path(folder).expanduser())


def _planner(
    costmap: Any,
    mprim: str | None,
    allow_tight_turns: bool = False,
    headings: int = 8,
    table_store: Any = None,
) -> Any:
    from ballbot.planning.mprim import MprimError, load_mprim  # noqa: PLC0415
    from ballbot.planning.planner import Planner, PlannerParams  # noqa: PLC0415
    from ballbot.planning.primitives import Lattice  # noqa: PLC0415

    lattice, primitives = Lattice(num_angles=headings), None
    if mprim:
        try:
            lattice, primitives = load_mprim(mprim)
        except MprimError as error:
            raise CliError(str(error)) from None
    try:
        return Planner(
            costmap,
            lattice,
            primitives,
            params=PlannerParams(allow_tight_turns=allow_tight_turns),
            table_store=table_store,
        )
    except ValueError as error:
        message = str(error).replace("set allow_tight_turns", "add --allow-tight-turns")
        raise CliError(f"{mprim}: {message}") from None


def _write_png(path: Path, image: Any) -> None:
    import cv2  # noqa: PLC0415

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        written = cv2.imwrite(str(path), image)
    except (OSError, cv2.error):
        written = False
    if not written:
        raise CliError(f"cannot write {path}")


def _probability(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {value:g}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"seed must be in [0, 2^32), got {value}")
    return value


COORDINATE_OPTIONS = ("--start", "--goal", "--ball", "--obstacle")


def _glue_negative_values(argv: Sequence[str]) -> list[str]:
    """``--start -3,-2,0`` as ``--start=-3,-2,0`` (argparse takes -3,... for an option)."""
    out: list[str] = []
    for token in argv:
        if out and out[-1] in COORDINATE_OPTIONS and re.match(r"-[\d.]", token):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(_glue_negative_values(argv))
    try:
        return args.func(args)
    except CliError as error:
        print(f"ballbot: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("ballbot: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
