"""The heuristic's tables kept in files: read back the same, recomputed when a file is bad."""

from __future__ import annotations

import numpy as np
import pytest

from ballbot.planning import tables
from ballbot.planning.costmap import CostMap
from ballbot.planning.params import PlannerParams
from ballbot.planning.planner import Planner
from ballbot.planning.problems import FIG8
from ballbot.planning.tables import MemoryTables
from ballbot.table_files import TableFiles

PARAMS = PlannerParams(heuristic_window_m=1.0)  # small cost-to-go tables: a quick set-up


def no_computing(*args, **kwargs):
    raise AssertionError("computed instead of read")


def test_a_second_planner_reads_the_tables_instead_of_computing_them(tmp_path, monkeypatch):
    store = TableFiles(tmp_path / "tables")
    first = Planner(CostMap(), params=PARAMS, tables=store)
    files = sorted(p.name for p in store.folder.iterdir())
    assert len(files) == 3 + 1  # 3 goal headings' cost-to-go, one side and gate of the net
    assert not [name for name in files if name.endswith(".part")]
    start, goal = FIG8["c"]
    expected = first.plan(start, goal)

    monkeypatch.setattr(tables, "cost_to_go", no_computing)  # as a new process, which must read
    monkeypatch.setattr(tables, "through_gate", no_computing)
    second = Planner(CostMap(), params=PARAMS, tables=store)
    again = second.plan(start, goal)
    assert again.path.cost == expected.path.cost
    assert again.stats.expansions == expected.stats.expansions
    goals = second.graph.goal_states(goal)
    h1, h2 = first.heuristic.for_goals(goals), second.heuristic.for_goals(goals)
    for state in [(-17, -11, 0), (-40, 30, 3), (5, -2, 7), (0, 45, 2)]:
        assert h1(state) == h2(state)


def test_planners_given_one_memory_store_compute_the_tables_once(monkeypatch):
    store = MemoryTables()
    first = Planner(CostMap(), params=PARAMS, tables=store)
    kept = len(store)
    assert kept == 3 + 1  # as in files: 3 goal headings' cost-to-go, one side and gate
    monkeypatch.setattr(tables, "cost_to_go", no_computing)
    monkeypatch.setattr(tables, "through_gate", no_computing)
    second = Planner(CostMap(), params=PARAMS, tables=store)
    assert len(store) == kept
    start, goal = FIG8["a"]
    assert second.plan(start, goal).path.cost == first.plan(start, goal).path.cost
    with pytest.raises(AssertionError, match="computed instead of read"):
        Planner(CostMap(), params=PARAMS)  # no store: nothing is shared behind its back
    with pytest.raises(ValueError, match="read-only"):
        second.heuristic.tables[0][0, 0, 0] = 0.0  # shared: no planner may change another's


def test_other_primitives_or_costs_get_other_files(tmp_path):
    store = TableFiles(tmp_path)
    key = ((0, 0, 1, 0, 0.175),), 8, 3, 3, 0
    other = ((0, 0, 1, 0, 0.2),), 8, 3, 3, 0
    assert store.path("cost-to-go", key) != store.path("cost-to-go", other)
    assert store.path("cost-to-go", key) != store.path("net-crossing", key)


def compute() -> dict[str, np.ndarray]:
    return {"table": np.arange(6, dtype=np.float32).reshape(2, 3)}


def shaped(arrays: dict[str, np.ndarray]) -> bool:
    return "table" in arrays and arrays["table"].shape == (2, 3)


@pytest.mark.parametrize(
    ("damage", "said"),
    [
        (lambda path: path.write_bytes(path.read_bytes()[:40]), "unreadable"),
        (lambda path: path.write_text("not an archive"), "unreadable"),
        (lambda path: np.savez(path, other=np.zeros(3)), "not the tables expected"),
    ],
    ids=["cut short", "not an archive", "wrong arrays"],
)
def test_a_bad_file_is_named_computed_again_and_replaced(tmp_path, damage, said):
    store = TableFiles(tmp_path)
    store.get("cost-to-go", ("k",), compute, shaped)
    path = store.path("cost-to-go", ("k",))
    damage(path)
    with pytest.warns(UserWarning, match=said) as caught:
        arrays = store.get("cost-to-go", ("k",), compute, shaped)
    assert str(path) in str(caught[0].message)
    np.testing.assert_array_equal(arrays["table"], compute()["table"])
    calls = []
    store.get("cost-to-go", ("k",), lambda: calls.append(1) or compute(), shaped)
    assert not calls  # the replaced file reads


def test_a_folder_that_cannot_be_written_is_warned_about_and_the_tables_still_come(tmp_path):
    blocker = tmp_path / "a file"
    blocker.write_text("")
    store = TableFiles(blocker / "tables")
    with pytest.warns(UserWarning, match="cannot keep planner tables"):
        arrays = store.get("cost-to-go", ("k",), compute, shaped)
    np.testing.assert_array_equal(arrays["table"], compute()["table"])
