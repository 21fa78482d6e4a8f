"""The robot side's cost per camera frame, the recorder's share of a core, and the PandaBoard's.

    python benchmarks/robot_runtime.py --json out/bench/robot_runtime.json [--recording F]

Everything runs on one core of this machine (BLAS threads 1, OpenCV threads 1), on the frames
and odometry of a twin run: Fig. 8a's goto (parked start, the filter, the planner, Stanley,
the cameras), recorded here with ``ballbot sim run --record`` for ``--seconds`` (6) unless
``--recording`` names one (then no MuJoCo is needed: this is how it runs under emulation).

- ``stage``: the median over every frame (``--repeats`` passes) of each stage, by the stack's
  own functions: capture (``StereoCapture`` over two folders of the frames' PNGs: decoding and
  pairing; a V4L2 camera hands decoded frames instead) and pairing alone (``StereoPairer``);
  the court lines (``line_mask``, ``lines_in_mask``); the ball detector (``BallSighter``);
  the localizer's frame update (lines, foreground, MCL with 200 particles: ``Localizer``);
  stereo obstacles (``ObstacleDetector``); control per frame (the goto driver's odometry
  handling, at the odometry's rate over the camera's).
- ``stack``: the whole stack as composed (``compose.stack_driver``), replayed over the
  recording with each ``on_event`` and ``on_tick`` timed: median and 95th percentile per
  frame, per odometry event, and its share of a core at the recording's rates.
- ``recorder``: ``RunRecorder`` writing the recording's events, ticks and commands again: its
  cost per second of run, as % of a core, in all (``core_pct``) and split between the loop's
  thread (``loop_core_pct``: building the messages, copying the images) and the worker that
  encodes and writes them behind it (``worker_core_pct``), and per stereo frame, the loop's
  (``frame_ms``) and the worker's (``worker_frame_ms``, its whole time over the frames);
  ``recorder_alone``: the recorder by itself over the recording's events, each call writing
  before it returns (the baseline, ``in_place_*``) and behind the loop (``behind_*``), in the
  same process, and the ratio of the loop's shares (``loop_ratio``).
- ``pandaboard``: an estimate, each stage times ``SLOWDOWN`` (see ``pandaboard``).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, before numpy loads a BLAS

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from report import print_table, write_json  # noqa: E402

from ballbot.cli.compose import stack_driver  # noqa: E402
from ballbot.hal.messages import Odometry, StereoFrame  # noqa: E402
from ballbot.hal.stereo_capture import CameraMode, StereoCapture, open_camera  # noqa: E402
from ballbot.hal.stereo_pairing import PairingParams, StereoPairer  # noqa: E402
from ballbot.localization.localizer import Localizer, UpdatePolicy  # noqa: E402
from ballbot.mission.driver import run_driver  # noqa: E402
from ballbot.mission.recording import RecordingDriver  # noqa: E402
from ballbot.mission.replay import ReplayRobot, replay_generator  # noqa: E402
from ballbot.perception.ball_sighting import BallSighter  # noqa: E402
from ballbot.perception.court_lines import (  # noqa: E402
    LineDetectorParams,
    line_mask,
    lines_in_mask,
    search_first_row,
)
from ballbot.perception.obstacles import ObstacleDetector, ObstacleParams  # noqa: E402
from ballbot.telemetry.run_log import RunLog, RunRecorder, read_run_log  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CAMERA_HZ = 15.0  # the stack's frame rate (the PS Eyes run faster; pairs are handed on at 15)
FRAME_BUDGET_MS = 1e3 / CAMERA_HZ
# The PandaBoard against one core here. ARM rates the Cortex-A9 at 2.5 DMIPS/MHz: 3000 DMIPS a
# core at the PandaBoard ES's 1.2 GHz (OMAP4460; the paper's board, an OMAP4430, ran at 1 GHz).
# Issue 19 puts the board at some ten times slower than this machine; the paper's own figure
# (80 ms an observation update for 200 particles on the board, §IV-C) sets no factor, its code
# being another. 10 is the estimate; the emulated run (scripts/armhf_check.sh) is reported
# beside it, measured, as a bound on what is only slow under emulation (NEON, OpenCV).
SLOWDOWN = 10.0
TARGETS = {
    "stage.pipeline_ms": ("<=", round(FRAME_BUDGET_MS / 2, 1)),
    "stack.frame_core_pct": ("<=", 50.0),
    "recorder.core_pct": ("<", 5.0),
    "pandaboard.pipeline_ms": ("<=", round(FRAME_BUDGET_MS, 1)),
}


def median_ms(times_s: list[float]) -> float:
    return round(float(np.median(times_s)) * 1e3, 3)


def timed(fn: Callable[[], Any], times: list[float]) -> Any:
    """Call ``fn``, appending the CPU time it took (s) to ``times``; its result.

    The calling thread's CPU time, not wall time: on a shared machine others' work would count
    otherwise; with one BLAS and one OpenCV thread it is the cost on one core. Not the
    process's either: the recorder's worker thread encodes beside the stack.
    """
    t0 = time.thread_time()
    out = fn()
    times.append(time.thread_time() - t0)
    return out


def record_twin_run(seconds: float, folder: Path) -> Path:
    """Fig. 8a's goto for ``seconds`` in the twin, recorded (needs the sim extra)."""
    from ballbot.cli import main

    text = (ROOT / "scenarios" / "track_fig8a.toml").read_text()
    scenario = folder / "fig8a.toml"
    scenario.write_text(text.replace("duration_s = 16.0", f"duration_s = {seconds}", 1))
    path = folder / "fig8a.mcap"
    main(["sim", "run", str(scenario), "--quiet", "--record", str(path)])
    return path


