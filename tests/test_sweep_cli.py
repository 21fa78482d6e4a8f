"""``ballbot sim sweep | materialize`` end to end, on short runs of the twin."""

from __future__ import annotations

import contextlib
import json
import os
import re
import secrets
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ballbot.cli import main
from ballbot.cli.sweep import _longest_s, load_spec
from ballbot.cli.sweep_results import ResultsFile, summarize, wilson_interval
from ballbot.scenario import load_scenario
from tests.test_sweep_pool import running

pytestmark = pytest.mark.sim

ROOT = Path(__file__).parent.parent
WALL_CLOCK = ("wall_time_s", "real_time_factor", "source")  # all a report may vary in


def short_spec(folder: Path) -> Path:
    """Six-second pickups (no cameras): the start drawn in the backcourt, any lighting."""
    path = folder / "short.toml"
    path.write_text(
        f'base = "{ROOT / "scenarios" / "pickup_straight.toml"}"\nruns = 4\nseed = 11\n'
        '[[vary]]\nkey = "robot.start"\nkind = "pose"\nx = [-9.5, -8.5]\ny = [-3.3, -2.7]\n'
        "heading_deg = [-8.0, 8.0]\n"
        '[[vary]]\nkey = "court.lighting"\nkind = "choice"\nvalues = ["midday", "overcast"]\n',
        encoding="utf-8",
    )
    return path


def comparable(record: dict) -> dict:
    """A record without what the wall clock sets."""
    report = {k: v for k, v in record["report"].items() if k not in WALL_CLOCK}
    return {**{k: v for k, v in record.items() if k != "wall_s"}, "report": report}


def records(out: Path) -> list[dict]:
    lines = (out / "results.jsonl").read_text().splitlines()
    return sorted((json.loads(line) for line in lines), key=lambda r: r["index"])


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("sweep")
    spec = short_spec(folder)
    out = folder / "one"
    assert main(["sim", "sweep", str(spec), "--out", str(out), "--workers", "1"]) in (0, 1)
    return spec, out


def test_a_sweep_writes_a_record_per_run_and_a_summary(one_worker, capsys):
    spec, out = one_worker
    got = records(out)
    assert [r["index"] for r in got] == [0, 1, 2, 3]
    assert all(r["status"] == "ok" and r["report"]["sim_time_s"] == 6.0 for r in got)
    assert len({r["seed"] for r in got}) == 4
    summary = json.loads((out / "summary.json").read_text())
    passed = sum(r["success"] for r in got)
    assert summary["done"] == 4 and summary["passed"] == passed
    assert summary["pass_rate_ci95"] == pytest.approx(wilson_interval(passed, 4), abs=1e-6)
    stats = summary["metrics"]["balls_collected"]
    assert stats["p10"] <= stats["median"] <= stats["p90"] and stats["runs"] == 4
    assert (out / "summary.png").stat().st_size > 10_000


