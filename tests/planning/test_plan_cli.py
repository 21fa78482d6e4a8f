"""``ballbot plan`` given careless input.

One line and exit 2, or a typed failure: never a traceback, a hang, or a path it should not
have planned.
"""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest

from ballbot.cli import main
from ballbot.planning.mprim import format_mprim
from ballbot.planning.primitives import Lattice, motion_primitives
from ballbot.table_files import KEY_NAME, SUM_NAME, arrays_digest

START = ["--start", "-3,-2,0"]
MPRIM = format_mprim(Lattice(), motion_primitives(Lattice()))


def one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("ballbot: ") and err.count("\n") == 1, err
    return err


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--goal", "1e300,3,0"], "--goal 1e+300,3,0: X must be within +-100 m"),
        (["--goal", "3,-500,0"], "Y must be within +-100 m"),
        (["--goal", "3,3,1e300"], "THETA_DEG must be within +-360"),
        (["--ball", "3,1e20"], "--ball 3,1e+20: Y must be within +-100 m"),
        (["--goal", "3,3,0", "--obstacle", "0,0,1e9"], "the radius must be positive and at most"),
        (["--goal", "3,3,0", "--obstacle", "1e9,0,1"], "--obstacle 1e+09,0,1: X must be within"),
        (["--goal", "3,3,0", "--goal-tolerance-deg", "200"], "--goal-tolerance-deg must be in"),
        (["--goal", "3,3,0", "--goal-tolerance-m", "nan"], "--goal-tolerance-m must be in"),
        (["--goal", "3,3,0", "--goal-tolerance-m", "0"], "--goal-tolerance-m must be in"),
        (["--ball", "3,3", "--goal-tolerance-m", "0.3"], "are for a --goal pose"),
    ],
)
def test_numbers_beyond_their_bounds_are_refused_naming_the_bound(args, fragment, capsys):
    assert main(["plan", *START, *args]) == 2
    assert fragment in one_line(capsys)


def test_a_start_far_off_is_refused_too(capsys):
    assert main(["plan", "--start", "1e300,0,0", "--goal", "3,3,0"]) == 2
    assert "--start 1e+300,0,0: X must be within +-100 m" in one_line(capsys)


@pytest.mark.parametrize("value", ["nan,0,0", "inf,0,0", "0,0,-inf"])
def test_numbers_that_are_not_numbers_are_refused_by_the_parser(value, capsys):
    with pytest.raises(SystemExit) as caught:
        main(["plan", "--start", value, "--goal", "3,3,0"])
    assert caught.value.code == 2
    assert "expected X,Y,THETA_DEG" in capsys.readouterr().err


def mprim_file(tmp_path, text: str | bytes):
    path = tmp_path / "set.mprim"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "set.mprim: empty"),
        (b"\x89PNG\r\n\x1a\n\0\0\0", "set.mprim: not a text file"),
        (MPRIM.replace("additionalactioncostmult: 1", "additionalactioncostmult: -1", 1), ":7: "),
        (MPRIM.replace("resolution_m: 0.175", "resolution_m: 0.35"), "is not in its end cell"),
        (MPRIM.replace("totalnumberofprimitives: 64", "totalnumberofprimitives: 0"), ":3: "),
    ],
    ids=["empty", "binary", "negative cost", "wrong resolution", "no primitives"],
)
def test_a_bad_primitive_file_is_one_line_naming_it(tmp_path, text, fragment, capsys):
    path = mprim_file(tmp_path, text)
    assert main(["plan", *START, "--goal", "3,3,0", "--mprim", path]) == 2
    err = one_line(capsys)
    assert path in err and fragment in err


def test_a_folder_as_the_primitive_file_is_one_line(tmp_path, capsys):
    assert main(["plan", *START, "--goal", "3,3,0", "--mprim", str(tmp_path)]) == 2
    assert "cannot read: Is a directory" in one_line(capsys)


def test_a_set_missing_a_heading_names_the_file(tmp_path, capsys):
    kept = [p for p in motion_primitives(Lattice()) if p.start_angle != 5]
    path = mprim_file(tmp_path, format_mprim(Lattice(), tuple(kept)))
    assert main(["plan", *START, "--goal", "3,3,0", "--mprim", path, "--tables", "none"]) == 2
    err = one_line(capsys)
    assert path in err and "no primitive starts at angle(s) [5] of 8" in err


def test_a_heading_between_the_lattices_is_said_and_a_wider_tolerance_plans_it(tmp_path, capsys):
    assert main(["plan", *START, "--goal", "-6,2.1,160"]) == 1
    out = capsys.readouterr().out
    assert "goal_heading_unreachable: no lattice heading within 10 deg of 160.00 deg" in out
    report = tmp_path / "plan.json"
    args = ["plan", *START, "--goal", "-6,2.1,160", "--goal-tolerance-deg", "25"]
    assert main([*args, "--json", str(report)]) == 0
    data = json.loads(report.read_text())
    assert data["ok"] and abs(data["end_error"]["heading_deg"]) <= 25.0
    assert "ends" in capsys.readouterr().out


def test_start_in_an_obstacle_and_start_at_the_goal(capsys):
    assert main(["plan", *START, "--goal", "3,3,0", "--obstacle=-3,-2,0.3"]) == 1
    assert "start_occupied" in capsys.readouterr().out
    assert main(["plan", "--start=-5.075,-2.1,0", "--goal=-5.075,-2.1,0"]) == 0
    assert "path      0.00 m" in capsys.readouterr().out


def test_an_obstacle_covering_the_map_is_planned_around_not_allocated(capsys):
    assert main(["plan", *START, "--goal", "3,3,0", "--obstacle", "0,0,99"]) == 1
    assert "start_occupied" in capsys.readouterr().out


def test_tables_that_cannot_be_kept_are_warned_about_in_one_line(tmp_path, capsys):
    blocker = tmp_path / "a file"
    blocker.write_text("")
    assert main(["plan", *START, "--ball", "3,-1", "--tables", str(blocker)]) == 0
    err = capsys.readouterr().err
    assert err.startswith("ballbot: warning: cannot keep planner tables in")
    assert err.count("cannot keep planner tables") == 1  # one line, not one per table
    assert "Traceback" not in err and "UserWarning" not in err


def test_forged_tables_are_replaced_and_the_path_is_the_right_one(tmp_path, capsys, monkeypatch):
    """All 1e30, with checksums to match: before, exit 0 with a path of kilometres."""
    args = ["plan", *START, "--ball", "3,-1"]
    assert main(args) == 0  # the session's tables (conftest's $BALLBOT_TABLES)
    right = capsys.readouterr().out.splitlines()[0]
    forged = tmp_path / "tables"
    shutil.copytree(os.environ["BALLBOT_TABLES"], forged)
    for path in forged.glob("*.npz"):
        with np.load(path) as data:
            arrays = {name: data[name] for name in data.files}
        proof = {name: arrays.pop(name) for name in (KEY_NAME, SUM_NAME)}
        arrays = {k: np.full_like(v, 1e30) if v.dtype.kind == "f" else v for k, v in arrays.items()}
        proof[SUM_NAME] = np.array(arrays_digest(arrays))
        np.savez(path, **arrays, **proof)
    assert main([*args, "--tables", str(forged)]) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines()[0] == right
    assert captured.err.count("implausible tables") == len(list(forged.glob("*.npz")))
