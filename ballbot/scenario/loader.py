"""Scenario files, loaded strictly: TOML in, a ``Scenario`` (``schema``) out.

An unknown or misspelt key, a wrong type, an out-of-range value or an unknown name is a
ConfigError naming the file and the key (see ``ballbot.config``). Degrees exist only in the
files, in keys ending in ``_deg``; everything loaded is SI. The ``[driver]`` table is a tagged
union: its ``kind`` picks a reader from ``TASK_READERS``, each making its own task dataclass.
The file format is documented in docs/scenarios.md.
"""

from __future__ import annotations

import math
import stat
import tomllib
from pathlib import Path

from ballbot.config import ConfigError, Table
from ballbot.hal.messages import Estimator
from ballbot.hal.protocol import CONTROL_RATE_HZ
from ballbot.scenario import placement
from ballbot.scenario.briefing import (
    check_robot_at,
    read_localization,
    read_start_told,
    read_surface,
)
from ballbot.scenario.match import check_match, read_match
from ballbot.scenario.players import player_pose, read_player
from ballbot.scenario.schema import (
    LINK_COUNTERS,
    LOCALIZATION_METRICS,
    MAX_LINK_CORRUPTION,
    BallConfig,
    CourtConfig,
    Criterion,
    Distractor,
    Kidnap,
    Lighting,
    LinkConfig,
    MetricConfig,
    MetricKind,
    Op,
    RobotStart,
    Scenario,
    SimConfig,
)
from ballbot.scenario.tasks import check_goto, read_task


def load_scenario(path: Path | str) -> Scenario:
    """Load and validate a scenario file.

    Raises:
        ConfigError: the file is missing, not TOML, or not a valid scenario; the message names
            the file, the key and what was expected.
    """
    path = Path(path)
    return parse_scenario(read_toml_file(path, "scenario file"), source=str(path))


def read_toml_file(path: Path, what: str, max_bytes: int | None = None) -> dict:
    """A TOML file's tables (``read_text_file``'s checks first); a ConfigError naming it."""
    text = read_text_file(path, what, MAX_SCENARIO_BYTES if max_bytes is None else max_bytes)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not a {what}: its tables or arrays nest too deep") from None


def read_text_file(path: Path, what: str, max_bytes: int) -> str:
    """A regular UTF-8 file's text, at most ``max_bytes``; a ConfigError saying what is wrong.

    A FIFO, a device (``/dev/zero``) or a directory is refused before it is opened: reading one
    would block or never end.
    """
    try:
        info = path.stat()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such {what}") from None
    except OSError as error:
        raise ConfigError(f"{path}: cannot read: {error.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"{path}: not a regular file (a {what} is a TOML file)")
    if info.st_size > max_bytes:
        raise ConfigError(
            f"{path}: {info.st_size} bytes is too large for a {what} (at most {max_bytes})"
        )
    try:
        with path.open("rb") as file:
            data = file.read(max_bytes + 1)
    except OSError as error:
        raise ConfigError(f"{path}: cannot read: {error.strerror}") from None
    if len(data) > max_bytes:
        raise ConfigError(f"{path}: too large for a {what} (at most {max_bytes} bytes)")
    try:
        return data.decode("utf-8-sig")  # an editor's byte-order mark is not the text
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path}: not UTF-8 text (byte {error.start})") from None


def parse_scenario(data: dict, *, source: str) -> Scenario:
    """Validate a scenario already parsed from TOML; ``source`` names it in errors."""
    top = Table(source, data)
    duration_s = top.number("duration_s", minimum=0.0, maximum=3600.0, exclusive_minimum=True)
    scenario = Scenario(
        name=top.string("name"),
        description=top.string("description", "", lines=True),
        source=source,
        seed=top.integer("seed", 0, minimum=0, maximum=2**32 - 1),
        duration_s=duration_s,
        court=_court(top.table("court", {})),
        robot=_robot(top.table("robot")),
        balls=top.tables("balls", lambda t: _ball(t, duration_s), max_count=MAX_BALLS),
        players=top.tables("players", read_player, max_count=MAX_PLAYERS),
        driver=read_task(top.table("driver", {})),
        sim=_sim(top.table("sim", {})),
        link=_link(top.table("link", {}), duration_s),
        localization=read_localization(top.table("localization", {})),
        kidnaps=top.tables("kidnap", lambda t: _kidnap(t, duration_s), max_count=100),
        metrics=top.tables("metrics", lambda t: _metric(t, duration_s), max_count=100),
        criteria=top.tables("criteria", _criterion, max_count=100),
        match=read_match(top.table("match", {}), duration_s),
    )
    top.finish()
    _check_placements(scenario, top)
    _check_criteria_refer_to_metrics(scenario, top)
    _check_localization_metrics(scenario, top)
    check_goto(scenario, top)
    check_match(scenario, top)
    return scenario