class _ManualClock:
    """A HAL clock the benchmark moves."""

    def __init__(self) -> None:
        self.t_s = 0.0

    def now_s(self) -> float:
        return self.t_s


def capture_costs(frames: list[StereoFrame], log: RunLog) -> dict[str, float]:
    """Per pair: ``StereoCapture`` over two image folders, and its pairer alone."""
    height, width = frames[0].left.shape[:2]
    mode = CameraMode(width_px=width, height_px=height, rate_hz=CAMERA_HZ)
    with tempfile.TemporaryDirectory() as tmp:
        for side in ("left", "right"):
            (Path(tmp) / side).mkdir()
            for k, frame in enumerate(frames):
                cv2.imwrite(str(Path(tmp) / side / f"{k:06d}.png"), getattr(frame, side))
        clock, times = _ManualClock(), []
        cameras = tuple(open_camera(s, str(Path(tmp) / s), mode, clock) for s in ("left", "right"))
        capture = StereoCapture(cameras, log.calibration, clock)
        pairs = 0
        for k in range(len(frames) + 2):
            clock.t_s = (k + 0.5) / CAMERA_HZ
            pairs += len(timed(capture.poll, times))
        capture.close()
    pairer, pair_times = StereoPairer(PairingParams(rate_hz=CAMERA_HZ)), []
    pairer.start(0.0)

    def pair(k: int, frame: StereoFrame) -> list:
        pairer.add("left", k / CAMERA_HZ, frame.left)
        pairer.add("right", k / CAMERA_HZ + 0.003, frame.right)
        return pairer.pairs((k + 0.5) / CAMERA_HZ)

    for k, frame in enumerate(frames):
        timed(lambda k=k, frame=frame: pair(k, frame), pair_times)
    return {
        "capture_files_ms": round(sum(times) / max(pairs, 1) * 1e3, 3),
        "pairing_ms": median_ms(pair_times),
    }


def _odometry_per_frame(log: RunLog) -> float:
    odometry = [e for e in log.items if isinstance(e, Odometry)]
    frames = [e for e in log.items if isinstance(e, StereoFrame)]
    return len(odometry) / max(len(frames), 1)


def perception_costs(frames: list[StereoFrame], log: RunLog, repeats: int) -> dict[str, float]:
    """Per frame: court lines, balls, obstacles, each by the stack's own function."""
    rig, params = log.calibration, LineDetectorParams()
    first = search_first_row(params, rig.left.height_px * 0.35)
    sighter, detector = BallSighter(), ObstacleDetector(rig, ObstacleParams())
    pose = np.array([-9.0, -3.0, 0.0])
    lines, balls, obstacles = [], [], []
    for _ in range(repeats):
        for f in frames:
            timed(lambda f=f: lines_in_mask(line_mask(f.left, params, first), params), lines)
            timed(lambda f=f: sighter.sight(f, rig), balls)
            timed(
                lambda f=f: detector.detect(
                    f.left, f.right, f.pan_rad, f.tilt_rad, pose_court=pose
                ),
                obstacles,
            )
    return {
        "lines_ms": median_ms(lines),
        "balls_ms": median_ms(balls),
        "obstacles_ms": median_ms(obstacles),
    }


