"""The command as a careless user meets it.

Outputs that would destroy inputs or each other, a full disk, a pipe closed early, an unexpected
error, images too big to decode.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from ballbot.cli import main
from ballbot.cli.detect import image_header_size
from ballbot.cli.errors import CliError
from ballbot.cli.output import check_outputs, unique_names, write_json

SCENARIOS = Path(__file__).parent.parent / "scenarios"
QUICK = """
name = "quick"
duration_s = 0.5
[robot]
start = [-6.0, -3.0, 0.0]
[sim]
cameras = false
[[driver.steps]]
duration_s = 0.5
speed_mps = 0.5
[[metrics]]
name = "d"
kind = "distance"
"""


@pytest.mark.sim  # runs the twin
def test_a_report_onto_the_scenario_is_refused_and_the_scenario_kept(tmp_path, capsys):
    scenario = tmp_path / "quick.toml"
    scenario.write_text(QUICK)
    assert main(["sim", "run", str(scenario), "--report", str(scenario)]) == 2
    assert "refusing to write over the input" in capsys.readouterr().err
    assert scenario.read_text() == QUICK
    report = tmp_path / "same.json"
    assert main(["sim", "run", str(scenario), "--report", str(report), "--rrd", str(report)]) == 2
    assert "same file" in capsys.readouterr().err
    assert main(["sim", "run", str(scenario), "--report", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err


def test_output_folders_are_checked_before_the_run(tmp_path):
    with pytest.raises(CliError, match="cannot make folder"):
        check_outputs([], [Path("/proc/no/such/report.json")])
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(CliError, match="cannot make folder"):
        check_outputs([], [blocker / "report.json"])


def test_a_failed_write_leaves_the_previous_report_whole(tmp_path, monkeypatch):
    report = tmp_path / "report.json"
    write_json(report, {"run": 1})

    def full_disk(self, text, encoding=None):
        with open(self, "w", encoding=encoding) as file:  # noqa: PTH123 - half a file, then
            file.write(text[:3])
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "write_text", full_disk)
    with pytest.raises(CliError, match="No space left on device"):
        write_json(report, {"run": 2})
    monkeypatch.undo()
    assert json.loads(report.read_text()) == {"run": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["report.json"]  # no partial file left


@pytest.mark.sim  # runs the twin
def test_suite_reports_of_inputs_with_one_name_do_not_overwrite_each_other(tmp_path):
    for folder in ("near", "far"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "quick.toml").write_text(QUICK.replace("quick", folder))
    reports = tmp_path / "reports"
    assert main(["sim", "suite", str(tmp_path / "near"), str(tmp_path / "far"), "--report-dir",
                 str(reports), "--hal", "direct"]) == 0  # fmt: skip
    names = {json.loads(p.read_text())["scenario"]: p.name for p in reports.iterdir()}
    assert names == {"near": "near_quick.json", "far": "far_quick.json"}


def test_unique_names():
    paths = [Path("a/x.toml"), Path("b/x.toml"), Path("b/y.toml"), Path("b/x.toml")]
    assert unique_names(paths, ".json") == ["a_x.json", "b_x.json", "y.json", "b_x.2.json"]


def test_an_unexpected_error_is_one_line_and_exit_3_with_the_traceback_on_request(
    tmp_path, monkeypatch, capsys
):
    import ballbot.cli.sim as sim_cli  # noqa: PLC0415

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug\nover two lines")

    monkeypatch.setattr(sim_cli, "run_one", broken)
    scenario = tmp_path / "quick.toml"
    scenario.write_text(QUICK)
    assert main(["sim", "run", str(scenario)]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "ZeroDivisionError: a bug over two lines" in err
    assert "--debug" in err and "Traceback" not in err
    assert main(["--debug", "sim", "run", str(scenario)]) == 3
    assert "Traceback" in capsys.readouterr().err


def test_output_piped_into_a_reader_that_has_gone_ends_quietly(tmp_path):
    cv2.imwrite(str(tmp_path / "court.png"), np.zeros((24, 32, 3), np.uint8))
    # ``true`` exits at once, long before the command has imported what it needs and prints.
    command = f"{sys.executable} -m ballbot.cli detect {tmp_path} | true"
    done = subprocess.run(
        ["bash", "-o", "pipefail", "-c", command], capture_output=True, text=True, timeout=120
    )
    assert done.stderr == ""
    assert done.returncode == 141  # 128 + SIGPIPE, as if killed by it


def _png_claiming(tmp_path: Path, width: int, height: int) -> Path:
    """A small PNG whose header says it is ``width`` x ``height``."""
    ok, data = cv2.imencode(".png", np.zeros((8, 8, 3), np.uint8))
    data = data.tobytes()
    ihdr = struct.pack(">II", width, height) + data[24:29]
    crc = struct.pack(">I", zlib.crc32(b"IHDR" + ihdr) & 0xFFFFFFFF)
    path = tmp_path / f"claims_{width}x{height}.png"
    path.write_bytes(data[:16] + ihdr + crc + data[33:])
    return path


def test_an_image_too_big_to_decode_is_skipped_and_the_rest_run(tmp_path, capsys):
    huge = _png_claiming(tmp_path, 20000, 20000)
    assert image_header_size(huge) == (20000, 20000)
    good = tmp_path / "good.png"
    cv2.imwrite(str(good), np.zeros((240, 320, 3), np.uint8))
    assert main(["detect", str(huge), str(good)]) == 0
    captured = capsys.readouterr()
    assert "20000x20000 is too large to decode" in captured.err
    assert "good.png: 0 balls" in captured.out


def test_jpeg_header_size_and_special_files(tmp_path, capsys):
    photo = tmp_path / "photo.jpg"
    cv2.imwrite(str(photo), np.zeros((48, 64, 3), np.uint8))
    assert image_header_size(photo) == (64, 48)
    fifo = tmp_path / "fifo.png"
    os.mkfifo(fifo)  # decoding it would block
    assert main(["detect", str(fifo), str(photo)]) == 0
    assert "fifo.png: not a regular file" in capsys.readouterr().err


@pytest.mark.parametrize("tilt", ["nan", "inf", "91"])
def test_detect_refuses_a_tilt_out_of_range(tilt):
    with pytest.raises(SystemExit) as caught:
        main(["detect", "x.png", "--tilt-deg", tilt])
    assert caught.value.code == 2


def test_detect_refuses_a_tilt_it_would_ignore(tmp_path, capsys):
    """Without --calib the uncalibrated path ignores the tilt: saying so beats a silent default."""
    image = tmp_path / "court.png"
    cv2.imwrite(str(image), np.full((240, 320, 3), 90, np.uint8))
    assert main(["detect", str(image), "--tilt-deg", "20"]) == 2
    assert "--tilt-deg is the calibrated camera's tilt: give --calib too" in capsys.readouterr().err


def test_detect_with_the_camera_looking_up_or_down_finds_nothing_and_does_not_crash(
    tmp_path, capsys
):
    from ballbot.geometry import ballbot_robot  # noqa: PLC0415
    from ballbot.hal.calibration import ideal_rig_calibration  # noqa: PLC0415
    from ballbot.hal.calibration_file import save_rig_calibration  # noqa: PLC0415

    calib = tmp_path / "calib.yaml"
    save_rig_calibration(calib, ideal_rig_calibration(ballbot_robot()))
    image = tmp_path / "court.png"
    cv2.imwrite(str(image), np.full((240, 320, 3), 90, np.uint8))
    for tilt in ("-90", "-60", "90"):
        assert main(["detect", str(image), "--calib", str(calib), "--tilt-deg", tilt]) == 0
    assert capsys.readouterr().out.count("0 balls") == 3


@pytest.mark.sim  # runs the twin
def test_a_link_that_cannot_be_set_up_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    from ballbot.hal.serial_robot import HandshakeFailed  # noqa: PLC0415
    from sim import runner  # noqa: PLC0415

    def no_handshake(*args, **kwargs):
        raise HandshakeFailed("no HELLO_ACK from /dev/pts/9 after 100 HELLOs 0.05 s apart")

    monkeypatch.setattr(runner, "run_scenario", no_handshake)
    scenario = tmp_path / "quick.toml"
    scenario.write_text(QUICK)
    assert main(["sim", "run", str(scenario), "--hal", "serial"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "HandshakeFailed: no HELLO_ACK" in err and "quick.toml" in err


@pytest.mark.sim  # runs the twin
def test_an_output_onto_a_fifo_is_refused_and_the_fifo_kept(tmp_path, capsys):
    scenario = tmp_path / "quick.toml"
    scenario.write_text(QUICK)
    fifo = tmp_path / "report.json"
    os.mkfifo(fifo)
    assert main(["sim", "run", str(scenario), "--report", str(fifo)]) == 2
    assert "a device or a FIFO, not a file" in capsys.readouterr().err
    assert fifo.is_fifo()


def test_plan_and_detect_refuse_outputs_onto_their_inputs_before_any_work(tmp_path, capsys):
    from ballbot.geometry import ballbot_robot  # noqa: PLC0415
    from ballbot.hal.calibration import ideal_rig_calibration  # noqa: PLC0415
    from ballbot.hal.calibration_file import save_rig_calibration  # noqa: PLC0415
    from ballbot.planning.mprim import save_mprim  # noqa: PLC0415
    from ballbot.planning.primitives import Lattice, motion_primitives  # noqa: PLC0415

    prims = tmp_path / "set.mprim"
    save_mprim(prims, Lattice(), motion_primitives(Lattice()))
    kept = prims.read_text()
    plan = ["plan", "--start=3,3,0", "--ball", "5,3", "--tables", str(tmp_path / "tables")]
    assert main([*plan, "--mprim", str(prims), "--json", str(prims)]) == 2
    assert "refusing to write over the input" in capsys.readouterr().err
    assert prims.read_text() == kept
    same = tmp_path / "same.png"
    assert main([*plan, "--json", str(same), "--png", str(same)]) == 2
    assert "same file" in capsys.readouterr().err
    assert main([*plan, "--png", str(tmp_path / "picture")]) == 2
    assert "an image is written as .png" in capsys.readouterr().err
    assert not same.exists() and not (tmp_path / "tables").exists()  # refused before planning
    calib = tmp_path / "calib.yaml"
    save_rig_calibration(calib, ideal_rig_calibration(ballbot_robot()))
    image = tmp_path / "court.png"
    cv2.imwrite(str(image), np.zeros((240, 320, 3), np.uint8))
    assert main(["detect", str(image), "--calib", str(calib), "--json", str(calib)]) == 2
    assert "refusing to write over the input" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [[], ["bogus"], ["sim", "run", "x.toml", "--seed", "abc"], ["plan", "--start", "3,3,0,1"]],
    ids=["nothing", "unknown command", "bad seed", "bad start"],
)
def test_argument_errors_are_one_line_with_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as caught:
        main(argv)
    assert caught.value.code == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("ballbot: ") and "--help" in line
