"""Reading what the stack is told: the tables a scenario file and the robot's config share.

A scenario (``loader``) and the robot's config (``ballbot.cli.robot_config``) both tell the
stack the court's colours, what it knows of where it starts, where its camera mount points and
whether it localizes. Each of those is read here, once, so the two files mean the same by the
same key: ``[court] surface``, ``[robot] prior``, ``parked_at``, ``prior_std_m``,
``pan_deg``, ``tilt_deg``, ``[localization] enabled``. Degrees are converted here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ballbot.config import Table
from ballbot.court_raster import SurfaceColours
from ballbot.localization.priors import KNOWN_POSE_PRIORS, StartPrior
from ballbot.mission.brief import LocalizationConfig
from ballbot.scenario import placement
from ballbot.scenario.schema import SURFACES

LINE_RGB = (0.93, 0.93, 0.92)  # painted lines: white acrylic, before lighting


@dataclass(frozen=True, slots=True, kw_only=True)
class StartTold:
    """What the stack is told of its start: the prior, the parking spot, the mount's setpoint.

    Attributes:
        prior: what it knows of where it starts.
        parked_at: the surveyed parking spot (x_m, y_m, theta_rad), with the parked prior only.
        prior_spread: (position_std_m, heading_std_rad) of a known start; None: the default.
        pan_rad: the mount's pan setpoint at start.
        tilt_rad: the mount's tilt setpoint at start.
    """

    prior: StartPrior
    parked_at: tuple[float, float, float] | None
    prior_spread: tuple[float, float] | None
    pan_rad: float
    tilt_rad: float


def check_robot_at(table: Table, name: str, pose: tuple[float, float, float]) -> None:
    """Refuse a robot pose outside the fenced area (any of it) or through the net or a post."""
    problem = placement.robot_pose_problem(placement.COURT, placement.ROBOT, pose)
    if problem is not None:
        raise table.error(name, problem)


def _rgb(table: Table, name: str, default: tuple[float, float, float]) -> tuple:
    rgb = table.numbers(name, 3, default)
    if not all(0.0 <= c <= 1.0 for c in rgb):
        raise table.error(name, f"RGB components must be in [0, 1], got {list(rgb)}")
    return rgb


def read_surface(table: Table) -> SurfaceColours:
    """``surface`` (a named colour) or ``court_rgb``, and ``runoff_rgb``, ``line_rgb``."""
    surface = table.string("surface", "green")
    if surface not in SURFACES:
        raise table.error(
            "surface",
            f"unknown surface {surface!r}; expected one of "
            f"{', '.join(SURFACES)} (or set court_rgb)",
        )
    court_rgb = _rgb(table, "court_rgb", SURFACES[surface])
    return SurfaceColours(
        court_rgb=court_rgb,
        runoff_rgb=_rgb(table, "runoff_rgb", court_rgb),
        line_rgb=_rgb(table, "line_rgb", LINE_RGB),
    )


def read_start_told(
    table: Table, *, parking: tuple[float, float, float] | None = None
) -> StartTold:
    """``prior``, ``parked_at``, ``prior_std_m`` / ``prior_std_deg``, ``pan_deg``, ``tilt_deg``.

    Args:
        table: the ``[robot]`` table.
        parking: the parking spot where the file says it elsewhere (the ball boy's ``park``):
            the parked prior then takes it, and ``parked_at`` may not say it a second time.
    """
    prior = table.choice("prior", StartPrior, "corner", what="start prior")
    parked_at = None
    if prior is StartPrior.PARKED:
        if parking is not None:
            if table.has("parked_at"):
                raise table.error(
                    "parked_at", "the ball boy parks at [driver] park: say the spot once, there"
                )
            parked_at = parking
        elif not table.has("parked_at"):
            raise table.error("parked_at", 'prior = "parked" needs the parking spot [x, y, deg]')
        else:
            px, py, pdeg = table.numbers("parked_at", 3)
            check_robot_at(table, "parked_at", (px, py, math.radians(pdeg)))
            parked_at = (px, py, math.radians(pdeg))
    elif table.has("parked_at"):
        raise table.error("parked_at", f'only for prior = "parked", not {prior.value!r}')
    return StartTold(
        prior=prior,
        parked_at=parked_at,
        prior_spread=_prior_spread(table, prior),
        pan_rad=math.radians(table.number("pan_deg", 0.0, minimum=-90.0, maximum=90.0)),
        tilt_rad=math.radians(table.number("tilt_deg", 12.0, minimum=-90.0, maximum=90.0)),
    )


def _prior_spread(table: Table, prior: StartPrior) -> tuple[float, float] | None:
    """``prior_std_m`` and ``prior_std_deg``: how well a known start is known (both or none)."""
    given = [name for name in ("prior_std_m", "prior_std_deg") if table.has(name)]
    if not given:
        return None
    if prior not in KNOWN_POSE_PRIORS:
        raise table.error(given[0], f"only for a known start (corner, parked), not {prior.value!r}")
    if len(given) == 1:
        raise table.error(given[0], "set prior_std_m and prior_std_deg together")
    return (
        table.number("prior_std_m", minimum=0.005, maximum=2.0),
        math.radians(table.number("prior_std_deg", minimum=0.1, maximum=45.0)),
    )


def read_localization(table: Table) -> LocalizationConfig:
    """The ``[localization]`` table: ``enabled``, ``particles``."""
    config = LocalizationConfig(
        enabled=table.boolean("enabled", False),
        particles=(
            table.integer("particles", minimum=10, maximum=100_000)
            if table.has("particles")
            else None
        ),
    )
    table.finish()
    return config