def localizer_costs(log: RunLog, repeats: int) -> dict[str, float]:
    """Per frame: the localizer's update (lines, foreground, MCL with 200 particles)."""
    brief = log.run["brief"]
    always = UpdatePolicy(min_distance_m=0.0, min_turn_rad=0.0, stationary_s=0.0)
    times: list[float] = []
    for seed in range(repeats):
        localizer = Localizer(
            brief.prior,
            np.random.default_rng(seed),
            parked_at=brief.parked_at,
            prior_spread=brief.prior_spread,
            particles=200,
            policy=always,
        )
        for event in log.items:
            if isinstance(event, StereoFrame):
                timed(lambda e=event, m=localizer: m.on_event(e, log.calibration), times)
            elif isinstance(event, Odometry):
                localizer.on_event(event, log.calibration)
    return {"mcl_update_ms": median_ms(times), "mcl_particles": 200}


class _TimedDriver:
    """A driver whose every ``on_event`` and ``on_tick`` is timed, by the event's kind."""

    def __init__(self, driver: Any) -> None:
        self._driver = driver
        self.times: dict[str, list[float]] = {"frame": [], "odometry": [], "tick": []}

    def __getattr__(self, name: str) -> Any:
        return getattr(self._driver, name)

    @property
    def last_command(self) -> Any:
        return self._driver.last_command

    def on_event(self, event: Any, robot: Any) -> None:
        kind = "frame" if isinstance(event, StereoFrame) else "odometry"
        timed(lambda: self._driver.on_event(event, robot), self.times[kind])

    def on_tick(self, now_s: float, robot: Any) -> None:
        timed(lambda: self._driver.on_tick(now_s, robot), self.times["tick"])


class _TimedRecorder(RunRecorder):
    """A recorder whose every write is timed: per stereo frame, and in all."""

    def __init__(self, path: Path, compression: str, behind: bool = True) -> None:
        super().__init__(path, compression=compression, behind=behind)
        self.frame_s: list[float] = []
        self.total_s = 0.0

    def _timed(self, call: Callable[[], None]) -> float:
        t0 = time.thread_time()
        call()
        spent = time.thread_time() - t0
        self.total_s += spent
        return spent

    def event(self, event: Any) -> None:
        spent = self._timed(lambda: super(_TimedRecorder, self).event(event))
        if isinstance(event, StereoFrame):
            self.frame_s.append(spent)

    def tick(self, t_s: float, poll: int) -> None:
        self._timed(lambda: super(_TimedRecorder, self).tick(t_s, poll))

    def drive(self, *args: Any) -> None:
        self._timed(lambda: super(_TimedRecorder, self).drive(*args))

    def mount(self, *args: Any) -> None:
        self._timed(lambda: super(_TimedRecorder, self).mount(*args))

    def estimates(self, *args: Any) -> None:
        self._timed(lambda: super(_TimedRecorder, self).estimates(*args))

    def mission(self, *args: Any) -> None:
        self._timed(lambda: super(_TimedRecorder, self).mission(*args))


def _span_s(log: RunLog) -> float:
    times = [e.t_s for e in log.items if isinstance(e, Odometry | StereoFrame)]
    return max(times) - min(times)


