"""A figure like the paper's Fig. 7b: Stanley correcting a 0.4 m cross-track error, k = 2.

    python benchmarks/tracking_plot.py --out docs/img/stanley_correction.png

On the kinematic car (the bicycle model, the speed's 0.25 s lag, the servo's slew), already at
1 m/s 0.4 m beside a straight path: the path of the front axle for k = 1, 2 (the paper's) and 4,
and beside it the error over the distance travelled on a log scale, with the small-error
prediction exp(-s k / (u + u_soft)). Needs matplotlib (the viz extra).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ballbot.control.follower import FollowerParams, PathFollower  # noqa: E402
from ballbot.control.reference import reference_path  # noqa: E402
from ballbot.control.stanley import Stanley, StanleyParams  # noqa: E402
from ballbot.geometry import ballbot_robot  # noqa: E402
from ballbot.hal.kinematic_robot import KinematicRobot, KinematicRobotConfig  # noqa: E402
from ballbot.hal.messages import DriveCommand, Odometry  # noqa: E402
from ballbot.planning.results import Path as PlannedPath  # noqa: E402

OFFSET_M, SPEED_MPS, LENGTH_M = 0.4, 1.0, 6.0


def straight(x0: float, length_m: float) -> PlannedPath:
    """A planner path along y = 0 from x0."""
    s = np.linspace(0.0, length_m, round(length_m / 0.02) + 1)
    poses = np.column_stack([x0 + s, np.zeros_like(s), np.zeros_like(s)])
    n = len(s) - 1
    return PlannedPath(poses, np.zeros(n, bool), np.zeros(n), s, length_m, ())


def correction(gain: float) -> tuple[np.ndarray, np.ndarray]:
    """(travelled_m, front-axle error_m) from 0.4 m off at 1 m/s with gain ``gain``."""
    wheelbase = ballbot_robot().wheelbase_m
    config = KinematicRobotConfig(start_pose=(-2.0, -OFFSET_M, 0.0), cameras=False)
    robot = KinematicRobot(config)
    while robot.now_s() < 2.0:  # up to speed, open loop, parallel to the path
        robot.send_drive(DriveCommand(speed_mps=SPEED_MPS, steering_rad=0.0))
        robot.next_event(0.02)
    x0 = robot.pose()[0]
    ref = reference_path(straight(x0, LENGTH_M + 1.0), wheelbase)
    params = FollowerParams(lag_s=config.speed_time_constant_s)
    follower = PathFollower(ref, Stanley(StanleyParams(gain=gain)), params, start_speed_mps=1.0)
    travelled, error = [], []
    while robot.pose()[0] - x0 < LENGTH_M:
        event = robot.next_event(0.02)
        if not isinstance(event, Odometry):
            continue
        command = follower.step(event.t_s, robot.pose(), event.speed_mps, event.yaw_rate_radps)
        robot.send_drive(
            DriveCommand(speed_mps=command.speed_mps, steering_rad=command.steering_rad)
        )
        x, y, theta = robot.pose()
        travelled.append(x - x0)
        error.append(abs(y + wheelbase * math.sin(theta)))
    return np.array(travelled), np.array(error)


def main(argv: list[str] | None = None) -> int:
    """Drive, draw the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="PNG to write")
    args = parser.parse_args(argv)
    fig, (path_ax, error_ax) = plt.subplots(1, 2, figsize=(11, 3.8))
    path_ax.axhline(0.0, color="tab:blue", lw=2, label="planned path")
    soft = StanleyParams().softening_mps
    for gain, colour in ((1.0, "tab:gray"), (2.0, "tab:red"), (4.0, "tab:olive")):
        travelled, error = correction(gain)
        label = f"k = {gain:g}" + (" (the paper's)" if gain == 2.0 else "")
        path_ax.plot(100 * travelled, -100 * error, color=colour, label=label)
        error_ax.semilogy(travelled, error, color=colour, label=label)
        s = np.linspace(0.0, LENGTH_M, 50)
        predicted = OFFSET_M * np.exp(-s * gain * SPEED_MPS / (SPEED_MPS + soft))
        error_ax.semilogy(s, predicted, color=colour, ls=":", lw=1)
        below = travelled[np.argmax(error < 0.02)] if (error < 0.02).any() else math.nan
        print(f"k = {gain:g}: under 2 cm after {below:.2f} m, {error[-1] * 100:.2f} cm at 6 m")
    path_ax.set(xlabel="along the path (cm)", ylabel="front axle (cm)", title="correction")
    path_ax.legend(loc="lower right", fontsize=8)
    error_ax.axhline(0.02, color="k", lw=0.8, ls="--")
    error_ax.set(
        xlabel="travelled (m)",
        ylabel="cross-track error (m)",
        title="error (dotted: exp(-s k u / (u + u_soft)))",
        ylim=(1e-4, 1.0),
    )
    error_ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
