"""The calibration check on the twin: a chessboard at known poses before the car's own cameras.

``ballbot calibrate stereo`` on the renders must measure the rig the MJCF defines: focal
lengths within 1%, the baseline within 2% (issue 19), the principal point within 1.5 px.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ballbot.cli import main
from ballbot.hal.calibration_file import load_rig_calibration
from ballbot.hal.chessboard import Chessboard
from ballbot.hal.stereo_calibration import calibrate_stereo, find_corners
from tests.hal.test_stereo_calibration import centres_and_normals

pytestmark = [pytest.mark.sim, pytest.mark.render]
BOARD = Chessboard(columns=9, rows=6, square_m=0.025)
ROOT = Path(__file__).parent.parent.parent


@pytest.fixture(scope="module")
def views():
    from sim.chessboard_views import render_views

    return render_views(BOARD)


@pytest.fixture(scope="module")
def calibration(views):
    pairs, _, _ = views
    return calibrate_stereo(pairs, BOARD)


def test_the_scene_has_every_chessboard_name_the_code_uses():
    from sim import names
    from sim.chessboard_views import compile_chessboard_scene

    model = compile_chessboard_scene(BOARD)
    model.body(names.CHESSBOARD_FRAME)
    model.geom(names.CHESSBOARD_FACE_GEOM)
    model.geom(names.CHESSBOARD_BACKING_GEOM)
    model.texture(names.CHESSBOARD_TEXTURE)
    model.camera(names.CAMERA_LEFT)
    width_m, height_m = BOARD.picture_size_m()
    face = model.geom(names.CHESSBOARD_FACE_GEOM)
    np.testing.assert_allclose(face.size[:2], (width_m / 2, height_m / 2))


def test_the_rendered_corners_are_where_the_known_poses_put_them(views):
    """The board model, its picture and its poses agree with the camera model to 0.25 px."""
    from sim.chessboard_views import board_corners_px

    pairs, poses, rig = views
    for pair, pose in zip(pairs, poses, strict=True):
        for image, expected in zip(pair, board_corners_px(pose, BOARD, rig), strict=True):
            found = find_corners(image, BOARD)
            assert found is not None
            assert np.abs(found - expected).max() < 0.25


def test_calibration_on_twin_renders_measures_the_twins_rig(views, calibration):
    _, _, rig = views
    for measured, truth in ((calibration.left, rig.left), (calibration.right, rig.right)):
        assert measured.fx_px == pytest.approx(truth.fx_px, rel=0.01)
        assert measured.fy_px == pytest.approx(truth.fy_px, rel=0.01)
        assert measured.cx_px == pytest.approx(truth.cx_px, abs=1.5)
        assert measured.cy_px == pytest.approx(truth.cy_px, abs=1.5)
    assert calibration.baseline_m == pytest.approx(rig.baseline_m, rel=0.02)
    np.testing.assert_allclose(calibration.stereo_R, rig.stereo_R, atol=0.005)
    assert max(calibration.rms_left_px, calibration.rms_right_px) < 0.2
    assert calibration.rms_stereo_px < 0.2
    assert calibration.skipped == ()


def test_the_board_poses_measured_are_the_poses_it_was_held_at(views, calibration):
    _, poses, _ = views
    (centres, normals), (true_centres, true_normals) = (
        centres_and_normals(p, BOARD) for p in (calibration.T_left_from_board, poses)
    )
    assert np.linalg.norm(centres - true_centres, axis=1).max() < 0.003  # metres
    assert np.abs(np.sum(normals * true_normals, axis=1)).min() > np.cos(np.radians(1.0))


def test_a_view_that_leaves_the_images_is_refused():
    from sim.chessboard_views import BoardView, render_views

    with pytest.raises(ValueError, match="does not show the whole board"):
        render_views(BOARD, [BoardView(depth_m=0.25)])


def test_the_scripts_set_calibrates_through_the_command(tmp_path, capsys):
    """What a user tries: write the views, calibrate them, compare with the twin's file."""
    views = tmp_path / "views"
    script = ROOT / "scripts" / "chessboard_views.py"
    done = subprocess.run(
        [sys.executable, str(script), "--out", str(views)],
        capture_output=True,
        text=True,
        check=False,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert done.returncode == 0, done.stderr
    assert len(list((views / "right").glob("*.png"))) == 18
    out = tmp_path / "rig.yaml"
    args = ["calibrate", "stereo", str(views), "--board", "9x6", "--square-mm", "25"]
    assert main([*args, "--out", str(out)]) == 0
    assert capsys.readouterr().err == ""  # no warning
    measured, truth = load_rig_calibration(out), load_rig_calibration(views / "twin_rig.yaml")
    assert measured.left.fx_px == pytest.approx(truth.left.fx_px, rel=0.01)
    assert measured.right.fy_px == pytest.approx(truth.right.fy_px, rel=0.01)
    assert measured.baseline_m == pytest.approx(truth.baseline_m, rel=0.02)
