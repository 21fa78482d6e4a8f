"""The ballbot command: exit codes, one-line errors, reports and snapshots."""

from __future__ import annotations

import contextlib
import json
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from ballbot.cli import main

SCENARIOS = Path(__file__).parent.parent / "scenarios"


@pytest.mark.sim
def test_sim_run_writes_the_report_and_exits_0_on_success(tmp_path, capsys):
    report = tmp_path / "out" / "report.json"
    code = main(
        [
            "sim",
            "run",
            str(SCENARIOS / "pickup_straight.toml"),
            "--report",
            str(report),
            "--seed",
            "3",
        ]
    )
    assert code == 0
    data = json.loads(report.read_text())
    assert data["success"] is True and data["seed"] == 3
    assert "PASS" in capsys.readouterr().out


@pytest.mark.sim
def test_sim_run_exits_1_when_a_criterion_fails(tmp_path):
    failing = (
        (SCENARIOS / "pickup_straight.toml")
        .read_text()
        .replace('op = ">="\nvalue = 1', 'op = ">="\nvalue = 2')
    )
    path = tmp_path / "failing.toml"
    path.write_text(failing)
    assert main(["sim", "run", str(path), "--quiet"]) == 1


def test_a_bad_scenario_file_exits_2_with_one_line_naming_file_and_key(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(
        (SCENARIOS / "pickup_straight.toml")
        .read_text()
        .replace('lighting = "midday"', 'lighting = "noon"')
    )
    assert main(["sim", "run", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert str(path) in err and "court.lighting" in err and "midday" in err


def test_a_missing_scenario_file_exits_2(capsys):
    assert main(["sim", "run", "no/such/file.toml"]) == 2
    assert "no such scenario file" in capsys.readouterr().err


def test_a_bad_seed_is_an_argument_error():
    with pytest.raises(SystemExit) as caught:
        main(["sim", "run", "x.toml", "--seed", "-4"])
    assert caught.value.code == 2


@pytest.mark.sim
@pytest.mark.render
def test_snapshot_writes_the_stereo_pair(tmp_path):
    assert main(["sim", "snapshot", str(SCENARIOS / "default.toml"), "--out", str(tmp_path)]) == 0
    left, right = (cv2.imread(str(tmp_path / f"{side}.png")) for side in ("left", "right"))
    assert left.shape == (240, 320, 3) and right.shape == (240, 320, 3)
    assert (left != right).any()


@pytest.mark.sim
def test_suite_runs_a_directory_and_prints_a_table(tmp_path, capsys):
    for name in ("pickup_straight", "drive_square"):
        (tmp_path / f"{name}.toml").write_text((SCENARIOS / f"{name}.toml").read_text())
    assert main(["sim", "suite", str(tmp_path), "--report-dir", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert "pickup_straight" in out and "drive_square" in out and "PASS" in out
    assert (tmp_path / "r" / "drive_square.json").is_file()


@pytest.mark.sim
def test_no_offscreen_gl_is_a_clear_error_not_a_traceback(tmp_path, capsys, monkeypatch):
    import sim.rendering

    def broken_renderer(*args, **kwargs):
        raise RuntimeError("gladLoadGL error")

    monkeypatch.setattr(sim.rendering.mujoco, "Renderer", broken_renderer)
    assert main(["sim", "snapshot", str(SCENARIOS / "default.toml"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "offscreen rendering failed" in err and "libegl1" in err and "cameras = false" in err


@pytest.mark.sim
def test_sim_run_through_the_serial_link_reports_the_link(tmp_path):
    report = tmp_path / "r.json"
    assert (
        main(
            [
                "sim",
                "run",
                str(SCENARIOS / "link_loss.toml"),
                "--hal",
                "serial",
                "--report",
                str(report),
                "--quiet",
            ]
        )
        == 0
    )
    data = json.loads(report.read_text())
    assert data["hal"] == "serial" and data["link"]["frames_received"] > 0


@pytest.mark.sim
def test_link_corruption_without_the_serial_link_is_refused(capsys):
    assert (
        main(["sim", "run", str(SCENARIOS / "drive_square.toml"), "--link-corruption", "0.01"]) == 2
    )
    assert "--hal serial" in capsys.readouterr().err


@pytest.mark.parametrize("corruption", ["1.5", "0.3", "nan", "-0.01"])
def test_link_corruption_must_be_one_a_link_can_carry(corruption, capsys):
    with pytest.raises(SystemExit):
        main(["sim", "run", "x.toml", "--hal", "serial", "--link-corruption", corruption])
    assert "expected a number in [0, 0.05]" in capsys.readouterr().err


def test_detect_reports_each_image_skips_unreadable_ones_and_writes_json(tmp_path, capsys):
    good = tmp_path / "court.png"
    image = np.zeros((240, 320, 3), np.uint8)
    image[:] = (77, 107, 61)
    cv2.circle(image, (100, 150), 7, (80, 250, 225), -1)
    cv2.line(image, (0, 200), (319, 150), (235, 235, 235), 4)
    cv2.imwrite(str(good), image)
    broken = tmp_path / "broken.jpg"
    broken.write_bytes(b"not a jpeg")
    out = tmp_path / "detections.json"
    assert (
        main(
            [
                "detect",
                str(tmp_path),
                str(tmp_path / "missing.png"),
                "--json",
                str(out),
                "--draw",
                str(tmp_path / "drawn"),
            ]
        )
        == 0
    )
    captured = capsys.readouterr()
    assert "broken.jpg" in captured.err and "missing.png" in captured.err
    data = json.loads(out.read_text())
    (entry,) = data["images"].values()
    assert len(entry["balls"]) == 1 and entry["balls"][0]["box_xywh"][0] == pytest.approx(93, abs=2)
    assert len(entry["lines"]) == 1
    assert data["skipped"] == 2
    assert (tmp_path / "drawn" / "court_detections.png").is_file()


def test_detect_with_a_calibration_checks_the_image_size(tmp_path, capsys):
    from ballbot.geometry import ballbot_robot
    from ballbot.hal.calibration import ideal_rig_calibration
    from ballbot.hal.calibration_file import save_rig_calibration

    calib = tmp_path / "calib.yaml"
    save_rig_calibration(calib, ideal_rig_calibration(ballbot_robot()))
    big = tmp_path / "big.png"
    cv2.imwrite(str(big), np.zeros((480, 640, 3), np.uint8) + 90)
    assert main(["detect", str(big), "--calib", str(calib)]) == 2  # nothing readable left
    assert "640x480" in capsys.readouterr().err


def short_lap(tmp_path: Path, seconds: float = 3.5) -> Path:
    """The localization lap, cut short."""
    text = (SCENARIOS / "localize_lap.toml").read_text()
    path = tmp_path / "short_lap.toml"
    path.write_text(text.replace("duration_s = 36.0", f"duration_s = {seconds}", 1))
    return path


@pytest.mark.sim
@pytest.mark.render
def test_sim_run_writes_a_rerun_recording_with_particles_and_the_left_image(tmp_path, capsys):
    rr_chunk = pytest.importorskip("rerun.chunk")
    rrd = tmp_path / "rec" / "lap.rrd"
    code = main(["sim", "run", str(short_lap(tmp_path)), "--quiet", "--rrd", str(rrd)])
    assert code in (0, 1)  # judged on 3.5 s of a 36 s lap: only the recording matters here
    assert f"recording {rrd}" in capsys.readouterr().out
    entities = set(rr_chunk.RrdReader(rrd).store().schema().entity_paths())
    assert {
        "/court/lines",
        "/court/particles",
        "/court/robot/truth",
        "/court/robot/mcl",
        "/camera/left",
        "/camera/left/detected",
        "/camera/left/expected_0",
        "/series/particles/ess_particles",
        "/series/m/position_error_m/mcl",
        "/court/surface",
        "/court/robot/truth/cam_left",
        "/court/balls/truth",
    } <= entities


def test_rrd_without_the_viz_extra_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    pytest.importorskip("mujoco")
    monkeypatch.setitem(sys.modules, "rerun", None)  # as if rerun-sdk were not installed
    monkeypatch.delitem(sys.modules, "ballbot.telemetry.rerun_backend", raising=False)
    path = SCENARIOS / "drive_square.toml"
    assert main(["sim", "run", str(path), "--rrd", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "viz" in err and "pip install" in err


def test_an_unknown_lighting_override_is_an_argument_error():
    with pytest.raises(SystemExit):
        main(["sim", "run", "x.toml", "--lighting", "dusk"])


@pytest.mark.sim
def test_lighting_override_reaches_the_twin(tmp_path, monkeypatch):
    import sim.runner

    seen = []
    real = sim.runner.run_scenario

    def spy(scenario, *args, **kwargs):
        seen.append(scenario.court.lighting.value)
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(sim.runner, "run_scenario", spy)
    path = SCENARIOS / "drive_square.toml"
    assert main(["sim", "run", str(path), "--quiet", "--lighting", "sunset"]) == 0
    assert seen == ["sunset"]


def test_plan_writes_the_path_and_a_picture(tmp_path, capsys):
    out_json, out_png = tmp_path / "plan.json", tmp_path / "plan.png"
    args = ["plan", "--start", "-3,-2,0", "--ball", "3,-1", "--obstacle", "-1,-5,0.4"]
    assert main([*args, "--json", str(out_json), "--png", str(out_png)]) == 0
    data = json.loads(out_json.read_text())
    assert data["ok"] and data["failure"] is None
    assert data["path"]["length_m"] > 10 and data["stats"]["expansions"] > 0
    assert len(data["path"]["poses"]) == len(data["path"]["reverse"]) + 1
    image = cv2.imread(str(out_png))
    assert image is not None and image.shape[1] > image.shape[0]
    assert "path" in capsys.readouterr().out


def test_plan_without_a_path_exits_1_and_says_why(capsys):
    assert main(["plan", "--start", "-9,0,0", "--goal", "0,0,0"]) == 1
    assert "goal_occupied" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--start", "-3,-2", "--ball", "3,-1"], "expected X,Y,THETA_DEG"),
        (["--start", "-3,-2,0"], "exactly one of --goal"),
        (["--start", "-3,-2,0", "--ball", "3,x"], "expected X,Y"),
        (["--start", "-3,-2,0", "--ball", "3,1", "--obstacle", "1,1,-2"], "must be positive"),
        (["--start", "-3,-2,0", "--ball", "3,1", "--mprim", "no/such.mprim"], "cannot read"),
        (
            ["--start", "-3,-2,0", "--ball", "3,1", "--headings", "16", "--mprim", "a.mprim"],
            "the primitive file sets the headings",
        ),
    ],
)
def test_bad_plan_arguments_get_one_clear_line(args, fragment, capsys):
    with pytest.raises(SystemExit) if "expected" in fragment else contextlib.nullcontext():
        assert main(["plan", *args]) == 2
    assert fragment in capsys.readouterr().err


def test_plan_refuses_primitives_the_car_cannot_drive(tmp_path, capsys):
    spin = tmp_path / "spin.mprim"
    spin.write_text(
        "resolution_m: 0.175\nnumberofangles: 8\ntotalnumberofprimitives: 1\nprimID: 0\n"
        "startangle_c: 0\nendpose_c: 0 0 1\nadditionalactioncostmult: 1\nintermediateposes: 2\n"
        "0.0 0.0 0.0\n0.0 0.0 0.785398\n"
    )
    args = ["plan", "--start", "-3,-2,0", "--ball", "3,-1", "--mprim", str(spin)]
    assert main(args) == 2
    assert "--allow-tight-turns" in capsys.readouterr().err


def test_plan_keeps_its_tables_and_reads_them_next_time(tmp_path, monkeypatch, capsys):
    """Each call is a new process's: its tables come from the folder or are computed."""
    from ballbot.planning import tables

    folder = tmp_path / "tables"
    args = ["plan", "--start", "-9,-3,0", "--ball", "-6,-2.5", "--tables", str(folder)]
    assert main(args) == 0
    kept = sorted(folder.iterdir())
    assert len(kept) == 4 and all(p.suffix == ".npz" for p in kept)
    first = capsys.readouterr().out

    def no_computing(*args, **kwargs):
        raise AssertionError("computed instead of read")

    monkeypatch.setattr(tables, "cost_to_go", no_computing)
    monkeypatch.setattr(tables, "through_gate", no_computing)
    assert main(args) == 0
    assert capsys.readouterr().out.splitlines()[0] == first.splitlines()[0]  # the same path

    monkeypatch.undo()
    monkeypatch.setenv("BALLBOT_TABLES", "none")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert main(args[:-2]) == 0
    assert not (tmp_path / "home").exists()  # kept nowhere, not in the default folder either
    monkeypatch.delenv("BALLBOT_TABLES")
    assert main(args[:-2]) == 0
    assert len(list((tmp_path / "home/.cache/ballbot/planner").iterdir())) == 4
