"""Scenario files: what world to build, what the stack is told, what to do, how to judge it.

A scenario is TOML, loaded strictly into frozen dataclasses (see ``ballbot.config``): an unknown
or misspelt key, a wrong type, an out-of-range value or an unknown name is a ConfigError naming
the file and the key. Degrees exist only here, in keys ending in ``_deg``; everything loaded is
SI. The file format is documented in docs/scenarios.md.
"""

from __future__ import annotations

import enum
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ballbot.config import ConfigError, Table
from ballbot.geometry import itf_doubles_court
from ballbot.hal.messages import Pickup


class Lighting(enum.Enum):
    """The paper's three test conditions (§IV-C); sim/lighting.py holds what each looks like."""

    MIDDAY = "midday"
    SUNSET = "sunset"
    OVERCAST = "overcast"


class Distractor(enum.Enum):
    """Things in the scene that are not balls but may look like them (§VI-B)."""

    TREES = "trees"
    STONES = "stones"
    BENCH = "bench"


class StartPrior(enum.Enum):
    """What the stack is told about where it starts (§IV-C2)."""

    CORNER = "corner"  # placed by the sideline facing the service line, a corner in view
    ZONE = "zone"  # in one of two starting zones
    UNKNOWN = "unknown"  # anywhere on the court or run-off
    PARKED = "parked"  # at its parking spot, surveyed once: [robot] parked_at


class MetricKind(enum.Enum):
    """How the referee computes a metric from ground truth; see docs/scenarios.md."""

    TURNING_RADIUS = "turning_radius"
    MEAN_SPEED = "mean_speed"
    MAX_SPEED_ERROR = "max_speed_error"
    DISTANCE = "distance"
    ENCODER_ERROR = "encoder_error"
    BALLS_COLLECTED = "balls_collected"
    BALLS_EJECTED = "balls_ejected"
    WATCHDOG_TRIP_AFTER = "watchdog_trip_after"
    STOPPED_AFTER = "stopped_after"
    HEADING_CHANGE = "heading_change"
    DISPLACEMENT = "displacement"
    POSITION_RMS = "position_rms"
    HEADING_RMS = "heading_rms"
    TIME_TO_LOCALIZE = "time_to_localize"


LOCALIZATION_METRICS = (
    MetricKind.POSITION_RMS,
    MetricKind.HEADING_RMS,
    MetricKind.TIME_TO_LOCALIZE,
)
ESTIMATORS = ("mcl", "odometry")


class Op(enum.Enum):
    """Comparison of a criterion."""

    LT = "<"
    LE = "<="
    GT = ">"
    GE = ">="

    def holds(self, value: float, threshold: float) -> bool:
        """Return whether ``value op threshold``."""
        return {
            Op.LT: value < threshold,
            Op.LE: value <= threshold,
            Op.GT: value > threshold,
            Op.GE: value >= threshold,
        }[self]


SURFACES: dict[str, tuple[float, float, float]] = {
    # RGB albedo of common acrylic hard-court colours (before lighting).
    "green": (0.24, 0.42, 0.30),
    "blue": (0.16, 0.30, 0.52),
    "red": (0.55, 0.25, 0.20),
}


