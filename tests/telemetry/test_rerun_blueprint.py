"""The recording's layout: one time-series view per unit, a log view, the court in 3D."""

from __future__ import annotations

import pytest

pytest.importorskip("rerun", reason="needs the viz extra: pip install -e '.[viz]'")

import rerun.blueprint as rrb  # noqa: E402

from ballbot.telemetry.rerun_blueprint import (  # noqa: E402
    UNIT_TITLES,
    blueprint,
    scalar_entity,
    scalar_unit,
)


def views(container) -> list:
    """Every view under a blueprint container, depth first."""
    found = []
    for part in container.contents:
        found += views(part) if hasattr(part, "contents") and hasattr(part, "kind") else [part]
    return found


def test_each_unit_gets_its_own_time_series_view_beside_the_court_and_the_log():
    units = ["m", "mps", "particles", "count", "fraction"]
    shown = views(blueprint(units).root_container)
    series = [v for v in shown if isinstance(v, rrb.TimeSeriesView)]
    assert [v.origin for v in series] == [f"series/{u}" for u in units]
    assert len({v.name for v in series}) == len(units)  # each titled by its unit
    logs = [v for v in shown if isinstance(v, rrb.TextLogView)]
    assert [v.origin for v in logs] == ["log"]
    assert [v.origin for v in shown if isinstance(v, rrb.Spatial3DView)] == ["court", "court"]
    assert [v.origin for v in shown if isinstance(v, rrb.Spatial2DView)] == ["camera/left"]


def test_views_are_stacked_in_one_order_whatever_order_the_units_came_in():
    series = views(blueprint(["fraction", "m", "particles"]).root_container)
    origins = [v.origin for v in series if isinstance(v, rrb.TimeSeriesView)]
    assert origins == ["series/m", "series/particles", "series/fraction"]


@pytest.mark.parametrize(
    ("name", "unit"),
    [
        ("series/position_error_m/mcl", "m"),
        ("series/cross_track_m", "m"),
        ("series/speed_mps/truth", "mps"),
        ("series/speed_command_mps", "mps"),
        ("series/steering_command_rad", "rad"),
        ("series/ess_particles", "particles"),
        ("series/modes_count", "count"),
        ("series/localized_flag", "fraction"),
        ("series/quality_fraction", "fraction"),
        ("mission/carrying", "count"),
        ("mission/position_error_m/target", "m"),
    ],
)
def test_a_scalar_goes_to_the_view_of_the_unit_its_name_ends_in(name, unit):
    assert scalar_unit(name) == unit
    assert unit in UNIT_TITLES


def test_a_scalars_entity_is_its_name_under_its_units_folder():
    assert scalar_entity("series/position_error_m/mcl") == "series/m/position_error_m/mcl"
    assert scalar_entity("mission/carrying") == "series/count/mission/carrying"
    assert scalar_entity("/series/ess_particles") == "series/particles/ess_particles"