def _court(table: Table) -> CourtConfig:
    colours = read_surface(table)
    config = CourtConfig(
        court_rgb=colours.court_rgb,
        runoff_rgb=colours.runoff_rgb,
        line_rgb=colours.line_rgb,
        lighting=table.choice("lighting", Lighting, "midday", what="lighting preset"),
        shadows=table.boolean("shadows", False),
        distractors=tuple(_distractor(table, name) for name in table.strings("distractors", ())),
    )
    table.finish()
    return config


def _distractor(table: Table, name: str) -> Distractor:
    allowed = [d.value for d in Distractor]
    if name not in allowed:
        raise table.error(
            "distractors", f"unknown distractor {name!r}; expected any of {', '.join(allowed)}"
        )
    return Distractor(name)


def _robot(table: Table) -> RobotStart:
    x_m, y_m, heading_deg = table.numbers("start", 3)
    check_robot_at(table, "start", (x_m, y_m, math.radians(heading_deg)))
    told = read_start_told(table)
    start = RobotStart(
        pose=(x_m, y_m, math.radians(heading_deg)),
        prior=told.prior,
        parked_at=told.parked_at,
        prior_spread=told.prior_spread,
        pan_rad=told.pan_rad,
        tilt_rad=told.tilt_rad,
    )
    table.finish()
    return start


def _ball(table: Table, duration_s: float) -> BallConfig:
    position = table.numbers("position", 2)
    problem = placement.ball_position_problem(COURT, BALL_RADIUS_M, position)
    if problem is not None:
        raise table.error("position", problem)
    velocity = table.numbers("velocity", 2, (0.0, 0.0))
    if math.hypot(*velocity) > placement.MAX_BALL_SPEED_MPS:
        raise table.error(
            "velocity",
            f"{math.hypot(*velocity):g} m/s is faster than any ball is hit "
            f"(at most {placement.MAX_BALL_SPEED_MPS:g} m/s)",
        )
    appear_s = _before_the_end(table, "appear_s", duration_s) if table.has("appear_s") else 0.0
    return BallConfig(position_m=position, velocity_mps=velocity, appear_s=appear_s)


def _divides(table: Table, name: str, value: float, whole: float, what: str) -> float:
    """Refuse ``value`` unless ``whole / value`` is a whole number (``what`` says of what)."""
    ratio = whole / value
    if abs(ratio - round(ratio)) > 1e-6:
        allowed = [whole / n for n in (1, 2, 4, 5, 8, 10, 16, 20, 25, 40)]
        near = min(allowed, key=lambda v: abs(v - value))
        raise table.error(name, f"{value:g} does not divide {what} (nearest that does: {near:g})")
    return value


def _sim(table: Table) -> SimConfig:
    period_s = 1.0 / CONTROL_RATE_HZ
    config = SimConfig(
        physics_dt_s=_divides(
            table,
            "physics_dt_s",
            table.number("physics_dt_s", 0.002, minimum=0.0005, maximum=0.005),
            period_s,
            f"the firmware's {period_s * 1000:g} ms control period",
        ),
        odometry_rate_hz=_divides(
            table,
            "odometry_rate_hz",
            table.number("odometry_rate_hz", 50.0, minimum=1.0, maximum=CONTROL_RATE_HZ),
            CONTROL_RATE_HZ,
            f"the firmware's {CONTROL_RATE_HZ:g} Hz control rate",
        ),
        camera_rate_hz=table.number(
            "camera_rate_hz", 15.0, minimum=0.0, maximum=100.0, exclusive_minimum=True
        ),
        cameras=table.boolean("cameras", True),
        image_blur_px=table.number("image_blur_px", 0.6, minimum=0.0, maximum=5.0),
        image_noise_dn=table.number("image_noise_dn", 2.0, minimum=0.0, maximum=50.0),
        mocap=table.boolean("mocap", False),
        mocap_rate_hz=table.number("mocap_rate_hz", 50.0, minimum=1.0, maximum=500.0),
        mocap_noise_m=table.number("mocap_noise_m", 0.001, minimum=0.0, maximum=1.0),
        mocap_noise_rad=math.radians(
            table.number("mocap_noise_deg", 0.1, minimum=0.0, maximum=45.0)
        ),
    )
    table.finish()
    return config