@dataclass(frozen=True, slots=True, kw_only=True)
class CourtConfig:
    """The court and what surrounds it."""

    court_rgb: tuple[float, float, float]
    runoff_rgb: tuple[float, float, float]
    line_rgb: tuple[float, float, float]
    lighting: Lighting
    shadows: bool
    distractors: tuple[Distractor, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class RobotStart:
    """Where the robot starts (truth) and what the stack is told about it."""

    pose: tuple[float, float, float]  # x_m, y_m, theta_rad of the rear-axle centre
    prior: StartPrior
    parked_at: tuple[float, float, float] | None = None  # what the stack is told, for PARKED
    pan_rad: float
    tilt_rad: float


@dataclass(frozen=True, slots=True, kw_only=True)
class BallConfig:
    """A ball on the court at t = 0."""

    position_m: tuple[float, float]
    velocity_mps: tuple[float, float]


@dataclass(frozen=True, slots=True, kw_only=True)
class PlayerConfig:
    """A scripted player walking a path of waypoints (court frame)."""

    path_m: tuple[tuple[float, float], ...]
    speed_mps: float
    start_s: float
    loop: bool


@dataclass(frozen=True, slots=True, kw_only=True)
class ScriptStep:
    """One step of an open-loop script: hold a command for a duration."""

    duration_s: float
    speed_mps: float
    steering_rad: float
    pickup: Pickup
    mount_rad: tuple[float, float] | None  # (pan_rad, tilt_rad), or None to leave it


@dataclass(frozen=True, slots=True, kw_only=True)
class SimConfig:
    """How the twin runs."""

    physics_dt_s: float
    odometry_rate_hz: float
    camera_rate_hz: float
    cameras: bool  # render the stereo cameras at the camera rate
    image_blur_px: float  # the camera's lens blur (Gaussian sigma)
    image_noise_dn: float  # its sensor noise (standard deviation, 0-255)


@dataclass(frozen=True, slots=True, kw_only=True)
class LinkConfig:
    """The serial line between the PandaBoard and the Arduino (and faults on it)."""

    cut_at_s: float | None  # the cable is cut at this time (None: never)
    corruption: float  # fraction of bytes with a flipped bit, each direction (--hal serial)


@dataclass(frozen=True, slots=True, kw_only=True)
class LocalizationConfig:
    """Whether the stack localizes during the run, and with how many particles."""

    enabled: bool
    particles: int | None  # None: the default for the start prior


@dataclass(frozen=True, slots=True, kw_only=True)
class Kidnap:
    """The referee picks the robot up at ``at_s`` and puts it down at ``pose`` (x, y, theta)."""

    at_s: float
    pose: tuple[float, float, float]


@dataclass(frozen=True, slots=True, kw_only=True)
class MetricConfig:
    """A named number the referee computes from ground truth over a time window.

    ``estimator``, ``tolerance_m``, ``tolerance_rad``, ``hold_s`` and ``up_to_symmetry`` are for
    the localization kinds (docs/scenarios.md).
    """

    name: str
    kind: MetricKind
    from_s: float
    to_s: float
    estimator: str = "mcl"
    tolerance_m: float = 0.5
    tolerance_rad: float = math.radians(10.0)
    hold_s: float = 2.0
    up_to_symmetry: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class Criterion:
    """A success criterion: ``metric op threshold``."""

    metric: str
    op: Op
    threshold: float

    @property
    def name(self) -> str:
        """Readable name, e.g. 'balls_collected >= 1'."""
        return f"{self.metric} {self.op.value} {self.threshold:g}"


@dataclass(frozen=True, slots=True, kw_only=True)
class Scenario:
    """A whole scenario file, loaded."""

    name: str
    description: str
    source: str
    seed: int
    duration_s: float
    court: CourtConfig
    robot: RobotStart
    balls: tuple[BallConfig, ...]
    players: tuple[PlayerConfig, ...]
    script: tuple[ScriptStep, ...]
    sim: SimConfig
    link: LinkConfig
    localization: LocalizationConfig
    kidnaps: tuple[Kidnap, ...]
    metrics: tuple[MetricConfig, ...]
    criteria: tuple[Criterion, ...]


def load_scenario(path: Path | str) -> Scenario:
    """Load and validate a scenario file.

    Raises:
        ConfigError: the file is missing, not TOML, or not a valid scenario; the message names
            the file, the key and what was expected.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such scenario file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(f"{path}: cannot read: {error}") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None
    return parse_scenario(data, source=str(path))


def parse_scenario(data: dict, *, source: str) -> Scenario:
    """Validate a scenario already parsed from TOML; ``source`` names it in errors."""
    top = Table(source, data)
    duration_s = top.number("duration_s", minimum=0.0, maximum=3600.0, exclusive_minimum=True)
    scenario = Scenario(
        name=top.string("name"),
        description=top.string("description", ""),
        source=source,
        seed=top.integer("seed", 0, minimum=0, maximum=2**32 - 1),
        duration_s=duration_s,
        court=_court(top.table("court", {})),
        robot=_robot(top.table("robot")),
        balls=top.tables("balls", _ball),
        players=top.tables("players", _player),
        script=_script(top.table("driver", {})),
        sim=_sim(top.table("sim", {})),
        link=_link(top.table("link", {}), duration_s),
        localization=_localization(top.table("localization", {})),
        kidnaps=top.tables("kidnap", lambda t: _kidnap(t, duration_s)),
        metrics=top.tables("metrics", lambda t: _metric(t, duration_s)),
        criteria=top.tables("criteria", _criterion),
    )
    top.finish()
    _check_criteria_refer_to_metrics(scenario, top)
    _check_localization_metrics(scenario, top)
    return scenario


def _rgb(table: Table, name: str, default: tuple[float, float, float]) -> tuple:
    rgb = table.numbers(name, 3, default)
    if not all(0.0 <= c <= 1.0 for c in rgb):
        raise table.error(name, f"RGB components must be in [0, 1], got {list(rgb)}")
    return rgb


def _court(table: Table) -> CourtConfig:
    surface = table.string("surface", "green")
    if surface not in SURFACES:
        raise table.error(
            "surface",
            f"unknown surface {surface!r}; expected one of "
            f"{', '.join(SURFACES)} (or set court_rgb)",
        )
    court_rgb = _rgb(table, "court_rgb", SURFACES[surface])
    config = CourtConfig(
        court_rgb=court_rgb,
        runoff_rgb=_rgb(table, "runoff_rgb", court_rgb),
        line_rgb=_rgb(table, "line_rgb", (0.93, 0.93, 0.92)),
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


def _within_area(table: Table, name: str, xy: tuple[float, ...]) -> None:
    half_x, half_y = itf_doubles_court().area_half_extent_m
    if abs(xy[0]) > half_x or abs(xy[1]) > half_y:
        raise table.error(
            name,
            f"({xy[0]:g}, {xy[1]:g}) is outside the fenced area "
            f"|x| <= {half_x:g}, |y| <= {half_y:g} m",
        )


def _robot(table: Table) -> RobotStart:
    x_m, y_m, heading_deg = table.numbers("start", 3)
    _within_area(table, "start", (x_m, y_m))
    prior = table.choice("prior", StartPrior, "corner", what="start prior")
    parked_at = None
    if prior is StartPrior.PARKED:
        if not table.has("parked_at"):
            raise table.error("parked_at", 'prior = "parked" needs the parking spot [x, y, deg]')
        px, py, pdeg = table.numbers("parked_at", 3)
        _within_area(table, "parked_at", (px, py))
        parked_at = (px, py, math.radians(pdeg))
    elif table.has("parked_at"):
        raise table.error("parked_at", f'only for prior = "parked", not {prior.value!r}')
    start = RobotStart(
        pose=(x_m, y_m, math.radians(heading_deg)),
        prior=prior,
        parked_at=parked_at,
        pan_rad=math.radians(table.number("pan_deg", 0.0, minimum=-90.0, maximum=90.0)),
        tilt_rad=math.radians(table.number("tilt_deg", 12.0, minimum=-90.0, maximum=90.0)),
    )
    table.finish()
    return start


def _ball(table: Table) -> BallConfig:
    position = table.numbers("position", 2)
    _within_area(table, "position", position)
    return BallConfig(position_m=position, velocity_mps=table.numbers("velocity", 2, (0.0, 0.0)))


def _player(table: Table) -> PlayerConfig:
    path = table.points("path", min_count=2)
    for point in path:
        _within_area(table, "path", point)
    return PlayerConfig(
        path_m=path,
        speed_mps=table.number("speed_mps", 1.0, minimum=0.0, maximum=8.0, exclusive_minimum=True),
        start_s=table.number("start_s", 0.0, minimum=0.0),
        loop=table.boolean("loop", False),
    )


def _script(table: Table) -> tuple[ScriptStep, ...]:
    kind = table.string("kind", "script")
    if kind != "script":
        raise table.error("kind", f"unknown driver {kind!r}; expected 'script'")
    steps = table.tables("steps", _step)
    table.finish()
    return steps


def _step(table: Table) -> ScriptStep:
    pan = table.number("pan_deg", minimum=-90.0, maximum=90.0) if table.has("pan_deg") else None
    tilt = table.number("tilt_deg", minimum=-90.0, maximum=90.0) if table.has("tilt_deg") else None
    if (pan is None) != (tilt is None):
        raise table.error(
            "pan_deg" if pan is None else "tilt_deg", "set pan_deg and tilt_deg together"
        )
    return ScriptStep(
        duration_s=table.number("duration_s", minimum=0.0, exclusive_minimum=True),
        speed_mps=table.number("speed_mps", 0.0, minimum=-3.0, maximum=3.0),
        steering_rad=math.radians(table.number("steering_deg", 0.0, minimum=-45.0, maximum=45.0)),
        pickup=table.choice("pickup", Pickup, "off", what="pickup state"),
        mount_rad=None if pan is None else (math.radians(pan), math.radians(tilt)),
    )


def _sim(table: Table) -> SimConfig:
    config = SimConfig(
        physics_dt_s=table.number("physics_dt_s", 0.002, minimum=0.0005, maximum=0.005),
        odometry_rate_hz=table.number("odometry_rate_hz", 50.0, minimum=1.0, maximum=200.0),
        camera_rate_hz=table.number(
            "camera_rate_hz", 15.0, minimum=0.0, maximum=100.0, exclusive_minimum=True
        ),
        cameras=table.boolean("cameras", True),
        image_blur_px=table.number("image_blur_px", 0.6, minimum=0.0, maximum=5.0),
        image_noise_dn=table.number("image_noise_dn", 2.0, minimum=0.0, maximum=50.0),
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
        corruption=table.number("corruption", 0.0, minimum=0.0, maximum=1.0),
    )
    table.finish()
    return config


def _localization(table: Table) -> LocalizationConfig:
    config = LocalizationConfig(
        enabled=table.boolean("enabled", False),
        particles=(
            table.integer("particles", minimum=10, maximum=100_000)
            if table.has("particles")
            else None
        ),
    )
    table.finish()
    return config


def _kidnap(table: Table, duration_s: float) -> Kidnap:
    x_m, y_m, heading_deg = table.numbers("to", 3)
    _within_area(table, "to", (x_m, y_m))
    return Kidnap(
        at_s=table.number("at_s", minimum=0.0, maximum=duration_s),
        pose=(x_m, y_m, math.radians(heading_deg)),
    )


def _metric(table: Table, duration_s: float) -> MetricConfig:
    from_s = table.number("from_s", 0.0, minimum=0.0, maximum=duration_s)
    to_s = table.number("to_s", duration_s, minimum=0.0, maximum=duration_s)
    if to_s < from_s:
        raise table.error("to_s", f"must not be before from_s ({from_s:g}), got {to_s:g}")
    kind = table.choice("kind", MetricKind, what="metric kind")
    if kind not in LOCALIZATION_METRICS:
        return MetricConfig(name=table.string("name"), kind=kind, from_s=from_s, to_s=to_s)
    estimator = table.string("estimator", "mcl")
    if estimator not in ESTIMATORS:
        raise table.error(
            "estimator", f"unknown estimator {estimator!r}; expected one of {', '.join(ESTIMATORS)}"
        )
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
    return Criterion(
        metric=table.string("metric"),
        op=table.choice("op", Op, what="operator"),
        threshold=table.number("value"),
    )


def _check_localization_metrics(scenario: Scenario, top: Table) -> None:
    for index, metric in enumerate(scenario.metrics):
        if metric.kind in LOCALIZATION_METRICS and not scenario.localization.enabled:
            raise top.error(
                f"metrics[{index}].kind",
                f"{metric.kind.value!r} needs the stack to localize: set [localization] enabled",
            )
        if metric.kind in LOCALIZATION_METRICS and not scenario.sim.cameras:
            raise top.error(
                f"metrics[{index}].kind", f"{metric.kind.value!r} needs the cameras ([sim] cameras)"
            )


def _check_criteria_refer_to_metrics(scenario: Scenario, top: Table) -> None:
    names = [m.name for m in scenario.metrics]
    if len(set(names)) != len(names):
        raise top.error("metrics", f"metric names must be unique, got {names}")
    for index, criterion in enumerate(scenario.criteria):
        if criterion.metric not in names:
            raise top.error(
                f"criteria[{index}].metric",
                f"no metric named {criterion.metric!r}; metrics: {', '.join(names)}",
            )
