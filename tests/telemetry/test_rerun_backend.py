"""The rerun backend writes a recording a viewer can open, with the entities the docs name."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

rr_chunk = pytest.importorskip("rerun.chunk", reason="needs the viz extra: pip install -e '.[viz]'")

from ballbot.localization.court_model import court_model  # noqa: E402
from ballbot.telemetry.rerun_backend import (  # noqa: E402
    RerunTelemetry,
    ellipse_points,
    weight_colours,
)


def rows_by_entity(path) -> Counter:
    rows: Counter = Counter()
    for chunk in rr_chunk.RrdReader(path).store().stream().to_chunks():
        rows[chunk.entity_path] += chunk.num_rows
    return rows


def test_a_recording_holds_every_published_entity_on_the_sim_time_line(tmp_path):
    path = tmp_path / "deep" / "run.rrd"
    rng = np.random.default_rng(0)
    with RerunTelemetry(path) as telemetry:
        telemetry.court_lines(court_model().segments_m)
        for k in range(7):
            telemetry.set_time(k / 15)
            telemetry.pose("truth", np.array([k * 0.1, 0.0, 0.0]))
            telemetry.pose("mcl", np.array([k * 0.1, 0.02, 0.01]), np.diag([0.01, 0.04, 0.001]))
            telemetry.particles(rng.normal(size=(50, 3)), np.full(50, 1 / 50))
            telemetry.image("camera/left", np.zeros((240, 320, 3), np.uint8))
            telemetry.image_segments(
                "camera/left/detected", np.array([[0, 0, 10, 10]]), (255, 0, 0)
            )
            telemetry.scalar("series/ess", 50.0 - k)
            telemetry.point("lookahead", np.array([k * 0.1 + 0.3, 0.0]))
        telemetry.line("plan", np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 0.5]]))
        square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
        telemetry.outlines("obstacles", [square, square + 2.0])
        telemetry.text("done")
    rows = rows_by_entity(path)
    for entity in (
        "/court/particles",
        "/court/robot/truth",
        "/court/robot/mcl",
        "/court/robot/mcl/covariance",
        "/camera/left",
        "/camera/left/detected",
        "/series/ess",
        "/court/points/lookahead",
    ):
        assert rows[entity] == 7, entity
    assert rows["/court/paths/plan"] == 1
    assert rows["/court/outlines/obstacles"] == 1
    assert rows["/court/lines"] == 1 and rows["/court/net"] == 1
    assert rows["/log"] == 1
    assert rows["/court/robot/truth/path"] >= 2  # re-logged every few poses
    schema = rr_chunk.RrdReader(path).store().schema()
    timelines = {c.name for c in schema.index_columns()}
    assert timelines == {"sim_time"}


def test_particle_colours_run_from_dark_to_bright_with_weight():
    colours = weight_colours(np.array([0.0, 0.25, 1.0]))
    brightness = colours.astype(int).sum(axis=1)
    assert brightness[0] < brightness[1] < brightness[2]
    assert tuple(colours[2]) == (255, 230, 40)


def test_the_covariance_ellipse_has_the_two_sigma_axes():
    points = ellipse_points(np.array([1.0, 2.0]), np.diag([0.04, 0.01]))
    offsets = points[:, :2] - (1.0, 2.0)
    assert np.abs(offsets[:, 0]).max() == pytest.approx(0.4)
    assert np.abs(offsets[:, 1]).max() == pytest.approx(0.2, rel=1e-3)
    assert math.isclose(points[0, 2], points[-1, 2])