def replay_costs(log: RunLog, compression: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The composed stack replayed over the recording, each call timed, and recorded again.

    Returns:
        The stack's costs, and the recorder's (writing what the stack consumed and sent).
    """
    robot = ReplayRobot(log)
    rng = replay_generator(log.run["rng_state"])
    timed_stack = _TimedDriver(stack_driver(log.run["brief"], rng, None, log.run["stack"]))
    with tempfile.TemporaryDirectory() as tmp:
        recorder = _TimedRecorder(Path(tmp) / "again.mcap", compression)
        recorder.run(
            source="benchmark", start_s=0.0, brief=log.run["brief"], rng_state={}, stack={}
        )
        driver = RecordingDriver(timed_stack, recorder)
        run_driver(robot, driver, poll_s=1.0, should_stop=robot.finished)
        recorder.close()
        size_mb = (Path(tmp) / "again.mcap").stat().st_size / 1e6
    t, span_s, per_frame = timed_stack.times, _span_s(log), _odometry_per_frame(log)
    frame_s = np.median(t["frame"]) + per_frame * np.median(t["odometry"])
    stack = {
        "identical": robot.divergence is None,
        "frames": len(t["frame"]),
        "frame_ms": median_ms(t["frame"]),
        "frame_p95_ms": round(float(np.percentile(t["frame"], 95)) * 1e3, 3),
        "odometry_ms": median_ms(t["odometry"]),
        "tick_ms": median_ms(t["tick"]),
        "frame_core_pct": round(frame_s * CAMERA_HZ * 100, 1),
        "run_core_pct": round(sum(sum(v) for v in t.values()) / span_s * 100, 1),
    }
    total_s = recorder.total_s + recorder.worker_cpu_s
    recorded = {
        "compression": compression,
        "core_pct": round(total_s / span_s * 100, 2),
        "loop_core_pct": round(recorder.total_s / span_s * 100, 2),
        "worker_core_pct": round(recorder.worker_cpu_s / span_s * 100, 2),
        "frame_ms": median_ms(recorder.frame_s),
        "worker_frame_ms": round(recorder.worker_cpu_s / max(len(recorder.frame_s), 1) * 1e3, 3),
        "mb_per_s": round(size_mb / span_s, 2),
    }
    return stack, recorded


def recorder_alone(log: RunLog, compression: str) -> dict[str, Any]:
    """The recorder alone over the recording's events and ticks: in place, then behind.

    The baseline in the same process: the loop's thread's CPU time per second of run when
    each call writes before it returns (``behind=False``, all of it on the loop's core)
    against when a worker writes behind it, and the worker's; medians per stereo frame.
    """
    span_s, out = _span_s(log), {}
    with tempfile.TemporaryDirectory() as tmp:
        for behind in (False, True):
            recorder = _TimedRecorder(Path(tmp) / f"{behind}.mcap", compression, behind)
            for poll, item in enumerate(log.items):
                if isinstance(item, Odometry | StereoFrame):
                    recorder.event(item)
                    recorder.tick(item.t_s, poll)
            recorder.close()
            key = "behind" if behind else "in_place"
            out[f"{key}_loop_core_pct"] = round(recorder.total_s / span_s * 100, 2)
            out[f"{key}_worker_core_pct"] = round(recorder.worker_cpu_s / span_s * 100, 2)
            out[f"{key}_frame_ms"] = median_ms(recorder.frame_s)
    out["loop_ratio"] = round(out["behind_loop_core_pct"] / out["in_place_loop_core_pct"], 3)
    return out


def pandaboard(stage: dict[str, float], emulated: dict[str, Any] | None) -> dict[str, Any]:
    """Each stage's estimate on one Cortex-A9 core: this core's time times ``SLOWDOWN``."""
    estimate = {f"{k}": round(v * SLOWDOWN, 1) for k, v in stage.items() if k.endswith("_ms")}
    estimate["slowdown"] = SLOWDOWN
    estimate["fps_one_core"] = round(1e3 / estimate["pipeline_ms"], 1)
    if emulated is not None:  # the same stages measured under qemu-arm-static
        estimate["emulated"] = emulated.get("stage")
    return estimate


def stages(log: RunLog, frames: list[StereoFrame], repeats: int) -> dict[str, float]:
    """Every stage's median per frame but control (the replay's: ``replay_costs``)."""
    stage = capture_costs(frames, log)
    stage |= perception_costs(frames, log, repeats)
    stage |= localizer_costs(log, repeats)
    stage["odometry_per_frame"] = round(_odometry_per_frame(log), 2)
    return stage


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=ROOT / "out/bench/robot_runtime.json")
    parser.add_argument("--recording", type=Path, help="a twin run's .mcap (default: record one)")
    parser.add_argument("--seconds", type=float, default=6.0, help="the twin run recorded")
    parser.add_argument("--repeats", type=int, default=3, help="passes over the frames")
    parser.add_argument("--compression", choices=("none", "lz4"), default="none")
    parser.add_argument("--emulated", type=Path, help="this benchmark's JSON from the armhf run")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    with tempfile.TemporaryDirectory() as tmp:
        path = args.recording or record_twin_run(args.seconds, Path(tmp))
        log = read_run_log(path)
    frames = [e for e in log.items if isinstance(e, StereoFrame)]
    stage = stages(log, frames, args.repeats)
    stack, recorder = replay_costs(log, args.compression)
    stage["control_ms"] = round(stage["odometry_per_frame"] * stack["odometry_ms"], 3)
    stage["pipeline_ms"] = round(
        sum(stage[k] for k in ("capture_files_ms", "lines_ms", "balls_ms", "mcl_update_ms"))
        + stage["obstacles_ms"]
        + stage["control_ms"],
        3,
    )
    emulated = None
    if args.emulated is not None and args.emulated.is_file():
        import json

        emulated = json.loads(args.emulated.read_text())
    results = {
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "opencv": cv2.__version__,
        "frames": len(frames),
        "stage": stage,
        "stack": stack,
        "recorder": recorder,
        "recorder_alone": recorder_alone(log, args.compression),
        "pandaboard": pandaboard(stage, emulated) if platform.machine() != "armv7l" else None,
    }
    print_table(results, TARGETS)
    write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
