"""The composition root: where drivers, planners and telemetry are chosen and wired.

Every other module takes its parts as arguments; this one picks them, through registries
keyed by name, never by ``if`` chains or environment variables read at import:

- ``DRIVERS``: the ``[driver] kind`` of a Brief -> the stack's driver for it, built from the
  brief and its ``DriverParts`` (the localizer, listening in when the Brief says so; the
  telemetry; the start time). A new kind (``ball_boy``) adds its task dataclass to
  ``ballbot.mission.brief.Task``, a reader to ``ballbot.scenario.TASK_READERS`` and a factory
  here.
- ``STEERING_LAWS``: a goto's ``controller`` -> its steering law (Stanley, pure pursuit).
- ``make_planner``: the lattice planner with its primitives and a table store.
- ``rerun_telemetry``: the rerun backend (the ``viz`` extra), or a CliError saying how to get
  it.

The twin's runner and the robot's runtime both get their driver from ``make_driver``.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ballbot.cli.errors import CliError, setting_error
from ballbot.config import SettingError
from ballbot.control.pure_pursuit import PurePursuit, PurePursuitParams
from ballbot.control.stanley import Stanley
from ballbot.control.steering import SteeringLaw
from ballbot.localization.court_model import court_model
from ballbot.localization.localizer import Localizer
from ballbot.localization.priors import StartPrior
from ballbot.mission.ball_boy import BallBoyDriver, BallBoyParts
from ballbot.mission.ball_boy_task import BallBoyTask
from ballbot.mission.brief import Brief
from ballbot.mission.driver import Driver
from ballbot.mission.goto import GotoDriver, GotoParts
from ballbot.mission.goto_task import GotoTask, PoseSource
from ballbot.mission.localizing import LocalizingDriver
from ballbot.mission.obstacle_watch import ObstacleWatch
from ballbot.mission.script import ScriptedDriver, ScriptTask
from ballbot.planning.costmap import CostMap
from ballbot.planning.mprim import MprimError, load_mprim
from ballbot.planning.params import PlannerParams
from ballbot.planning.planner import Planner
from ballbot.planning.primitives import Lattice
from ballbot.planning.tables import CachedTables, MemoryTables, TableStore
from ballbot.table_files import TableFiles
from ballbot.telemetry import Telemetry

DEFAULT_TABLES = Path("~/.cache/ballbot/planner")  # the planner's one-time tables, per user


@dataclass(frozen=True, slots=True, kw_only=True)
class DriverParts:
    """What a task's driver is built with besides the brief.

    Attributes:
        localizer: the stack's localizer when the brief asks to localize (the composition
            feeds it every event before the driver; a driver reads its ``estimates()``).
        telemetry: where the stack publishes (None: nowhere).
        start_s: the HAL clock's time when the task starts (a script's first step).
        planner_timeout_s: the planner's wall-clock guard (the robot's: its CPU may be slower
            than the expansion budget assumes); None: none, so nothing depends on the machine.
    """

    localizer: Localizer | None
    telemetry: Telemetry | None
    start_s: float
    planner_timeout_s: float | None = None


def script_driver(brief: Brief, parts: DriverParts) -> Driver:
    """The scripted driver of a ``kind = "script"`` task, timed from ``parts.start_s``."""
    assert isinstance(brief.task, ScriptTask)
    return ScriptedDriver(brief.task.steps, start_s=parts.start_s, telemetry=parts.telemetry)


# [driver] controller -> the steering law a goto follows its path with, made for its task.
STEERING_LAWS: dict[str, Callable[[GotoTask], SteeringLaw]] = {
    Stanley.name: lambda task: Stanley(),
    PurePursuit.name: lambda task: PurePursuit(PurePursuitParams(cruise_mps=task.cruise_mps)),
}


def goto_driver(brief: Brief, parts: DriverParts) -> Driver:
    """The goto driver: the lattice planner over the court's map, the task's steering law.

    Raises:
        SettingError: the task names no known steering law, or follows the particle filter's
            pose without localizing (key ``driver``).
    """
    task = brief.task
    assert isinstance(task, GotoTask)
    if task.controller not in STEERING_LAWS:
        raise SettingError(
            f"no steering law {task.controller!r}",
            key="driver.controller",
            hint=f"expected one of {', '.join(STEERING_LAWS)}",
        )
    if task.pose is PoseSource.MCL and parts.localizer is None:
        raise SettingError(
            "a goto on the particle filter's pose needs the stack to localize",
            key="driver.pose",
            hint="set [localization] enabled = true, or pose = 'mocap' in the twin",
        )
    law = STEERING_LAWS[task.controller](task)
    return GotoDriver(task, goto_parts(brief, parts, law, obstacles=task.obstacles))


def goto_parts(
    brief: Brief, parts: DriverParts, law: SteeringLaw, *, obstacles: bool = True
) -> GotoParts:
    """A goto's parts: the lattice planner over the court's cost map, ``law``, the watch."""
    costmap = CostMap(brief.court)
    planner = make_planner(costmap, tables=shared_tables(), timeout_s=parts.planner_timeout_s)
    watch = None
    if obstacles:
        watch = ObstacleWatch(costmap, planner.graph.robot, telemetry=parts.telemetry)
    return GotoParts(
        planner=planner,
        law=law,
        localizer=parts.localizer,
        telemetry=parts.telemetry,
        known_start=brief.prior in (StartPrior.PARKED, StartPrior.CORNER),
        watch=watch,
    )


def ball_boy_driver(brief: Brief, parts: DriverParts) -> Driver:
    """The ball boy: legs of goto (Stanley, the stereo obstacles) over one cost map and planner.

    Raises:
        SettingError: the brief does not localize (key ``localization``).
    """
    task = brief.task
    assert isinstance(task, BallBoyTask)
    if parts.localizer is None:
        raise SettingError(
            "the ball boy drives on the particle filter's pose",
            key="localization",
            hint="set [localization] enabled = true",
        )
    ball_boy = BallBoyParts(
        goto=goto_parts(brief, parts, Stanley()),
        court=brief.court,
        tilt_rad=brief.mount_rad[1],
        telemetry=parts.telemetry,
    )
    return BallBoyDriver(task, ball_boy, start_s=parts.start_s)


# [driver] kind -> the driver of that task.
DRIVERS: dict[str, Callable[[Brief, DriverParts], Driver]] = {
    ScriptTask.kind: script_driver,
    GotoTask.kind: goto_driver,
    BallBoyTask.kind: ball_boy_driver,
}


def make_driver(
    brief: Brief,
    rng: np.random.Generator,
    telemetry: Telemetry | None = None,
    *,
    start_s: float = 0.0,
    planner_timeout_s: float | None = None,
) -> Driver:
    """The stack's driver for a brief: its task's, localizing if the brief asks.

    Args:
        brief: what the stack is told (never the scenario).
        rng: the stack's randomness (the localizer's particles).
        telemetry: where the stack publishes (None: nowhere).
        start_s: the HAL clock's time the task starts at: 0 in the twin, whose clock starts
            there; the robot's ``now_s()`` at start on the robot, whose clock is monotonic.
        planner_timeout_s: the planner's wall-clock guard (None: the expansion budget alone,
            the same on every machine: the twin's and a replay's).

    Raises:
        SettingError: no driver is registered for the brief's task (key ``driver.kind``).
    """
    factory = DRIVERS.get(brief.task.kind)
    if factory is None:
        raise SettingError(
            f"no driver for task kind {brief.task.kind!r}",
            key="driver.kind",
            hint=f"expected one of {', '.join(DRIVERS)}",
        )
    if telemetry is not None:
        telemetry.surface(brief.court, brief.surface)  # before the localizer's lines
    localizer = None
    if brief.localization.enabled:
        localizer = Localizer(
            brief.prior,
            rng,
            parked_at=brief.parked_at,
            prior_spread=brief.prior_spread,
            particles=brief.localization.particles,
            model=court_model(brief.court),
            telemetry=telemetry,
        )
    parts = DriverParts(
        localizer=localizer,
        telemetry=telemetry,
        start_s=start_s,
        planner_timeout_s=planner_timeout_s,
    )
    driver = factory(brief, parts)
    return driver if localizer is None else LocalizingDriver(driver, localizer)


# What a recording says of how its stack was made, besides the brief and the generator: the
# options of ``make_driver`` a replay passes again. The planner's wall-clock guard is not one:
# a replay runs on the expansion budget alone (where the robot's guard cut a search short, the
# replay says so as a divergence there).
STACK_OPTIONS = ("start_s", "planner_timeout_s")


def stack_driver(
    brief: Brief, rng: np.random.Generator, telemetry: Telemetry | None, stack: dict
) -> Driver:
    """The driver a recording's stack was made as (``stack``: its recorded options).

    Raises:
        SettingError: an option this version does not know (key ``stack``).
    """
    unknown = sorted(set(stack) - set(STACK_OPTIONS))
    if unknown:
        raise SettingError(
            f"the recording's stack has options this version does not know: {unknown}",
            key="stack",
            hint=f"expected {', '.join(STACK_OPTIONS)}",
        )
    return make_driver(brief, rng, telemetry, start_s=float(stack.get("start_s", 0.0)))


@functools.cache
def shared_tables() -> TableStore:
    """The planner's tables for the drivers of this process: the default store, read once."""
    files = table_store(None)
    return MemoryTables() if files is None else CachedTables(files)


