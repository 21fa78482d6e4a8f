"""The rerun backend writes a recording a viewer can open, with the entities the docs name."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

rr_chunk = pytest.importorskip("rerun.chunk", reason="needs the viz extra: pip install -e '.[viz]'")

from ballbot.court_raster import SurfaceColours  # noqa: E402
from ballbot.geometry import ballbot_robot, itf_doubles_court  # noqa: E402
from ballbot.hal.calibration import ideal_rig_calibration  # noqa: E402
from ballbot.hal.rig_frames import Side, T_robot_from_camera  # noqa: E402
from ballbot.localization.court_model import court_model  # noqa: E402
from ballbot.telemetry import Level  # noqa: E402
from ballbot.telemetry.rerun_backend import (  # noqa: E402
    RerunTelemetry,
    ellipse_points,
    weight_colours,
)

GREEN = SurfaceColours(court_rgb=(0.2, 0.45, 0.3), runoff_rgb=(0.25, 0.4, 0.3), line_rgb=(1, 1, 1))


def rows_by_entity(path) -> Counter:
    rows: Counter = Counter()
    for chunk in rr_chunk.RrdReader(path).store().stream().to_chunks():
        rows[chunk.entity_path] += chunk.num_rows
    return rows


def test_a_recording_holds_every_published_entity_on_the_sim_time_line(tmp_path):
    path = tmp_path / "deep" / "run.rrd"
    rng = np.random.default_rng(0)
    with RerunTelemetry(path) as telemetry:
        telemetry.surface(itf_doubles_court(), GREEN)
        telemetry.court_lines(court_model().segments_m)  # drawn once, from the surface's
        for k in range(7):
            telemetry.set_time(k / 15)
            telemetry.pose("truth", np.array([k * 0.1, 0.0, 0.0]))
            telemetry.pose("mcl", np.array([k * 0.1, 0.02, 0.01]), np.diag([0.01, 0.04, 0.001]))
            telemetry.particles(rng.normal(size=(50, 3)), np.full(50, 1 / 50))
            telemetry.image("camera/left", np.zeros((240, 320, 3), np.uint8))
            telemetry.image_segments(
                "camera/left/detected", np.array([[0, 0, 10, 10]]), (255, 0, 0)
            )
            telemetry.scalar("series/ess_particles", 50.0 - k)
            telemetry.scalar("series/position_error_m/mcl", 0.01 * k)
            telemetry.balls("truth", np.array([[1.0, 2.0, 0.033]]))
            telemetry.point("lookahead", np.array([k * 0.1 + 0.3, 0.0]))
        telemetry.line("plan", np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 0.5]]))
        square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
        telemetry.outlines("obstacles", [square, square + 2.0])
        telemetry.text("done")
        telemetry.text("lost", Level.WARN)
    rows = rows_by_entity(path)
    for entity in (
        "/court/particles",
        "/court/robot/truth",
        "/court/robot/mcl",
        "/court/covariance/mcl",
        "/court/balls/truth",
        "/camera/left",
        "/camera/left/detected",
        "/court/points/lookahead",
    ):
        assert rows[entity] == 7, entity
    for series in ("/series/particles/ess_particles", "/series/m/position_error_m/mcl"):
        assert rows[series] == 7 + 1, series  # and its line's style, once
    assert rows["/court/paths/plan"] == 1
    assert rows["/court/outlines/obstacles"] == 1
    for static in ("/court/surface", "/court/lines", "/court/net", "/court/fence"):
        assert rows[static] == 1, static
    assert rows["/log"] == 2
    assert rows["/court/trails/truth"] >= 2  # re-logged every few poses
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


def first_values(path, entity: str, column: str) -> list:
    """The first logged value of one component column of an entity, as Python lists."""
    for chunk in rr_chunk.RrdReader(path).store().stream().to_chunks():
        if chunk.entity_path == entity:
            batch = chunk.to_record_batch()
            if column in batch.schema.names:
                return batch.column(column)[0].as_py()
    raise KeyError(f"{entity} has no {column}")


def test_the_court_and_the_robot_are_drawn_at_court_scale(tmp_path):
    """The surface spans the fenced area, the footprint is the robot's, sizes show at 37 m."""
    path = tmp_path / "court.rrd"
    court, robot = itf_doubles_court(), ballbot_robot()
    rig = ideal_rig_calibration(robot)
    with RerunTelemetry(path) as telemetry:
        telemetry.surface(court, GREEN)
        telemetry.set_time(0.0)
        telemetry.pose("truth", np.array([-6.0, -6.4, math.pi / 2]))
        telemetry.pose("mcl", np.array([-6.0, -6.3, math.pi / 2]))
        extrinsics = T_robot_from_camera(rig, 0.0, 0.2, Side.LEFT)
        telemetry.camera("cam_left", "truth", extrinsics, rig.left)
        telemetry.balls("truth", np.array([[-6.0, -3.5]]))
        telemetry.particles(np.zeros((5, 3)), np.full(5, 0.2))
    vertices = np.array(first_values(path, "/court/surface", "Mesh3D:vertex_positions"))
    fx, fy = court.area_half_extent_m
    assert np.abs(vertices[:, 0]).max() == pytest.approx(fx)  # run-off to the fence
    assert np.abs(vertices[:, 1]).max() == pytest.approx(fy)
    assert sorted(set(np.abs(vertices[:, 0]).round(3))) == pytest.approx(
        [court.half_length_m, fx], abs=1e-3
    )  # the court inside it
    colours = first_values(path, "/court/surface", "Mesh3D:vertex_colors")
    assert len({c for c in colours}) == 2  # run-off and court, each its own colour
    lines = first_values(path, "/court/lines", "LineStrips3D:strips")
    assert len(lines) == len(court.lines)
    x_rear, x_front, half_width = robot.footprint_m
    for name in ("truth", "mcl"):
        half = first_values(path, f"/court/robot/{name}/body", "Boxes3D:half_sizes")[0]
        assert half[:2] == pytest.approx([(x_front - x_rear) / 2, half_width], rel=1e-6)
    fills = {
        name: first_values(path, f"/court/robot/{name}/body", "Boxes3D:fill_mode")
        for name in ("truth", "mcl")
    }
    assert fills["truth"] != fills["mcl"]  # truth and estimate drawn apart
    translation = first_values(path, "/court/robot/truth", "Transform3D:translation")[0]
    assert translation[:2] == pytest.approx([-6.0, -6.4])
    resolution = first_values(path, "/court/robot/truth/cam_left", "Pinhole:resolution")[0]
    assert resolution == pytest.approx([rig.left.width_px, rig.left.height_px])
    # Sizes in UI points (negative radii) read at any zoom; a 6.7 cm ball in metres would not.
    assert first_values(path, "/court/balls/truth", "Points3D:radii")[0] <= -3.0
    assert max(first_values(path, "/court/particles", "Points3D:radii")) < 0.0
    assert first_values(path, "/court/lines", "LineStrips3D:radii")[0] < 0.0


