"""What a scenario holds, loaded: the world to build, the truth, the stack's brief, the judging.

Everything here is SI (degrees exist only in the files, converted by ``loader``). A scenario
mixes what the twin needs (the true start pose, the balls, the players, the lighting) with what
the stack is told (``Scenario.brief()``): only the Brief reaches the stack.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from ballbot.court_raster import SurfaceColours
from ballbot.hal.messages import Estimator
from ballbot.localization.priors import StartPrior
from ballbot.mission.brief import Brief, LocalizationConfig, Task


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


class Kit(enum.Enum):
    """What a scripted player wears; sim/players.py holds the colours."""

    WHITE = "white"  # white shirt, shorts and shoes
    DARK = "dark"  # navy shirt, black shorts, dark shoes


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
    FALSE_CONFIDENCE = "false_confidence"
    LOCALIZED_FRACTION = "localized_fraction"
    LINK_COUNTER = "link_counter"
    CROSS_TRACK_MEAN = "cross_track_mean"
    CROSS_TRACK_MAX = "cross_track_max"
    GOAL_POSITION_ERROR = "goal_position_error"
    GOAL_HEADING_ERROR = "goal_heading_error"
    ARRIVED = "arrived"
    MIN_PLAYER_DISTANCE = "min_player_distance_m"
    PLAYER_CONTACTS = "player_contacts"
    COLLISIONS = "collisions"
    DEAD_BALLS = "dead_balls"
    BALLS_RETRIEVED = "balls_retrieved"
    RETRIEVAL_TIME_MEAN = "retrieval_time_mean"
    RETRIEVAL_TIME_MAX = "retrieval_time_max"
    INCURSIONS_DURING_PLAY = "incursions_during_play"
    REPARK_ERROR = "repark_error"
    REPARK_HEADING_ERROR = "repark_heading_error"
    GAVE_UP = "gave_up"
    PICKUP_ATTEMPTS = "pickup_attempts"
    BALLS_PICKED_UP = "balls_picked_up"


LOCALIZATION_METRICS = (
    MetricKind.POSITION_RMS,
    MetricKind.HEADING_RMS,
    MetricKind.TIME_TO_LOCALIZE,
    MetricKind.FALSE_CONFIDENCE,
    MetricKind.LOCALIZED_FRACTION,
)

# What a path-following driver must be there to be measured against.
TRACKING_METRICS = (
    MetricKind.CROSS_TRACK_MEAN,
    MetricKind.CROSS_TRACK_MAX,
    MetricKind.GOAL_POSITION_ERROR,
    MetricKind.GOAL_HEADING_ERROR,
    MetricKind.ARRIVED,
)

# What only a ball boy (``[driver] kind = "ball_boy"``: its delivery and parking poses) has.
BALL_BOY_METRICS = (
    MetricKind.BALLS_RETRIEVED,
    MetricKind.RETRIEVAL_TIME_MEAN,
    MetricKind.RETRIEVAL_TIME_MAX,
    MetricKind.REPARK_ERROR,
    MetricKind.REPARK_HEADING_ERROR,
)

# The serial link's counters a ``link_counter`` metric may name (the report's ``link`` keys).
LINK_COUNTERS = (
    "frames_sent",
    "frames_received",
    "dropped_crc",
    "dropped_framing",
    "unknown",
    "lost",
    "implausible",
    "firmware_resets",
    "reconnects",
    "write_errors",
    "bytes_corrupted",
    "firmware_boots",
)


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
    prior_spread: tuple[float, float] | None = None  # (position_std_m, heading_std_rad) told
    pan_rad: float
    tilt_rad: float


@dataclass(frozen=True, slots=True, kw_only=True)
class BallConfig:
    """A ball put on the court at ``appear_s`` (0: there from the start) with a velocity.

    Until ``appear_s`` the ball is out of the scene (sim/world.py parks it far outside the
    fence); then it is put down at ``position_m`` with ``velocity_mps``: a serve into the net, a
    rally ball rolling to the fence.
    """

    position_m: tuple[float, float]
    velocity_mps: tuple[float, float]
    appear_s: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class PlayerConfig:
    """A scripted player walking a path of waypoints (court frame), in a kit.

    A path of one point is a player standing there, facing ``heading_rad``. With
    ``schedule_s`` (one time per point of ``path_m``) the player keeps a timetable instead:
    at the first point until its time, moving straight from point to point to be at each at
    its time, at the last from then on (``speed_mps``, ``start_s`` and ``loop`` unused).
    With ``give_way_m`` > 0 the player stops short of the car as a person would: a step that
    would bring their body nearer the car's footprint than that waits, and the rest of their
    walk runs that much late (``sim.players.PlayerClocks``); at 0 they keep to their script
    whatever stands in the way.
    """

    path_m: tuple[tuple[float, float], ...]
    speed_mps: float
    start_s: float
    loop: bool
    kit: Kit = Kit.WHITE
    heading_rad: float = 0.0
    schedule_s: tuple[float, ...] = ()  # a timetable: when the player is at each point
    give_way_m: float = 0.0  # stop this far short of the car (0: never give way)


@dataclass(frozen=True, slots=True, kw_only=True)
class MatchConfig:
    """The match the referee knows of (truth, never told to the stack).

    Attributes:
        live_s: the live points, (t0_s, t1_s) each, sorted and apart: play is on from t0
            until t1.
    """

    live_s: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class SimConfig:
    """How the twin runs."""

    physics_dt_s: float
    odometry_rate_hz: float
    camera_rate_hz: float
    cameras: bool  # render the stereo cameras at the camera rate
    image_blur_px: float  # the camera's lens blur (Gaussian sigma)
    image_noise_dn: float  # its sensor noise (standard deviation, 0-255)
    mocap: bool = False  # motion-capture poses for the stack (a goto's pose = "mocap")
    mocap_rate_hz: float = 50.0
    mocap_noise_m: float = 0.001  # per position coordinate (standard deviation)
    mocap_noise_rad: float = 0.0017  # heading (standard deviation)


# Above this a HELLO and its HELLO_ACK rarely both arrive whole, odometry mostly does not, and
# the watchdog trips (docs/protocol.md, Corruption): no run could say anything.
MAX_LINK_CORRUPTION = 0.05


@dataclass(frozen=True, slots=True, kw_only=True)
class LinkConfig:
    """The serial line between the PandaBoard and the Arduino (and faults on it)."""

    cut_at_s: float | None  # the cable is cut at this time (None: never)
    corruption: float  # fraction of bytes with a flipped bit, each direction (--hal serial)
    hal: str = "direct"  # the backend the scenario runs on unless told otherwise (--hal)


@dataclass(frozen=True, slots=True, kw_only=True)
class Kidnap:
    """The referee picks the robot up at ``at_s`` and puts it down at ``pose`` (x, y, theta)."""

    at_s: float
    pose: tuple[float, float, float]


@dataclass(frozen=True, slots=True, kw_only=True)
class MetricConfig:
    """A named number the referee computes from ground truth over a time window.

    ``estimator``, ``tolerance_m``, ``tolerance_rad``, ``hold_s`` and ``up_to_symmetry`` are for
    the localization kinds, ``counter`` for ``link_counter`` (docs/scenarios.md).
    """

    name: str
    kind: MetricKind
    from_s: float
    to_s: float
    estimator: Estimator = Estimator.MCL
    tolerance_m: float = 0.5
    tolerance_rad: float = math.radians(10.0)
    hold_s: float = 2.0
    up_to_symmetry: bool = False
    counter: str | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Criterion:
    """A success criterion: ``metric op threshold``, or ``metric op factor x other``.

    With ``other`` (another metric's name) the threshold is that metric's value times
    ``factor`` (e.g. the filter's RMS below half the odometry's), and ``threshold`` is unused.
    A metric with no value (null: nothing happened, such as no watchdog trip) fails, unless
    ``missing_passes``.
    """

    metric: str
    op: Op
    threshold: float
    other: str | None = None
    factor: float = 1.0
    missing_passes: bool = False  # a metric with no value (null) passes rather than fails

    @property
    def name(self) -> str:
        """Readable name, e.g. 'balls_collected >= 1' or 'rms < 0.5 x odometry_rms'."""
        if self.other is not None:
            scale = "" if self.factor == 1.0 else f"{self.factor:g} x "
            return f"{self.metric} {self.op.value} {scale}{self.other}"
        return f"{self.metric} {self.op.value} {self.threshold:g}"

    def bound(self, values: dict[str, float]) -> float:
        """The value the metric is compared with, given every metric's value."""
        if self.other is None:
            return self.threshold
        return self.factor * values[self.other]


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
    driver: Task
    sim: SimConfig
    link: LinkConfig
    localization: LocalizationConfig
    kidnaps: tuple[Kidnap, ...]
    metrics: tuple[MetricConfig, ...]
    criteria: tuple[Criterion, ...]
    match: MatchConfig = MatchConfig()

    def brief(self) -> Brief:
        """What the stack is told: the prior, the court's colours, the mount, the task.

        Never the truth: the start pose, the balls, the players and the match stay with the
        twin.
        """
        court = self.court
        return Brief(
            prior=self.robot.prior,
            parked_at=self.robot.parked_at,
            prior_spread=self.robot.prior_spread,
            surface=SurfaceColours(
                court_rgb=court.court_rgb, runoff_rgb=court.runoff_rgb, line_rgb=court.line_rgb
            ),
            mount_rad=(self.robot.pan_rad, self.robot.tilt_rad),
            task=self.driver,
            localization=self.localization,
        )
