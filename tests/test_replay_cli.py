"""`ballbot sim run --record` and `ballbot replay`: a twin run replayed through a new stack."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ballbot.cli import main
from tests.mission.test_replay import tampered

SCENARIOS = Path(__file__).parent.parent / "scenarios"


def short_fig8a(tmp_path: Path, seconds: float = 3.0) -> Path:
    """Fig. 8a's goto (the filter on, the planner, Stanley, the cameras), cut short."""
    text = (SCENARIOS / "track_fig8a.toml").read_text()
    path = tmp_path / "fig8a.toml"
    path.write_text(text.replace("duration_s = 16.0", f"duration_s = {seconds}", 1))
    return path


@pytest.fixture(scope="module")
def twin_recording(tmp_path_factory) -> Path:
    pytest.importorskip("mujoco")
    folder = tmp_path_factory.mktemp("twin")
    log = folder / "run.mcap"
    code = main(["sim", "run", str(short_fig8a(folder)), "--quiet", "--record", str(log)])
    assert code in (0, 1)  # 3 s of a 16 s goto: judged short; only the recording matters
    return log


@pytest.mark.sim
@pytest.mark.render
def test_a_recorded_twin_run_replays_identical_twice(twin_recording, tmp_path, capsys):
    for k in range(2):
        report = tmp_path / f"replay{k}.json"
        assert main(["replay", str(twin_recording), "--report", str(report)]) == 0
        out = capsys.readouterr().out
        assert out.startswith("identical:")
        data = json.loads(report.read_text())
        assert data["result"] == "identical" and data["source"] == "sim"
        assert data["events"] > 180 and data["commands"] > 100


@pytest.mark.sim
@pytest.mark.render
def test_a_tampered_twin_recording_exits_1_with_the_first_divergence(
    twin_recording, tmp_path, capsys
):
    bad = tampered(twin_recording, tmp_path / "bad.mcap", 1.5)
    report = tmp_path / "bad.json"
    assert main(["replay", str(bad), "--report", str(report)]) == 1
    out = capsys.readouterr().out
    assert out.startswith("diverged at t = 1.5") and "recorded DriveCommand(" in out
    divergence = json.loads(report.read_text())["divergence"]
    assert divergence["recorded"] != divergence["replayed"]


def test_replay_of_a_file_that_is_no_recording_exits_2(tmp_path, capsys):
    path = tmp_path / "x.mcap"
    path.write_bytes(b"\x89MCAP0\r\n")  # the magic and nothing else
    assert main(["replay", str(path)]) == 2
    assert "not a ballbot run recording" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "missing.mcap")]) == 2
