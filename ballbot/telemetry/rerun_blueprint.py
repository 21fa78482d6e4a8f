"""The rerun recording's layout: which view shows what, one time-series view per unit.

The layout (``blueprint``): the court in 3D, seen from high above (left, large); under it the
left camera's image with the lines drawn on it, a close view following the true robot, and the
log of decisions and events; on the right one time-series view per unit, stacked: metres
(position errors, cross-track), speeds, angles, the effective sample size, counts, flags and
fractions. A scalar goes to its unit's view by its name (``scalar_entity``), so a person never
reads an error in metres on the axis of a 300-particle count.
"""

from __future__ import annotations

from collections.abc import Iterable

import rerun.blueprint as rrb

# Unit suffix of a name part -> the view (a folder under ``series/``) its scalars go to.
UNIT_SUFFIXES = {
    "m": "m",
    "mps": "mps",
    "rad": "rad",
    "radps": "radps",
    "s": "s",
    "particles": "particles",
    "count": "count",
    "flag": "fraction",
    "fraction": "fraction",
}
UNITLESS = "count"  # a scalar whose name says no unit (``mission/carrying``) is a count
# The views, in the order they are stacked, with their titles.
UNIT_TITLES = {
    "m": "metres: position errors, cross-track",
    "mps": "speeds (m/s)",
    "rad": "angles (rad)",
    "radps": "angular rates (rad/s)",
    "s": "seconds",
    "particles": "effective sample size (particles)",
    "count": "counts",
    "fraction": "flags and fractions (0-1)",
}
DEFAULT_UNITS = ("m", "mps", "particles", "fraction")  # until the scalars logged say otherwise

# The log shows time, level and the line (which says who speaks), not the entity path.
LOG_COLUMNS = rrb.TextLogColumns(
    text_log_columns=[
        rrb.components.TextLogColumn("LogLevel"),
        rrb.components.TextLogColumn("Body"),
        rrb.components.TextLogColumn("EntityPath", visible=False),
    ]
)
BACKGROUND_RGB = (22, 26, 30)
# High above the court, tipped a little towards the near sideline (so the net stands up): the
# court and its run-off fill the view, at about 25 pixels a metre.
EYE = rrb.EyeControls3D(
    kind=rrb.Eye3DKind.Orbital,
    position=(0.0, -7.0, 24.0),
    look_target=(0.0, 0.0, 0.0),
    eye_up=(0.0, 0.0, 1.0),
)
# Close behind and above the true robot, following it: the footprints, frusta, particles, balls.
CLOSE_EYE = rrb.EyeControls3D(
    kind=rrb.Eye3DKind.Orbital,
    position=(-7.6, -9.2, 2.4),
    look_target=(-6.0, -6.0, 0.0),
    eye_up=(0.0, 0.0, 1.0),
    tracking_entity="court/robot/truth",
)
COURT_TITLE = (
    "court: truth green (solid), particle filter orange, odometry purple; balls yellow, "
    "particles blue to yellow by weight"
)


def scalar_unit(name: str) -> str:
    """The unit view a scalar's name puts it in: its last part with a unit suffix says which.

    ``series/position_error_m/mcl`` -> ``m``; ``series/ess_particles`` -> ``particles``;
    ``series/localized_flag`` -> ``fraction``; ``mission/carrying`` (no unit) -> ``count``.
    """
    for part in reversed(name.strip("/").split("/")):
        suffix = part.rsplit("_", 1)[-1] if "_" in part else ""
        if suffix in UNIT_SUFFIXES:
            return UNIT_SUFFIXES[suffix]
    return UNITLESS


def scalar_entity(name: str) -> str:
    """The entity path of a scalar: ``series/<unit>/<name without a leading series/>``."""
    stripped = name.strip("/")
    if stripped.startswith("series/"):
        stripped = stripped[len("series/") :]
    return f"series/{scalar_unit(name)}/{stripped}"


def ordered_units(units: Iterable[str]) -> list[str]:
    """The units given, in the order their views are stacked."""
    wanted = set(units)
    return [unit for unit in UNIT_TITLES if unit in wanted]


def series_view(unit: str) -> rrb.TimeSeriesView:
    """The time-series view of one unit's scalars (flags and fractions on a fixed 0-1 axis)."""
    axis = rrb.ScalarAxis(range=(-0.05, 1.05), zoom_lock=True) if unit == "fraction" else None
    return rrb.TimeSeriesView(
        origin=f"series/{unit}",
        name=UNIT_TITLES[unit],
        axis_y=axis,
        plot_legend=rrb.PlotLegend(rrb.Corner2D.LeftTop),
    )


def court_view(name: str, eye: rrb.EyeControls3D) -> rrb.Spatial3DView:
    """A 3D view of the court frame from ``eye``, on a dark background, without a grid."""
    return rrb.Spatial3DView(
        origin="court", name=name, background=BACKGROUND_RGB, line_grid=False, eye_controls=eye
    )


def blueprint(units: Iterable[str] = DEFAULT_UNITS) -> rrb.Blueprint:
    """The recording's layout, with a time-series view for each of ``units``."""
    court, close = court_view(COURT_TITLE, EYE), court_view("the robot, close", CLOSE_EYE)
    camera = rrb.Spatial2DView(
        origin="camera/left",
        name="left camera: lines seen, expected",
    )
    log = rrb.TextLogView(origin="log", name="decisions and events", columns=LOG_COLUMNS)
    plots = [series_view(unit) for unit in ordered_units(units)] or [series_view("count")]
    left = rrb.Vertical(
        court, rrb.Horizontal(camera, close, log, column_shares=[1, 1, 1.5]), row_shares=[5, 2]
    )
    return rrb.Blueprint(
        rrb.Horizontal(left, rrb.Vertical(*plots), column_shares=[5, 3]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )
