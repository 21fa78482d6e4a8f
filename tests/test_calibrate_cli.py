"""``ballbot calibrate stereo``: photos in a folder to the rig's file, and its one-line errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from ballbot.cli import main
from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.calibration_file import load_rig_calibration
from ballbot.hal.chessboard import Chessboard
from ballbot.hal.stereo_calibration import calibrate_stereo
from tests.hal.chessboard_photos import BASELINE_M, K, photo_pairs

BOARD = Chessboard(columns=9, rows=6, square_m=0.025)


def write_pairs(folder: Path, pairs, names=None) -> list[str]:
    """Each pair as left/NAME and right/NAME; the names (000000.png, ... by default)."""
    names = names or [f"{i:06d}.png" for i in range(len(pairs))]
    for side in ("left", "right"):
        (folder / side).mkdir(parents=True, exist_ok=True)
    for name, pair in zip(names, pairs, strict=True):
        for side, image in zip(("left", "right"), pair, strict=True):
            assert cv2.imwrite(str(folder / side / name), image)
    return names


@pytest.fixture(scope="module")
def pairs():
    return photo_pairs(BOARD)


def calibrate(folder: Path, out: Path, *extra: str, board="9x6", square="25") -> int:
    args = ["calibrate", "stereo", str(folder), "--board", board, "--square-mm", square]
    return main([*args, "--out", str(out), *extra])


def test_the_file_written_loads_back_as_the_rig_measured(tmp_path, pairs, capsys):
    names = write_pairs(tmp_path / "photos", pairs)
    (tmp_path / "photos" / "left" / "extra.png").write_bytes(b"")  # no partner: counted
    out = tmp_path / "rig.yaml"
    assert calibrate(tmp_path / "photos", out) == 0
    printed = capsys.readouterr()
    assert printed.err == ""
    assert (
        f"{len(names)} pairs, 0 unreadable, 1 photos without a partner (extra.png)" in printed.out
    )
    assert f"found in both images of {len(names)} of {len(names)} pairs" in printed.out
    assert "left:  fx 26" in printed.out and "RMS 0.0" in printed.out
    assert "stereo: baseline 16" in printed.out
    rig = load_rig_calibration(out)
    measured = calibrate_stereo(pairs, BOARD)
    for side in ("left", "right"):
        np.testing.assert_allclose(
            getattr(rig, side).camera_matrix, getattr(measured, side).camera_matrix, rtol=1e-12
        )
        np.testing.assert_allclose(
            getattr(rig, side).distortion, getattr(measured, side).distortion, atol=1e-15
        )
    np.testing.assert_allclose(rig.stereo_R, measured.stereo_R, atol=1e-15)
    np.testing.assert_allclose(rig.stereo_T_m, measured.stereo_T_m, atol=1e-15)
    assert rig.left.fx_px == pytest.approx(K[0, 0], rel=0.01)
    assert rig.baseline_m == pytest.approx(BASELINE_M, rel=0.02)
    design = ideal_rig_calibration(ballbot_robot())
    np.testing.assert_array_equal(rig.T_tilt_from_left, design.T_tilt_from_left)
    np.testing.assert_array_equal(rig.pan_joint_in_robot_m, design.pan_joint_in_robot_m)


def test_unreadable_and_boardless_pairs_are_named_and_skipped(tmp_path, pairs, capsys):
    blank = np.full_like(pairs[0][0], 110)
    names = write_pairs(tmp_path, [*pairs, (blank, blank)])
    (tmp_path / "left" / "broken.png").write_bytes(b"not a png")
    (tmp_path / "right" / "broken.png").write_bytes(b"not a png")
    assert calibrate(tmp_path, tmp_path / "rig.yaml") == 0
    printed = capsys.readouterr()
    assert f"skipping {tmp_path / 'left' / 'broken.png'}: not a readable image" in printed.err
    assert f"{len(names) + 1} pairs, 1 unreadable, 0 photos without a partner" in printed.out
    assert f"of {len(pairs)} of {len(names)} pairs; skipped {names[-1]}" in printed.out


def test_a_pair_not_taken_together_is_written_with_a_warning(tmp_path, capsys):
    write_pairs(tmp_path, photo_pairs(BOARD, right_turn_deg=4.0))
    assert calibrate(tmp_path, tmp_path / "rig.yaml") == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ballbot: warning: stereo RMS reprojection error")
    assert "is over 0.5 px" in err[0]
    assert (tmp_path / "rig.yaml").is_file()


def test_a_wrong_square_size_is_warned_of(tmp_path, pairs, capsys):
    write_pairs(tmp_path, pairs)
    assert calibrate(tmp_path, tmp_path / "rig.yaml", square="40") == 0
    err = capsys.readouterr().err
    assert "mm is +60% off the design's 162.0 mm: is --square-mm right?" in err


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def test_too_few_usable_pairs_is_one_line_with_the_counts(tmp_path, pairs, capsys):
    blank = np.full_like(pairs[0][0], 110)
    write_pairs(tmp_path, [*pairs[:2], (blank, blank)])
    assert calibrate(tmp_path, tmp_path / "rig.yaml") == 2
    err = one_line_error(capsys)
    assert "found in both images of 2 of 3 pairs; at least 6 are needed" in err
    assert "inner corners" in err
    assert not (tmp_path / "rig.yaml").exists()


def test_a_missing_folder_or_side_or_no_pairs_is_one_line(tmp_path, pairs, capsys):
    assert calibrate(tmp_path / "nowhere", tmp_path / "rig.yaml") == 2
    assert "nowhere: no such folder" in one_line_error(capsys)
    (tmp_path / "left").mkdir()
    assert calibrate(tmp_path, tmp_path / "rig.yaml") == 2
    assert "no right/ folder" in one_line_error(capsys)
    write_pairs(tmp_path, pairs[:1], names=["a.png"])
    (tmp_path / "right" / "a.png").rename(tmp_path / "right" / "b.png")
    assert calibrate(tmp_path, tmp_path / "rig.yaml") == 2
    assert "no image pairs" in one_line_error(capsys)


@pytest.mark.parametrize(
    ("board", "square", "says"),
    [
        ("9", "25", "argument --board: expected COLSxROWS inner corners"),
        ("9x6x2", "25", "argument --board: expected COLSxROWS"),
        ("2x6", "25", "--board 2x6: a chessboard needs 3 to 50 inner corners"),
        ("7x7", "25", "--board 7x7: a 7x7 board is square"),
        ("9x6", "0", "argument --square-mm: expected a number in [1, 1000], got '0'"),
        ("9x6", "nan", "argument --square-mm: expected a number"),
        ("9x6", "wide", "argument --square-mm: expected a number"),
    ],
)
def test_a_bad_board_or_square_is_refused_by_name(tmp_path, pairs, capsys, board, square, says):
    write_pairs(tmp_path, pairs[:1])
    try:
        code = calibrate(tmp_path, tmp_path / "rig.yaml", board=board, square=square)
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    assert code == 2
    assert says in one_line_error(capsys)


def test_an_output_over_an_input_is_refused(tmp_path, pairs, capsys):
    write_pairs(tmp_path, pairs[:1])
    assert calibrate(tmp_path, tmp_path / "left" / "000000.png") == 2
    assert "refusing to write over the input" in one_line_error(capsys)
