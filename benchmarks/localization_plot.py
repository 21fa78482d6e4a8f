"""A figure like the paper's Fig. 6: truth, odometry alone and the particle filter over a lap.

    python benchmarks/localization_plot.py --out docs/img/localization_lap.png [--seed N]
        [--lighting midday|sunset|overcast] [--scenario scenarios/localize_lap.toml]

Runs the scenario headless and draws, on the court, the true path, dead reckoning's and the
filter's estimates; beside it, both position errors over time. Needs matplotlib (the viz extra).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ballbot.cli.compose import make_driver  # noqa: E402
from ballbot.localization.court_model import court_model  # noqa: E402
from ballbot.scenario import Lighting, load_scenario  # noqa: E402
from sim.runner import run_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
COLOURS = {"truth": "tab:green", "odometry": "tab:purple", "mcl": "tab:orange"}
LABELS = {"truth": "truth", "odometry": "odometry alone", "mcl": "particle filter"}


def main(argv: list[str] | None = None) -> int:
    """Run the lap, draw the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="PNG to write")
    parser.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "localize_lap.toml")
    parser.add_argument("--seed", type=int, default=None)
    parser.add_argument("--lighting", choices=[m.value for m in Lighting], default=None)
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    if args.lighting:
        court = dataclasses.replace(scenario.court, lighting=Lighting(args.lighting))
        scenario = dataclasses.replace(scenario, court=court)
    result = run_scenario(scenario, make_driver, seed=args.seed)
    log = result.log
    paths = {"truth": log.pose, **{k: log.estimates[k] for k in ("odometry", "mcl")}}
    errors = {k: np.hypot(*(paths[k][:, :2] - log.pose[:, :2]).T) for k in ("odometry", "mcl")}

    fig, (court_ax, error_ax) = plt.subplots(
        1, 2, figsize=(12, 4.6), gridspec_kw={"width_ratios": [1.6, 1]}
    )
    for a, b in court_model().segments_m:
        court_ax.plot([a[0], b[0]], [a[1], b[1]], color="0.55", lw=1.2)
    court_ax.plot([0, 0], [-6.4, 6.4], color="0.3", lw=2.0, ls=":")  # the net
    for name, path in paths.items():  # the truth broad and pale underneath, to show through
        wide = name == "truth"
        court_ax.plot(
            path[:, 0],
            path[:, 1],
            color=COLOURS[name],
            lw=5.0 if wide else 1.4,
            alpha=0.35 if wide else 1.0,
            label=LABELS[name],
        )
    court_ax.plot(*log.pose[0, :2], "o", color=COLOURS["truth"])
    court_ax.set_aspect("equal")
    court_ax.set_xlim(-15.5, 1.0)
    court_ax.set_ylim(-7.8, 7.8)
    court_ax.set_xlabel("x (m)")
    court_ax.set_ylabel("y (m)")
    court_ax.legend(loc="upper right", fontsize=8)
    court_ax.set_title(f"{scenario.name}, seed {result.seed}, {scenario.court.lighting.value}")
    for name in ("odometry", "mcl"):
        error_ax.plot(log.t_s, errors[name], color=COLOURS[name], lw=1.2, label=LABELS[name])
    error_ax.set_xlabel("time (s)")
    error_ax.set_ylabel("position error (m)")
    error_ax.set_yscale("log")
    error_ax.grid(True, which="both", alpha=0.3)
    error_ax.legend(fontsize=8)
    m = result.metrics
    error_ax.set_title(
        f"RMS: filter {m['rms_position_error_m']:.3f} m, "
        f"odometry {m['odometry_rms_position_error_m']:.2f} m",
        fontsize=10,
    )
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}  ({', '.join(f'{k} {v:.3f}' for k, v in m.items())})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
