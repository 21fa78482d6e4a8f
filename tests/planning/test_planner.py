"""The lattice planner: the paper's Fig. 8 problems, collision-free paths, typed failures."""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
import pytest

from ballbot.config import SettingError
from ballbot.geometry import ballbot_robot
from ballbot.planning import tables as module
from ballbot.planning.costmap import Circle, CostMap
from ballbot.planning.goals import approach_ball, pose_goal
from ballbot.planning.lattice_graph import LatticeGraph
from ballbot.planning.mt_adaptive_astar import AdaptivePlanner
from ballbot.planning.params import PlannerParams
from ballbot.planning.planner import Planner
from ballbot.planning.primitives import Lattice
from ballbot.planning.problems import FIG8, fig8_problems
from ballbot.planning.results import FailureKind
from ballbot.planning.tables import MemoryTables

ROBOT = ballbot_robot()
TABLES = MemoryTables()  # the heuristic's tables, computed once for this module's planners


@pytest.fixture(scope="module")
def planner():
    return Planner(CostMap(), tables=TABLES)


def footprint_hits(costmap: CostMap, poses: np.ndarray) -> bool:
    """Whether the car's rectangle at any of the poses covers an occupied cell (brute force)."""
    rear, front, half = ROBOT.footprint_m
    xs = np.arange(rear, front + 1e-9, costmap.resolution_m / 2)
    ys = np.arange(-half, half + 1e-9, costmap.resolution_m / 2)
    body = np.array([(x, y) for x in xs for y in ys])
    for x, y, theta in poses:
        c, s = math.cos(theta), math.sin(theta)
        world = body @ np.array([[c, s], [-s, c]]) + (x, y)
        if costmap.occupied_at(world).any():
            return True
    return False


@pytest.mark.parametrize("name", list(FIG8))
def test_fig8_problems_give_collision_free_drivable_paths(planner, name):
    start, goal = FIG8[name]
    result = planner.plan(start, goal)
    assert result.ok, result.failure
    path = result.path
    assert not footprint_hits(planner.costmap, path.poses)
    assert np.abs(path.curvature).max() <= 1.0 / ROBOT.min_turning_radius_m + 1e-9
    # It starts at the start and ends in the goal region.
    assert np.hypot(*(path.poses[0, :2] - start[:2])) <= planner.lattice.resolution_m
    end = path.poses[-1]
    assert min(np.hypot(*(end[:2] - g[:2])) for g in goal.poses) <= goal.tolerance_m + 1e-9
    steps = np.hypot(*np.diff(path.poses[:, :2], axis=0).T)
    assert steps.max() < 0.03  # continuous
    assert path.arc_length_m[-1] == pytest.approx(steps.sum())


def test_across_the_net_goes_round_a_post(planner):
    start, goal = FIG8["c"]
    path = planner.plan(start, goal).path
    crossing = np.nonzero(np.diff(np.sign(path.poses[:, 0])) != 0)[0]
    assert len(crossing) >= 1
    y = path.poses[crossing[0], 1]
    assert abs(y) > planner.costmap.court.post_y_m  # beyond the post, not through the net


def test_turns_and_reversing_cost_more():
    cm = CostMap()
    start, goal = np.array([-9.0, -3.0, 0.0]), pose_goal(-9.0, 0.0, math.pi)
    cheap = Planner(cm, tables=TABLES, params=PlannerParams(turn_mult=1.0, reverse_mult=1.0)).plan(
        start, goal
    )
    dear = Planner(cm, tables=TABLES, params=PlannerParams(turn_mult=1.5, reverse_mult=3.0)).plan(
        start, goal
    )
    assert cheap.ok and dear.ok
    turning = lambda p: np.abs(p.curvature).astype(bool).mean()  # noqa: E731
    assert turning(dear.path) <= turning(cheap.path)
    assert dear.path.reverse.mean() <= cheap.path.reverse.mean()


def test_a_new_obstacle_on_the_way_is_avoided():
    cm = CostMap()
    planner = Planner(cm, tables=TABLES)
    start, goal = np.array([-10.0, -2.0, 0.0]), pose_goal(-4.0, -2.0, 0.0)
    straight = planner.plan(start, goal)
    assert straight.ok and np.ptp(straight.path.poses[:, 1]) < 1e-9  # straight on
    cm.add("player", Circle((-7.0, -2.0), 0.4))
    around = planner.plan(start, goal)
    assert around.ok and not footprint_hits(cm, around.path.poses)
    assert around.path.cost > straight.path.cost


