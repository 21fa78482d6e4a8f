"""Shared fixtures: scenario builders and the twin, skipped where the sim extra is missing."""

from __future__ import annotations

import copy
import sys
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import settings

import sim  # noqa: F401 - sets MUJOCO_GL=egl (unless set) before anything imports mujoco
from ballbot.hal.messages import DriveCommand, Odometry
from ballbot.scenario import Scenario, parse_scenario

try:  # the twin is an extra: without it, run the robot-side tests only
    import dm_control  # noqa: F401
    import mujoco  # noqa: F401

    HAVE_TWIN = True
except ModuleNotFoundError:
    HAVE_TWIN = False
    collect_ignore_glob = ["sim/*", "models/*"]


# No test depends on the machine's speed: hypothesis's 200 ms deadline per example is off
# everywhere (the robot's board and its emulation run some ten times slower than CI).
settings.register_profile("ballbot", deadline=None)
settings.load_profile("ballbot")


@pytest.fixture(autouse=True, scope="session")
def _planner_tables_kept_in_a_temporary_folder(tmp_path_factory):
    """``ballbot plan`` keeps its tables under the home folder by default; not the tests'."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("BALLBOT_TABLES", str(tmp_path_factory.mktemp("planner-tables")))
        yield


def pytest_collection_modifyitems(config, items):
    """Skip tests marked ``sim`` when the twin's extra is not installed."""
    if HAVE_TWIN:
        return
    skip = pytest.mark.skip(reason="needs the sim extra: pip install -e '.[sim]'")
    for item in items:
        if "sim" in item.keywords:
            item.add_marker(skip)


BASE_SCENARIO: dict[str, Any] = {
    "name": "test",
    "duration_s": 10.0,
    "robot": {"start": [-8.0, -2.0, 0.0]},
    "sim": {"cameras": False},
}


def scenario_from(overrides: dict[str, Any] | None = None) -> Scenario:
    """A valid scenario: BASE_SCENARIO with top-level keys replaced by ``overrides``."""
    data = copy.deepcopy(BASE_SCENARIO)
    data.update(copy.deepcopy(overrides or {}))
    return parse_scenario(data, source="<test>")


@pytest.fixture
def make_sim() -> Callable[..., Any]:
    """Build (world, sim_robot) for a scenario; closes the robots at teardown."""
    pytest.importorskip("mujoco")
    from sim.runner import seed_streams, sim_robot_config
    from sim.scene import compile_scene
    from sim.sim_robot import SimRobot
    from sim.world import World

    robots = []

    def build(overrides: dict[str, Any] | None = None, *, seed: int = 0):
        scenario = scenario_from(overrides)
        scene_rng, sensor_rng = seed_streams(seed)[:2]
        world = World(compile_scene(scenario, scene_rng), scenario)
        robot = SimRobot(world, sim_robot_config(scenario), sensor_rng)
        robots.append(robot)
        return world, robot

    yield build
    for robot in robots:
        robot.close()


def drive_for(
    robot: Any,
    duration_s: float,
    command: DriveCommand,
    on_odometry: Callable[[Odometry], None] | None = None,
) -> list[Odometry]:
    """Send ``command`` on every odometry event for ``duration_s``; return the odometry seen."""
    end = robot.now_s() + duration_s
    seen = []
    while robot.now_s() < end - 1e-9:
        event = robot.next_event(end - robot.now_s())
        if isinstance(event, Odometry):
            robot.send_drive(command)
            seen.append(event)
            if on_odometry is not None:
                on_odometry(event)
    return seen


@pytest.fixture(scope="session")
def avr_binary() -> None:
    """``make firmware`` once a session; skips where gcc-avr or simavr are not installed."""
    from firmware_emulator import avr

    problem = avr.toolchain_problem()
    if problem is not None:
        pytest.skip(f"the AVR firmware cannot be built here: {problem}")
    avr.build(sys.executable)


@pytest.fixture
def make_loop() -> Callable[..., Any]:
    """Build (world, firmware-in-the-loop) for a scenario; closes them at teardown."""
    pytest.importorskip("mujoco")
    from sim.runner import seed_streams, sim_robot_config
    from sim.scene import compile_scene
    from sim.serial_sim import FirmwareInTheLoop, LinkFaults
    from sim.world import World

    loops = []

    def build(
        overrides: dict[str, Any] | None = None,
        *,
        seed: int = 0,
        faults: LinkFaults | None = None,
        firmware: str = "python",
    ):
        scenario = scenario_from(overrides)
        rngs = seed_streams(seed)
        world = World(compile_scene(scenario, rngs[0]), scenario)
        loop = FirmwareInTheLoop(
            world,
            sim_robot_config(scenario),
            rngs[1],
            faults or LinkFaults(),
            link_rng=rngs[3],
            firmware=firmware,
        )
        loops.append(loop)
        return world, loop

    yield build
    for loop in loops:
        loop.close()


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator."""
    return np.random.default_rng(1234)