def table_store(folder: str | None) -> TableStore | None:
    """Where the planner's tables are kept: ``folder``, else $BALLBOT_TABLES, else the cache.

    ``none`` keeps them nowhere (None).
    """
    folder = folder or os.environ.get("BALLBOT_TABLES") or str(DEFAULT_TABLES)
    return None if folder == "none" else TableFiles(Path(folder).expanduser())


def make_planner(
    costmap: CostMap,
    *,
    mprim: str | None = None,
    headings: int = 8,
    allow_tight_turns: bool = False,
    tables: TableStore | None = None,
    timeout_s: float | None = None,
) -> Planner:
    """The lattice planner over ``costmap``: the built-in primitives or an SBPL file's.

    Its search ends on its expansion budget; ``timeout_s`` adds a wall-clock guard (the
    robot's; None: none, so the plan does not depend on the machine).

    Raises:
        CliError: the primitive file is unreadable or invalid, or has primitives the car
            cannot drive (and tight turns were not allowed).
    """
    lattice, primitives = Lattice(num_angles=headings), None
    if mprim:
        try:
            lattice, primitives = load_mprim(mprim)
        except MprimError as error:
            raise CliError(str(error)) from None
    try:
        return Planner(
            costmap,
            lattice,
            primitives,
            params=PlannerParams(allow_tight_turns=allow_tight_turns, timeout_s=timeout_s),
            tables=tables,
        )
    except SettingError as error:
        raise setting_error(error, mprim) from None


def rerun_telemetry(path: Path) -> Telemetry:
    """A rerun recording into ``path``, or a CliError that says how to get one."""
    try:
        from ballbot.telemetry.rerun_backend import RerunTelemetry  # noqa: PLC0415 - viz extra
    except ModuleNotFoundError as error:
        if error.name and error.name.split(".")[0] == "rerun":
            raise CliError(
                "--rrd needs the 'viz' extra (rerun-sdk is missing): pip install -e '.[viz]'"
            ) from None
        raise
    try:
        return RerunTelemetry(path)
    except (OSError, RuntimeError) as error:
        raise CliError(f"cannot write recording {path}: {error}") from None