def test_text_has_its_level_and_a_state_is_logged_when_it_changes(tmp_path):
    path = tmp_path / "log.rrd"
    with RerunTelemetry(path) as telemetry:
        for k, phase in enumerate(["live", "live", "dead", "dead", "live"]):
            telemetry.set_time(k * 0.5)
            telemetry.state("mission/phase", phase)
        telemetry.text("mission: fetch the ball at (1, 2)", Level.INFO)
        telemetry.text("mission: gave up", Level.WARN)
        telemetry.scalar("mission/carrying", 1.0)
    rows = rows_by_entity(path)
    assert rows["/log/mission/phase"] == 3  # live, dead, live
    assert rows["/log"] == 2
    assert first_values(path, "/log", "TextLog:level") == ["INFO"]
    levels = [
        chunk.to_record_batch().column("TextLog:level").to_pylist()
        for chunk in rr_chunk.RrdReader(path).store().stream().to_chunks()
        if chunk.entity_path == "/log"
    ]
    assert sorted(sum((sum(v, []) for v in levels), [])) == ["INFO", "WARN"]
    assert rows["/series/count/mission/carrying"] >= 1  # a unitless scalar is a count
    assert telemetry.units == {"count"}


def test_the_layout_sent_at_close_has_a_view_for_each_unit_logged(tmp_path):
    path = tmp_path / "units.rrd"
    with RerunTelemetry(path) as telemetry:
        telemetry.set_time(0.0)
        telemetry.scalar("series/position_error_m/mcl", 0.1)
        telemetry.scalar("series/speed_mps/truth", 0.5)
        telemetry.scalar("series/localized_flag", 1.0)
    assert telemetry.units == {"m", "mps", "fraction"}
    assert len(rr_chunk.RrdReader(path).blueprints()) == 2  # the default, then the fitted one