def _link(table: Table, duration_s: float) -> LinkConfig:
    config = LinkConfig(
        cut_at_s=(
            table.number("cut_at_s", minimum=0.0, maximum=duration_s)
            if table.has("cut_at_s")
            else None
        ),
        corruption=table.number("corruption", 0.0, minimum=0.0, maximum=MAX_LINK_CORRUPTION),
        hal=table.string("hal", "direct"),
    )
    if config.hal not in HAL_NAMES:
        raise table.error(
            "hal", f"unknown HAL {config.hal!r}; expected one of {', '.join(HAL_NAMES)}"
        )
    table.finish()
    return config


def _kidnap(table: Table, duration_s: float) -> Kidnap:
    x_m, y_m, heading_deg = table.numbers("to", 3)
    check_robot_at(table, "to", (x_m, y_m, math.radians(heading_deg)))
    return Kidnap(
        at_s=_before_the_end(table, "at_s", duration_s),
        pose=(x_m, y_m, math.radians(heading_deg)),
    )


def _before_the_end(table: Table, name: str, duration_s: float) -> float:
    """A time in [0, duration_s): what happens at the run's end never happens."""
    at_s = table.number(name, minimum=0.0, maximum=duration_s)
    if at_s >= duration_s:
        raise table.error(name, f"must be before the run's end ({duration_s:g} s), got {at_s:g}")
    return at_s


def _metric(table: Table, duration_s: float) -> MetricConfig:
    to_s = table.number("to_s", duration_s, minimum=0.0, maximum=duration_s)
    if table.has("last_s"):
        if table.has("from_s"):
            raise table.error("last_s", "give from_s or last_s, not both")
        from_s = max(0.0, to_s - table.number("last_s", minimum=0.0, exclusive_minimum=True))
    else:
        from_s = table.number("from_s", 0.0, minimum=0.0, maximum=duration_s)
    if to_s < from_s:
        raise table.error("to_s", f"must not be before from_s ({from_s:g}), got {to_s:g}")
    kind = table.choice("kind", MetricKind, what="metric kind")
    if kind is MetricKind.LINK_COUNTER:
        counter = table.string("counter")
        if counter not in LINK_COUNTERS:
            raise table.error(
                "counter",
                f"unknown link counter {counter!r}; expected one of {', '.join(LINK_COUNTERS)}",
            )
        return MetricConfig(
            name=table.string("name"), kind=kind, from_s=from_s, to_s=to_s, counter=counter
        )
    if kind not in LOCALIZATION_METRICS:
        return MetricConfig(name=table.string("name"), kind=kind, from_s=from_s, to_s=to_s)
    estimator = table.choice("estimator", Estimator, Estimator.MCL.value, what="estimator")
    return MetricConfig(
        name=table.string("name"),
        kind=kind,
        from_s=from_s,
        to_s=to_s,
        estimator=estimator,
        tolerance_m=table.number("tolerance_m", 0.5, minimum=0.0, exclusive_minimum=True),
        tolerance_rad=math.radians(
            table.number("tolerance_deg", 10.0, minimum=0.0, maximum=180.0, exclusive_minimum=True)
        ),
        hold_s=table.number("hold_s", 2.0, minimum=0.0),
        up_to_symmetry=table.boolean("up_to_symmetry", False),
    )


def _criterion(table: Table) -> Criterion:
    metric = table.string("metric")
    op = table.choice("op", Op, what="operator")
    missing = table.string("missing", "fail")
    if missing not in ("fail", "pass"):
        raise table.error("missing", f"expected 'fail' or 'pass', got {missing!r}")
    if table.has("than"):
        if table.has("value"):
            raise table.error("than", "compare with a value or with another metric, not both")
        return Criterion(
            metric=metric,
            op=op,
            threshold=math.nan,
            other=table.string("than"),
            factor=table.number("factor", 1.0, minimum=0.0, maximum=1e6, exclusive_minimum=True),
            missing_passes=missing == "pass",
        )
    return Criterion(
        metric=metric, op=op, threshold=table.number("value"), missing_passes=missing == "pass"
    )