def test_one_and_two_workers_give_the_same_runs(one_worker, tmp_path):
    spec, out = one_worker
    two = tmp_path / "two"
    assert main(["sim", "sweep", str(spec), "--out", str(two), "--workers", "2"]) in (0, 1)
    assert [comparable(r) for r in records(two)] == [comparable(r) for r in records(out)]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_the_ray_backend_on_a_local_cluster_gives_the_same_runs(one_worker, tmp_path):
    pytest.importorskip("ray")
    spec, out = one_worker
    # The cluster and its client agree on authentication, as docs/sweeps.md says to set up a
    # cluster: a token of this test's own, not whatever ~/.ray holds from another Ray. The
    # sweep runs in its own process, as a user's does (Ray reads its settings once).
    env = {**os.environ, "RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(32)}
    ray = str(Path(sys.executable).parent / "ray")
    port = free_port()
    start = [ray, "start", "--head", f"--port={port}", "--num-cpus=2", "--disable-usage-stats"]
    subprocess.run([*start, "--include-dashboard=false"], check=True, capture_output=True, env=env)
    try:
        command = [sys.executable, "-m", "ballbot.cli", "sim", "sweep", str(spec), "--out"]
        command += [str(tmp_path / "ray"), "--backend", "ray", "--ray-address", f"127.0.0.1:{port}"]
        sweep = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    finally:
        subprocess.run([ray, "stop", "--force"], check=False, capture_output=True, env=env)
    assert sweep.returncode in (0, 1), sweep.stderr[-2000:]
    assert [comparable(r) for r in records(tmp_path / "ray")] == [
        comparable(r) for r in records(out)
    ]


def test_a_killed_sweep_resumes_losing_nothing_and_repeating_nothing(one_worker, tmp_path):
    spec, out = one_worker
    folder = tmp_path / "killed"
    command = [sys.executable, "-m", "ballbot.cli", "sim", "sweep", str(spec)]
    command += ["--out", str(folder), "--workers", "1", "--runs", "6"]
    sweep = subprocess.Popen(command, start_new_session=True, stderr=subprocess.PIPE)
    results = folder / "results.jsonl"
    wait_for_runs(sweep, 2, timeout_s=240.0)
    os.killpg(sweep.pid, signal.SIGKILL)  # the sweep and its workers, midway
    sweep.wait()
    before = results.read_text().splitlines()
    assert 2 <= len(before) < 6
    with results.open("a") as file:
        file.write('{"index": 5, "seed": 12')  # a line the kill cut short
    resume = ["sim", "sweep", str(spec), "--out", str(folder), "--runs", "6", "--resume"]
    assert main([*resume, "--workers", "2"]) in (0, 1)
    after = results.read_text().splitlines()
    assert after[: len(before)] == before  # nothing lost, nothing rewritten
    assert sorted(json.loads(line)["index"] for line in after) == list(range(6))
    assert [comparable(r) for r in records(folder)[:4]] == [comparable(r) for r in records(out)]


def wait_for_runs(sweep: subprocess.Popen, runs: int, timeout_s: float) -> bool:
    """Block until the sweep's progress says ``runs`` runs are done (False: it ended, or timed out).

    Its stderr is a pipe, so the progress is a line per finished run, written after the run's
    record; the lines are read as they come (``select`` on the pipe), not polled for.
    """
    fd, said = sweep.stderr.fileno(), b""
    deadline = time.monotonic() + timeout_s
    while (left := deadline - time.monotonic()) > 0 and select.select([fd], [], [], left)[0]:
        chunk = os.read(fd, 65536)
        if not chunk:
            return False
        said += chunk
        done = [int(n) for n in re.findall(rb"^  runs +(\d+) /", said, flags=re.MULTILINE)]
        if done and max(done) >= runs:
            return True
    return False


def children_of(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (Linux's /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, IndexError, ValueError):
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(stat.parent.name))
    return found


def test_a_terminated_sweep_stops_its_workers_and_says_how_to_resume(one_worker, tmp_path):
    spec, _ = one_worker
    folder = tmp_path / "terminated"
    command = [sys.executable, "-m", "ballbot.cli", "sim", "sweep", str(spec)]
    command += ["--out", str(folder), "--workers", "2", "--runs", "6"]
    sweep = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    assert wait_for_runs(sweep, 1, timeout_s=240.0)
    workers = children_of(sweep.pid)
    assert workers
    exits = [os.pidfd_open(pid) for pid in workers]  # each readable once its worker has ended
    try:
        sweep.terminate()  # SIGTERM, as a batch queue's time limit sends
        _, err = sweep.communicate(timeout=60)
        assert sweep.returncode == 130 and "--resume" in err
        ended = set()
        deadline = time.monotonic() + 10.0
        while len(ended) < len(exits) and (left := deadline - time.monotonic()) > 0:
            ended |= set(select.select([fd for fd in exits if fd not in ended], [], [], left)[0])
    finally:
        for fd in exits:
            os.close(fd)
    assert not [pid for pid in workers if running(pid)]


def test_runs_past_the_timeout_are_recorded_with_a_command_to_run_each_alone(tmp_path, capsys):
    spec = short_spec(tmp_path)  # runs of a minute: far past the timeout
    spec.write_text(
        spec.read_text() + '[[vary]]\nkey = "duration_s"\nkind = "uniform"\nrange = [60, 61]\n'
    )
    out = tmp_path / "slow"
    argv = ["sim", "sweep", str(spec), "--out", str(out), "--runs", "2", "--timeout-s", "0.2"]
    assert main(argv) == 1
    got = records(out)
    assert [r["status"] for r in got] == ["timeout", "timeout"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["errors"] == {"timeout": 2} and summary["passed"] == 0
    for failure, record in zip(summary["failures"], got, strict=True):
        scenario = load_scenario(failure["scenario"])
        assert scenario.seed == record["seed"]
        assert (
            failure["reproduce"] == f"ballbot sim run {failure['scenario']} --seed {scenario.seed}"
        )
    assert "ballbot sim run" in capsys.readouterr().out


def test_a_materialized_run_reproduces_its_report(one_worker, tmp_path):
    spec, out = one_worker
    scenario_file = tmp_path / "run2.toml"
    assert main(["sim", "materialize", str(spec), "--index", "2", "--out", str(scenario_file)]) == 0
    report_file = tmp_path / "report.json"
    main(["sim", "run", str(scenario_file), "--quiet", "--report", str(report_file)])
    alone = json.loads(report_file.read_text())
    swept = records(out)[2]
    assert comparable({"report": alone})["report"] == comparable(swept)["report"]


@pytest.mark.parametrize(
    ("extra", "said"),
    [
        ('[[vary]]\nkey = "robot.strat"\nkind = "pose"\nregion = "court"\n', "robot.strat"),
        ('[[vary]]\nkey = "duration_s"\nkind = "uniform"\nrange = [4, 4]\n', "empty range"),
        ('[[vary]]\nkey = "balls[2].position"\nkind = "point"\nregion = "court"\n', "balls[2]"),
    ],
)
def test_bad_specs_exit_2_naming_the_key(tmp_path, capsys, extra, said):
    spec = short_spec(tmp_path)
    spec.write_text(spec.read_text() + extra)
    assert main(["sim", "sweep", str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert said in err and "short.toml" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o" / "results.jsonl").exists()


def test_a_folder_with_a_sweep_is_not_overwritten_or_mixed(one_worker, tmp_path, capsys):
    spec, out = one_worker
    before = (out / "results.jsonl").read_text()
    assert main(["sim", "sweep", str(spec), "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    other = tmp_path / "other.toml"
    other.write_text(spec.read_text().replace("seed = 11", "seed = 12"))
    assert main(["sim", "sweep", str(other), "--out", str(out), "--resume"]) == 2
    assert "another spec" in capsys.readouterr().err
    assert (out / "results.jsonl").read_text() == before


def test_a_run_that_cannot_be_drawn_is_a_failure_with_a_command_that_says_why(tmp_path):
    spec = load_spec(str(short_spec(tmp_path)))
    undrawable = {"index": 3, "seed": None, "values": {}, "redraws": 101, "status": "error"}
    undrawable |= {"success": False, "report": None, "error": "Undrawable: no valid scenario"}
    undrawable |= {"wall_s": 0.1, "redraw_problems": ["key 'balls[0].position': in the net"]}
    summary = summarize(spec, [undrawable], {})  # no failures/ file for it
    (failure,) = summary["failures"]
    assert failure["scenario"] is None and "materialize" in failure["reproduce"]
    assert "--index 3" in failure["reproduce"]
    assert summary["redraws"]["by_key"] == {"balls[0].position": 1}


def test_broken_records_in_the_middle_are_dropped_and_their_runs_done_again(tmp_path):
    spec = load_spec(str(short_spec(tmp_path)))
    out = tmp_path / "out"
    out.mkdir()
    whole = {"index": 0, "seed": 1, "values": {}, "redraws": 0, "status": "ok"}
    whole |= {"success": True, "report": {}, "error": None, "wall_s": 1.0}
    lines = [
        whole,
        {"index": 1},  # valid JSON, but not a record: the summary would fail on it
        {**whole, "index": True},
        {**whole, "index": 2, "status": "fine"},
        whole,  # a repeat
    ]
    ResultsFile(out, spec, resume=False)  # the manifest
    (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in lines))
    results = ResultsFile(out, spec, resume=True)
    assert sorted(results.records) == [0]
    assert (results.dropped_lines, results.repeated_lines) == (3, 1)
    assert (out / "results.jsonl").read_text() == json.dumps(whole) + "\n"


def test_bad_options_leave_the_folder_free_for_the_next_sweep(tmp_path, capsys):
    spec = short_spec(tmp_path)
    out = tmp_path / "o"
    argv = ["sim", "sweep", str(spec), "--out", str(out)]
    assert main([*argv, "--ray-address", "127.0.0.1:1"]) == 2  # needs --backend ray
    assert "--backend ray" in capsys.readouterr().err
    assert not (out / "sweep.json").exists()
    ResultsFile(out, load_spec(str(spec)), resume=False)  # a sweep started, no run ended yet
    ResultsFile(out, load_spec(str(spec)), resume=False)  # is no sweep to refuse


def test_an_out_that_is_a_file_is_refused_as_such(tmp_path, capsys):
    spec = short_spec(tmp_path)
    assert main(["sim", "sweep", str(spec), "--out", str(spec)]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_the_default_timeout_allows_for_the_longest_drawn_duration(tmp_path):
    spec = short_spec(tmp_path)
    spec.write_text(
        spec.read_text() + '[[vary]]\nkey = "duration_s"\nkind = "uniform"\nrange = [4, 90]\n'
    )
    assert _longest_s(load_spec(str(spec))) == 90.0