def test_a_warm_planner_agrees_with_a_fresh_one_as_obstacles_come_move_and_go():
    """The edges cached before a change are kept only where the change cannot reach them."""
    cm = CostMap()
    warm = Planner(cm, tables=TABLES)
    rng = np.random.default_rng(5)
    start, goal = np.array([-10.0, -2.0, 0.0]), pose_goal(-3.0, 1.0, math.pi / 2)
    for step in range(8):
        found = warm.plan(start, goal)
        fresh = Planner(cm, tables=TABLES).plan(start, goal)
        assert found.ok == fresh.ok, step
        if found.ok:
            assert found.path.cost == pytest.approx(fresh.path.cost, abs=1e-9), step
            assert not footprint_hits(cm, found.path.poses[::3])
            x, y, _ = found.path.poses[len(found.path.poses) // 2]
        names = sorted(cm.obstacles)
        if names and rng.random() < 0.3:
            cm.remove(names[0])
        elif names and rng.random() < 0.5:
            cm.move(names[-1], Circle((float(x), float(y)), 0.35))
        else:
            cm.add(f"player{step}", Circle((float(x), float(y)), 0.35))
    assert warm.graph.cached_states > 100  # it did keep edges across the changes


def test_the_map_says_where_it_changed():
    cm = CostMap()
    v0 = cm.version
    cm.add("a", Circle((1.0, 2.0), 0.5))
    cm.move("a", Circle((3.0, 2.0), 0.5))
    x0, y0, x1, y1 = cm.changed_since(v0)
    assert x0 < 0.5 and x1 > 3.5 and y0 < 1.5 and y1 > 2.5  # the old and the new place
    assert x0 > 0.3 and x1 < 3.7  # and not much more
    assert cm.changed_since(cm.version) is None
    with pytest.raises(ValueError, match="not one of this map's"):
        cm.changed_since(cm.version + 1)
    occupied = cm.occupied.copy()
    cm.remove("a")
    x0, y0, x1, y1 = cm.changed_since(cm.version - 1)
    ix, iy = np.nonzero(occupied != cm.occupied)
    xy = cm.to_xy(np.column_stack([ix, iy]))
    assert xy[:, 0].min() >= x0 and xy[:, 0].max() <= x1
    assert xy[:, 1].min() >= y0 and xy[:, 1].max() <= y1


def test_every_typed_failure_is_reachable():
    cm = CostMap()
    # The wall-clock guard, on a clock that moves 1 s a reading: it fires at its first look
    # (after 256 expansions) on any machine.
    seconds = itertools.count()
    params = PlannerParams(timeout_s=0.5)
    planner = Planner(cm, tables=TABLES, params=params, clock=lambda: float(next(seconds)))
    far = planner.plan(np.array([-30.0, 0.0, 0.0]), pose_goal(-5.0, 0.0, 0.0))
    assert far.failure.kind is FailureKind.OUTSIDE_MAP and "outside" in far.failure.message
    on_net = planner.plan(np.array([-0.2, 0.0, 0.0]), pose_goal(-5.0, 0.0, 0.0))
    assert on_net.failure.kind is FailureKind.START_OCCUPIED
    between = planner.plan(np.array([-9.0, 0.0, 0.0]), pose_goal(-5.0, 0.0, math.radians(20)))
    assert between.failure.kind is FailureKind.GOAL_HEADING_UNREACHABLE
    mid_cell = planner.plan(np.array([-9.0, 0.0, 0.0]), pose_goal(-4.9875, 0.0875, 0.0))
    assert mid_cell.failure.kind is FailureKind.GOAL_POSITION_UNREACHABLE
    cm.add("bench", Circle((-5.0, 0.0), 0.8))
    blocked_goal = Planner(cm, tables=TABLES).plan(
        np.array([-9.0, 0.0, 0.0]), pose_goal(-5.0, 0.0, 0.0)
    )
    assert blocked_goal.failure.kind is FailureKind.GOAL_OCCUPIED
    cm.remove("bench")
    slow = planner.plan(np.array([-9.0, 0.0, 0.0]), approach_ball((5.0, 1.0)))
    assert slow.failure.kind is FailureKind.TIMED_OUT
    # Players all round the car: it cannot get out.
    for k in range(16):
        a = 2 * math.pi * k / 16
        cm.add(f"p{k}", Circle((-5.0 + 1.2 * math.cos(a), 1.2 * math.sin(a)), 0.35))
    boxed = Planner(cm, tables=TABLES).plan(np.array([-5.2, 0.0, 0.0]), pose_goal(-9.0, 0.0, 0.0))
    assert boxed.failure.kind is FailureKind.NO_PATH and boxed.stats.expansions > 0


def test_the_budget_is_counted_in_expansions_never_read_off_a_clock():
    """No wall-clock deadline by default: a clock an hour slower per call changes nothing."""
    hours = iter(range(0, 10**9, 3600))
    start, goal = np.array([-9.0, 0.0, 0.0]), approach_ball((5.0, 1.0))
    slow_machine = Planner(CostMap(), tables=TABLES, clock=lambda: float(next(hours)))
    fast_machine = Planner(CostMap(), tables=TABLES)
    a, b = slow_machine.plan(start, goal), fast_machine.plan(start, goal)
    assert a.ok and b.ok and a.path.cost == b.path.cost
    assert a.stats.expansions == b.stats.expansions > 100
    tight = PlannerParams(max_expansions=100)
    for clock in (lambda: float(next(hours)), lambda: 0.0):
        short = Planner(CostMap(), tables=TABLES, params=tight, clock=clock).plan(start, goal)
        assert short.failure.kind is FailureKind.TIMED_OUT
        assert short.stats.expansions == 100 and "100 expansions" in short.failure.message
    adaptive = AdaptivePlanner(CostMap(), params=tight, tables=TABLES).plan(start, goal)
    assert adaptive.failure.kind is FailureKind.TIMED_OUT and adaptive.stats.expansions == 100


def test_the_heuristic_is_consistent_and_zero_on_the_goal(planner):
    """h(s) <= c(s, s') + h(s') on every edge tried, for a goal across the net."""
    rng = np.random.default_rng(1)
    graph = planner.graph
    goals = graph.goal_states(FIG8["c"][1])
    h = planner.heuristic.for_goals(goals)
    assert all(h(g) == 0 for g in goals)
    ex, ey = graph.extent
    checked = 0
    for _ in range(3000):
        s = (int(rng.integers(-ex, ex + 1)), int(rng.integers(-ey, ey + 1)), int(rng.integers(8)))
        for nxt, _, cost in graph.successors(s):
            assert h(s) <= cost + h(nxt) + 1e-9, (s, nxt)
            checked += 1
    assert checked > 10000


def test_lazy_mt_adaptive_astar_matches_astar_as_the_ball_moves_and_a_player_steps_in():
    cm = CostMap()
    adaptive, scratch = AdaptivePlanner(cm, tables=TABLES), Planner(cm, tables=TABLES)
    rng = np.random.default_rng(4)
    pose, ball = np.array([-3.0, -2.0, 0.0]), np.array([3.0, -1.0])
    fewer = 0
    for step in range(7):
        goal = approach_ball(tuple(ball))
        mine, theirs = adaptive.plan(pose, goal), scratch.plan(pose, goal)
        assert mine.ok and theirs.ok
        assert mine.path.cost == pytest.approx(theirs.path.cost, abs=1e-9), step
        assert mine.stats.expansions <= theirs.stats.expansions
        fewer += mine.stats.expansions < theirs.stats.expansions
        if step == 2:  # a player walks onto the path
            x, y, _ = theirs.path.poses[len(theirs.path.poses) // 2]
            cm.add("player", Circle((float(x), float(y)), 0.35))
        elif step == 4:  # and off it again: costs fall, the planner starts over
            cm.remove("player")
        else:
            ball = ball + rng.normal(0.0, 0.3, 2)
        pose = mine.path.poses[min(40, len(mine.path.poses) - 1)]  # the robot drives on
    assert fewer >= 1


def test_coastal_cost_keeps_the_path_nearer_the_lines():
    """With a price on being far from the lines, the path hugs them (and costs more)."""
    cm = CostMap()
    start, goal = np.array([-11.2, 2.1, 0.0]), pose_goal(-3.5, 2.1, 0.0)
    plain = Planner(cm, tables=TABLES).plan(start, goal)
    # ~10k expansions, within the default budget of expansions (no wall-clock deadline: the
    # answer must not depend on the machine's speed)
    params = PlannerParams(line_weight=3.0)
    coastal = Planner(cm, tables=TABLES, params=params).plan(start, goal)
    assert plain.ok and coastal.ok

    def line_cost(path) -> float:
        cells = cm.to_cell(path.poses[:, :2])
        return float(cm.line_cost[cells[:, 0], cells[:, 1]].mean())

    assert line_cost(coastal.path) < line_cost(plain.path) - 0.1
    assert coastal.path.length_m >= plain.path.length_m


@pytest.mark.parametrize("num_angles", [8, 16])
def test_tables_derived_by_reflection_equal_those_computed(num_angles):
    lattice = Lattice(num_angles=num_angles)
    moves = LatticeGraph(CostMap(), lattice).moves
    assert module.mirror_symmetric(moves, lattice.headings_rad)
    derived = module.cost_to_go_tables(moves, lattice.headings_rad, 30, 20)
    for angle in range(num_angles // 4 + 1, num_angles):
        computed = module.cost_to_go(moves, num_angles, 30, 20, angle)
        np.testing.assert_allclose(derived[angle], computed, rtol=1e-5)


def test_crossing_tables_derived_by_reflection_equal_those_computed(planner):
    graph, heuristic = planner.graph, planner.heuristic
    derived = heuristic.crossings
    assert len(derived) == 32  # 2 sides x 2 gates x 8 headings
    computed = module.through_gate(
        graph.moves,
        graph.shapes,
        8,
        graph.extent,
        graph.lattice.resolution_m,
        -1,
        -heuristic.gate_y,
    )
    assert len(computed) == 8
    for heading, crossing in computed:
        mine = derived[-1, -1, heading]
        np.testing.assert_allclose(mine.to_gate, crossing.to_gate, rtol=1e-12)
        as_set = {tuple(e) for e in np.column_stack(crossing.ends)}
        assert {tuple(e) for e in np.column_stack(mine.ends)} == as_set


def uniform_cost(graph: LatticeGraph, start, goals: set) -> float:
    """Dijkstra over the lattice (no heuristic): the true cost to the goal set."""
    import heapq

    dist, heap = {start: 0.0}, [(0.0, start)]
    while heap:
        d, state = heapq.heappop(heap)
        if state in goals:
            return d
        if d > dist[state]:
            continue
        for nxt, _, cost in graph.successors(state):
            if d + cost < dist.get(nxt, math.inf):
                dist[nxt] = d + cost
                heapq.heappush(heap, (d + cost, nxt))
    return math.inf


def test_the_bound_through_the_net_is_admissible_and_consistent_near_the_net(planner):
    """Across the net the heuristic knows the heading.

    Never above the true cost, consistent on every edge near the net and its posts, and well
    above the octile distance round the post.
    """
    _, ball = FIG8["c"]
    graph = planner.graph
    goals = graph.goal_states(ball)
    rng = np.random.default_rng(3)
    h = planner.heuristic.for_goals(goals)
    checked = 0
    for _ in range(2000):
        s = (int(rng.integers(-25, 1)), int(rng.integers(-50, 51)), int(rng.integers(8)))
        for nxt, _, cost in graph.successors(s):
            assert h(s) <= cost + h(nxt) + 1e-9, (s, nxt)
            checked += 1
    assert checked > 10000
    for pose in ([-3.0, -2.0, 0.0], [-1.0, 4.0, math.pi / 2], [-6.0, 6.5, math.pi]):
        start = graph.state_of(np.array(pose))
        true_cost = uniform_cost(graph, start, set(goals))
        assert h(start) <= true_cost + 1e-9
        assert h(start) >= 0.9 * true_cost, (pose, h(start), true_cost)  # octile: 0.76
        found = planner.plan(np.array(pose), ball)
        assert found.path.cost == pytest.approx(true_cost, abs=1e-9)


def test_lazy_mt_adaptive_astar_matches_astar_for_a_ball_across_the_net():
    cm = CostMap()
    adaptive, scratch = AdaptivePlanner(cm, tables=TABLES), Planner(cm, tables=TABLES)
    rng = np.random.default_rng(11)
    start, ball = np.array([-3.0, -2.0, 0.0]), np.array([3.0, -1.0])
    for step in range(5):
        if step == 2:
            cm.add("player", Circle((0.4, -6.7), 0.35))  # in the gap the path took
        if step == 4:
            start = np.array([-2.0, -5.0, -math.pi / 2])
        goal = approach_ball(tuple(ball))
        mine, theirs = adaptive.plan(start, goal), scratch.plan(start, goal)
        assert mine.ok and theirs.ok
        assert mine.path.cost == pytest.approx(theirs.path.cost, abs=1e-9), step
        ball = ball + rng.normal(0.0, 0.4, 2)
        if step == 2:
            ball = np.array([-4.0, 3.0])  # now on the robot's side


def test_from_the_same_start_it_goes_on_from_the_last_tree_at_the_same_cost():
    """Replanning while the robot waits: as cheap as A* from scratch, far fewer expansions.

    The ball estimate jumps about and players step in.
    """
    cm = CostMap()
    adaptive, scratch = AdaptivePlanner(cm, tables=TABLES), Planner(cm, tables=TABLES)
    rng = np.random.default_rng(7)
    start, ball = np.array([-9.0, -3.0, 0.0]), np.array([-2.0, 1.5])
    first = adaptive.plan(start, approach_ball(tuple(ball)))
    assert first.ok
    mine_total = theirs_total = 0
    for step in range(6):
        if step % 2:
            x, y, _ = first.path.poses[len(first.path.poses) // 2 + 15 * step]
            cm.add(f"player{step}", Circle((float(x), float(y)), 0.35))
        else:
            ball = ball + rng.normal(0.0, 0.3, 2)
        goal = approach_ball(tuple(ball))
        mine, theirs = adaptive.plan(start, goal), scratch.plan(start, goal)
        assert mine.ok and theirs.ok
        assert mine.path.cost == pytest.approx(theirs.path.cost, abs=1e-9), step
        assert not footprint_hits(cm, mine.path.poses)
        mine_total += mine.stats.expansions
        theirs_total += theirs.stats.expansions
    assert mine_total < 0.5 * theirs_total


def test_sixteen_headings_plan_the_fig8_problems_with_shorter_turns():
    """The 16-heading option.

    Drivable, collision-free paths, as cheap as the 8-heading ones or cheaper; Lazy
    MT-Adaptive A* on it as cheap as A*.
    """
    sixteen = Planner(
        CostMap(), Lattice(num_angles=16), params=PlannerParams(heuristic_window_m=6.0)
    )
    eight = Planner(CostMap(), tables=TABLES, params=PlannerParams(heuristic_window_m=6.0))
    for name, (start, goal) in fig8_problems(sixteen.lattice).items():
        found = sixteen.plan(start, goal)
        assert found.ok, name
        assert np.abs(found.path.curvature).max() <= 1.0 / ROBOT.min_turning_radius_m + 1e-9
        assert not footprint_hits(sixteen.costmap, found.path.poses[::2])
        assert found.path.cost <= eight.plan(*FIG8[name]).path.cost + 1e-9, name
    cm = CostMap()
    params = PlannerParams(heuristic_window_m=6.0)
    adaptive = AdaptivePlanner(cm, sixteen.lattice, params=params, tables=TABLES)
    scratch = Planner(cm, sixteen.lattice, params=params, tables=TABLES)
    start, ball = np.array([-9.0, -3.0, 0.0]), np.array([-5.0, -1.0])
    for step in range(4):
        if step == 2:
            cm.add("player", Circle((-7.0, -2.0), 0.35))
        goal = approach_ball(tuple(ball), lattice=sixteen.lattice)
        mine, theirs = adaptive.plan(start, goal), scratch.plan(start, goal)
        assert mine.ok and theirs.ok
        assert mine.path.cost == pytest.approx(theirs.path.cost, abs=1e-9), step
        ball = ball + (0.2, 0.25)


def test_primitives_the_car_cannot_drive_are_refused():
    from ballbot.planning.mprim import parse_mprim

    spins = "".join(
        f"primID: 0\nstartangle_c: {a}\nendpose_c: 0 0 {a + 1}\nadditionalactioncostmult: 1\n"
        f"intermediateposes: 2\n0.0 0.0 {a * math.pi / 4!r}\n0.0 0.0 {(a + 1) * math.pi / 4!r}\n"
        for a in range(8)
    )
    spin = f"resolution_m: 0.175\nnumberofangles: 8\ntotalnumberofprimitives: 8\n{spins}"
    lattice, prims = parse_mprim(spin)
    with pytest.raises(SettingError, match="tighter than the car") as refused:
        LatticeGraph(CostMap(), lattice, prims)
    assert refused.value.key == "allow_tight_turns"
    LatticeGraph(CostMap(), lattice, prims, params=PlannerParams(allow_tight_turns=True))


@pytest.mark.parametrize(
    "bad",
    [
        {"timeout_s": -1.0},
        {"turn_mult": 0.0},
        {"reverse_mult": float("nan")},
        {"line_weight": -0.5},
        {"heuristic_window_m": 0.0},
    ],
    ids=lambda d: next(iter(d)),
)
def test_params_a_search_cannot_use_are_refused(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        PlannerParams(**bad)


GAA = functools.partial(AdaptivePlanner, after_decrease="consistency")


@pytest.mark.parametrize("kind", [Planner, AdaptivePlanner, GAA], ids=["astar", "restart", "gaa"])
@pytest.mark.parametrize(
    ("start", "goal"),
    [((-9.0, -3.0, 0.0), (-3.0, -3.0, 0.0)), ((-6.0, 2.0, math.pi / 2), (-2.0, 7.0, math.pi / 4))],
)
def test_replanning_after_an_obstacle_goes_costs_what_planning_from_scratch_does(kind, start, goal):
    """Costs fall when the live layer forgets a player: the planner finds what a fresh one does.

    Its edge cache and (adaptive) its learnt h-values are warm from the search round the
    player; the fresh planner's map never held it.
    """
    cm = CostMap()
    planner = kind(cm, tables=TABLES)
    start, target = np.array(start), pose_goal(*goal)
    direct = planner.plan(start, target)
    x, y, _ = direct.path.poses[len(direct.path.poses) // 2]
    cm.add("seen/1", Circle((float(x), float(y)), 0.85))  # a player and the layer's safety
    round_it = planner.plan(start, target)
    assert round_it.ok and round_it.path.cost > direct.path.cost + 0.1
    assert not footprint_hits(cm, round_it.path.poses)
    cm.remove("seen/1")
    again = planner.plan(start, target)
    fresh = Planner(CostMap(), tables=TABLES).plan(start, target)
    assert again.ok and fresh.ok
    assert again.path.cost == pytest.approx(fresh.path.cost, abs=1e-9)


def test_generalized_adaptive_astar_stays_as_cheap_as_astar_as_players_come_and_go():
    """GAA*'s consistency procedure after each decrease: every search as cheap as A*'s."""
    cm = CostMap()
    gaa, scratch = GAA(cm, tables=TABLES), Planner(cm, tables=TABLES)
    rng = np.random.default_rng(12)
    start, ball = np.array([-9.0, -3.0, 0.0]), np.array([-2.5, 0.5])
    players: list[str] = []
    for step in range(10):
        goal = approach_ball(tuple(ball))
        mine, theirs = gaa.plan(start, goal), scratch.plan(start, goal)
        assert mine.ok == theirs.ok, step
        if mine.ok:
            assert mine.path.cost == pytest.approx(theirs.path.cost, abs=1e-9), step
            assert not footprint_hits(cm, mine.path.poses)
        if players and rng.random() < 0.5:
            cm.remove(players.pop(0))  # one walks off: costs fall
        elif mine.ok:
            x, y, _ = mine.path.poses[int(rng.integers(20, len(mine.path.poses) - 20))]
            players.append(f"seen/{step}")
            cm.add(players[-1], Circle((float(x), float(y)), 0.6))
        ball = ball + rng.normal(0.0, 0.2, 2)
        start = mine.path.poses[10] if mine.ok and step % 3 == 2 else start