def _check_placements(scenario: Scenario, top: Table) -> None:
    """No ball starts inside the robot, nor appears inside another ball or a player.

    A ball is checked where it appears, against the players where they are then (a ball due
    where the car stands waits for it to leave: sim/world.py), and against the balls due at the
    same time; a player is checked against the robot at its start.
    """
    start = scenario.robot.pose
    for index, player in enumerate(scenario.players):
        key = f"players[{index}].{'schedule' if player.schedule_s else 'path'}"
        if placement.player_on_robot(ROBOT, start, player_pose(player, 0.0)[:2]):
            raise top.error(
                key,
                f"{list(player.path_m[0])}: the player would stand on the robot at its start "
                f"{list(start[:2])} (a player reaches {placement.PLAYER_REACH_M:g} m)",
            )
        for ball_index, ball in enumerate(scenario.balls):
            there = player_pose(player, ball.appear_s)[:2]
            if math.dist(there, ball.position_m) < placement.PLAYER_REACH_M + BALL_RADIUS_M:
                said = f"{list(ball.position_m)} (a player reaches {placement.PLAYER_REACH_M:g} m)"
                if ball.appear_s > 0.0:
                    raise top.error(
                        f"balls[{ball_index}].appear_s",
                        f"players[{index}] stands at {[round(c, 3) for c in there]} at "
                        f"{ball.appear_s:g} s: the ball would appear on the player at {said}",
                    )
                raise top.error(key, f"{list(there)}: the player would stand on the ball at {said}")
    for index, ball in enumerate(scenario.balls):
        if ball.appear_s == 0.0 and placement.ball_on_robot(
            ROBOT, start, BALL_RADIUS_M, ball.position_m
        ):
            raise top.error(
                f"balls[{index}].position",
                f"{list(ball.position_m)} is under the robot at its start {list(start[:2])}",
            )
        for other in range(index):
            gap = math.dist(ball.position_m, scenario.balls[other].position_m)
            if gap < 2.0 * BALL_RADIUS_M and ball.appear_s == scenario.balls[other].appear_s:
                raise top.error(
                    f"balls[{index}].position",
                    f"overlaps balls[{other}] ({gap:.3f} m apart, a ball is "
                    f"{2 * BALL_RADIUS_M:g} m wide)",
                )


def _check_localization_metrics(scenario: Scenario, top: Table) -> None:
    if scenario.localization.enabled and not scenario.sim.cameras:
        raise top.error(
            "localization.enabled", "the filter needs the cameras' images: set [sim] cameras"
        )
    for index, metric in enumerate(scenario.metrics):
        if metric.kind in LOCALIZATION_METRICS and not scenario.localization.enabled:
            raise top.error(
                f"metrics[{index}].kind",
                f"{metric.kind.value!r} needs the stack to localize: set [localization] enabled",
            )
    if scenario.localization.particles is not None and not scenario.localization.enabled:
        raise top.error(
            "localization.particles", "the filter is off: set [localization] enabled = true"
        )


def _check_criteria_refer_to_metrics(scenario: Scenario, top: Table) -> None:
    names = [m.name for m in scenario.metrics]
    if len(set(names)) != len(names):
        raise top.error("metrics", f"metric names must be unique, got {names}")
    for index, criterion in enumerate(scenario.criteria):
        for key, name in (("metric", criterion.metric), ("than", criterion.other)):
            if name is not None and name not in names:
                raise top.error(
                    f"criteria[{index}].{key}",
                    f"no metric named {name!r}; metrics: {', '.join(names)}",
                )


COURT, ROBOT, BALL_RADIUS_M = placement.COURT, placement.ROBOT, placement.BALL_RADIUS_M
MAX_SCENARIO_BYTES = 1 << 20  # a scenario is a few kB; a megabyte is surely not one
MAX_BALLS = 100  # a coach's basket; the twin runs about real time with this many
MAX_PLAYERS = 8  # doubles, and a coach or two

# The backends a scenario may name (``[link] hal``); the twin's runner holds them.
HAL_NAMES = ("direct", "serial", "avr")
