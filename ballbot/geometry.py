"""Physical facts of the court, the ball and the robot, each defined once.

Every other module (the twin's MJCF and court texture, the localization's court model, the
planner's footprint) takes its numbers from here; tests assert that the MJCF agrees.

Frames: the court frame has its origin on the ground at the centre of the net, x along the
court's length (towards one baseline), y across, z up. Robot poses are the rear-axle centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm


@dataclass(frozen=True, slots=True, kw_only=True)
class CourtLine:
    """One painted line: a rectangle swept along its centreline.

    The rectangle spans ``start_m`` to ``end_m`` along the centreline (ends are not extended)
    and ``width_m`` across it. Points are (x_m, y_m) in the court frame.
    """

    name: str
    start_m: tuple[float, float]
    end_m: tuple[float, float]
    width_m: float

    def __post_init__(self) -> None:
        if not self.width_m > 0.0:
            raise ValueError(f"CourtLine {self.name!r} needs a positive width, got {self.width_m}")
        if self.start_m == self.end_m:
            raise ValueError(f"CourtLine {self.name!r} has zero length")

    def corners_m(self) -> np.ndarray:
        """Return the rectangle's four corners, shape (4, 2): x_m, y_m, counter-clockwise."""
        start = np.asarray(self.start_m, dtype=float)
        end = np.asarray(self.end_m, dtype=float)
        along = (end - start) / pr.norm_rows(end - start)
        across = np.array([-along[1], along[0]]) * (self.width_m / 2.0)
        return np.array([start - across, end - across, end + across, start + across])


@dataclass(frozen=True, slots=True, kw_only=True)
class Court:
    """A tennis court: its lines, net, posts and the run-off around it (court frame, metres)."""

    length_m: float
    doubles_width_m: float
    singles_width_m: float
    service_line_from_net_m: float
    line_width_m: float
    baseline_width_m: float
    centre_mark_length_m: float
    net_height_centre_m: float
    net_height_posts_m: float
    post_outside_doubles_m: float
    post_diameter_m: float
    runoff_back_m: float
    runoff_side_m: float
    lines: tuple[CourtLine, ...]
    net_thickness_m: float = 0.02  # the net's slab (models/net/net.xml)

    @property
    def half_length_m(self) -> float:
        """Distance from the net to the outer edge of a baseline."""
        return self.length_m / 2.0

    @property
    def post_y_m(self) -> float:
        """Lateral position of the net posts' centres (one on each side, at +/- this)."""
        return self.doubles_width_m / 2.0 + self.post_outside_doubles_m

    @property
    def area_half_extent_m(self) -> tuple[float, float]:
        """Half extent (x_m, y_m) of the playing area including run-off: the fence line."""
        return (
            self.half_length_m + self.runoff_back_m,
            self.doubles_width_m / 2.0 + self.runoff_side_m,
        )

    def line(self, name: str) -> CourtLine:
        """Return the line called ``name``; raise KeyError naming the known lines."""
        for court_line in self.lines:
            if court_line.name == name:
                return court_line
        raise KeyError(f"no court line {name!r}; known: {[x.name for x in self.lines]}")

    def outer_corners_m(self) -> np.ndarray:
        """Return the doubles court's outer corners, shape (4, 2): x_m, y_m."""
        hx, hy = self.half_length_m, self.doubles_width_m / 2.0
        return np.array([[hx, hy], [hx, -hy], [-hx, -hy], [-hx, hy]])


def itf_doubles_court(*, line_width_m: float = 0.05, baseline_width_m: float = 0.05) -> Court:
    """Build the ITF doubles court (ITF Rules of Tennis 2024, Rule 1 and Appendix IV).

    Court 23.77 x 10.97 m (singles 8.23 m), service lines 6.40 m from the net; every
    measurement is to the outside of the lines, so the lines lie inside the court. Lines are
    2.5-5 cm wide, the baseline up to 10 cm; the centre mark is 10 cm long, drawn inside the
    court from the baseline. Net 0.914 m at the centre and 1.07 m at the posts, whose centres
    stand 0.914 m outside the doubles sidelines. Run-off: Appendix IV's recommended minimum for
    international play, 6.40 m behind each baseline and 3.66 m beside each sideline.

    Args:
        line_width_m: width of every line except the baseline, 0.025-0.05 m.
        baseline_width_m: width of the baselines, 0.025-0.10 m.
    """
    if not 0.025 <= line_width_m <= 0.05:
        raise ValueError(f"ITF lines are 0.025-0.05 m wide, got {line_width_m}")
    if not 0.025 <= baseline_width_m <= 0.10:
        raise ValueError(f"ITF baselines are 0.025-0.10 m wide, got {baseline_width_m}")
    sx, w, wb, mark = 6.40, line_width_m, baseline_width_m, 0.10
    lines = _itf_lines(service_line_m=sx, line_width_m=w, baseline_width_m=wb, mark_m=mark)
    return Court(
        length_m=23.77,
        doubles_width_m=10.97,
        singles_width_m=8.23,
        service_line_from_net_m=sx,
        line_width_m=w,
        baseline_width_m=wb,
        centre_mark_length_m=mark,
        net_height_centre_m=0.914,
        net_height_posts_m=1.07,
        post_outside_doubles_m=0.914,
        post_diameter_m=0.08,
        runoff_back_m=6.40,
        runoff_side_m=3.66,
        lines=lines,
    )


def _itf_lines(
    *, service_line_m: float, line_width_m: float, baseline_width_m: float, mark_m: float
) -> tuple[CourtLine, ...]:
    """The ITF doubles court's lines, each drawn inside the measurement it marks."""
    hx, hy_d, hy_s, sx = 23.77 / 2.0, 10.97 / 2.0, 8.23 / 2.0, service_line_m
    w, wb, mark = line_width_m, baseline_width_m, mark_m
    return (
        CourtLine(
            name="baseline_far", start_m=(hx - wb / 2, -hy_d), end_m=(hx - wb / 2, hy_d), width_m=wb
        ),
        CourtLine(
            name="baseline_near",
            start_m=(-hx + wb / 2, -hy_d),
            end_m=(-hx + wb / 2, hy_d),
            width_m=wb,
        ),
        CourtLine(
            name="doubles_left", start_m=(-hx, hy_d - w / 2), end_m=(hx, hy_d - w / 2), width_m=w
        ),
        CourtLine(
            name="doubles_right", start_m=(-hx, -hy_d + w / 2), end_m=(hx, -hy_d + w / 2), width_m=w
        ),
        CourtLine(
            name="singles_left", start_m=(-hx, hy_s - w / 2), end_m=(hx, hy_s - w / 2), width_m=w
        ),
        CourtLine(
            name="singles_right", start_m=(-hx, -hy_s + w / 2), end_m=(hx, -hy_s + w / 2), width_m=w
        ),
        CourtLine(
            name="service_far", start_m=(sx - w / 2, -hy_s), end_m=(sx - w / 2, hy_s), width_m=w
        ),
        CourtLine(
            name="service_near", start_m=(-sx + w / 2, -hy_s), end_m=(-sx + w / 2, hy_s), width_m=w
        ),
        CourtLine(name="centre_service", start_m=(-sx, 0.0), end_m=(sx, 0.0), width_m=w),
        CourtLine(
            name="centre_mark_far", start_m=(hx - wb, 0.0), end_m=(hx - wb - mark, 0.0), width_m=w
        ),
        CourtLine(
            name="centre_mark_near",
            start_m=(-hx + wb, 0.0),
            end_m=(-hx + wb + mark, 0.0),
            width_m=w,
        ),
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class Ball:
    """A tennis ball (ITF Rules of Tennis, Appendix I, type 2 'medium' ball)."""

    diameter_m: float
    mass_kg: float
    inertia_factor: float
    drop_height_m: float
    rebound_min_m: float
    rebound_max_m: float

    @property
    def radius_m(self) -> float:
        """Radius of the ball."""
        return self.diameter_m / 2.0

    @property
    def inertia_kgm2(self) -> float:
        """Moment of inertia about any diameter."""
        return self.inertia_factor * self.mass_kg * self.radius_m**2


def regulation_ball() -> Ball:
    """Build an ITF type 2 ball: 6.54-6.86 cm, 56.0-59.4 g, 135-147 cm rebound from 254 cm.

    The nominal values are the middle of the ITF ranges. The inertia factor (I = k m r^2) is
    that of a uniform shell with a 6 mm wall (rubber core plus felt), k = 0.4 (r_o^5 - r_i^5) /
    ((r_o^3 - r_i^3) r_o^2) = 0.56: between a thin shell's 2/3 and a solid sphere's 2/5.
    """
    return Ball(
        diameter_m=0.067,
        mass_kg=0.057,
        inertia_factor=0.56,
        drop_height_m=2.54,
        rebound_min_m=1.35,
        rebound_max_m=1.47,
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class Robot:
    """The Ballbot: a 1:10 RC sedan with a roller pickup and a pan/tilt stereo rig.

    All positions are in the robot frame: origin at the rear-axle centre on the ground, x
    forward, y left, z up.
    """

    length_m: float
    width_m: float
    mass_kg: float
    wheelbase_m: float
    track_m: float
    wheel_radius_m: float
    min_turning_radius_m: float
    rear_overhang_m: float
    roller_opening_m: float
    pickup_boxes_m: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...]
    tube_capacity: int
    intake_x_m: float
    roller_reach_m: float
    encoder_counts_per_m: float
    mount_position_m: tuple[float, float, float]
    stereo_baseline_m: float
    pan_range_rad: float
    tilt_range_rad: float
    image_width_px: int
    image_height_px: int
    diagonal_fov_rad: float
    max_camera_rate_hz: float

    @property
    def footprint_m(self) -> tuple[float, float, float]:
        """The planner's footprint (x_rear, x_front, half_width), robot frame.

        A rectangle from the deck's rear edge to the pickup's front, as wide as the body.
        """
        front = max(high[0] for _, high in self.pickup_boxes_m)
        return (-self.rear_overhang_m, front, self.width_m / 2.0)

    @property
    def max_steering_rad(self) -> float:
        """Bicycle-model steering angle at full lock, from the minimum turning radius."""
        return tm.arctan(self.wheelbase_m / self.min_turning_radius_m)

    @property
    def focal_length_px(self) -> float:
        """Pinhole focal length giving the diagonal field of view on the image."""
        half_diagonal_px = math.hypot(self.image_width_px, self.image_height_px) / 2.0
        return half_diagonal_px / tm.tan(self.diagonal_fov_rad / 2.0)

    def ackermann_wheel_angles_rad(self, steering_rad: np.ndarray | float) -> tuple:
        """Left and right front wheel angles for a bicycle-model steering angle.

        Ideal Ackermann geometry: both front wheels' axes meet the rear axle line at the
        turning centre, tan(delta_side) = L tan(delta) / (L -/+ (W/2) tan(delta)).
        Positive steering turns left (counter-clockwise).

        Returns:
            (left_rad, right_rad), each shaped like ``steering_rad``.
        """
        t = tm.tan(np.asarray(steering_rad, dtype=float))
        half_w, wheelbase = self.track_m / 2.0, self.wheelbase_m
        left = tm.arctan2(wheelbase * t, wheelbase - half_w * t)
        right = tm.arctan2(wheelbase * t, wheelbase + half_w * t)
        return left, right


def ballbot_robot() -> Robot:
    """Build the paper's robot (Wang, EECS-2012-157, §II), see models/car/README.md.

    From the paper: 4 kg, ~0.44 m long (the 0.175 m lattice is "approximately 40% of the
    robot's length", §V-A1), 0.7 m minimum turning radius, 24 cm roller opening, a 3-ball tube,
    204 counts/m encoder, PS Eye cameras 320x240 up to 100 fps, 16.2 cm stereo baseline,
    pan/tilt +/-90 degrees. The paper does not name the chassis: wheelbase, track and wheel
    size are those of a typical 1:10 touring sedan kit (e.g. Tamiya TT-01: 257 mm wheelbase).
    PS Eye diagonal field of view: 75 degrees at its wide ("blue dot") zoom setting.
    """
    return Robot(
        length_m=0.44,
        width_m=0.28,
        mass_kg=4.0,
        wheelbase_m=0.257,
        track_m=0.16,
        wheel_radius_m=0.0325,
        min_turning_radius_m=0.70,
        rear_overhang_m=0.06,  # the deck's rear edge behind the rear axle (models/car/car.xml)
        roller_opening_m=0.24,
        # Boxes (low and high corners) around the pickup's parts: the guides at the mouth, the
        # rollers under their hood, the tray and its guides behind them, the tube. What the
        # cameras see of the robot itself (models/car/car.xml); one box each, since the mask is
        # each box's projected hull.
        pickup_boxes_m=(
            ((0.385, -0.125, 0.0), (0.475, 0.125, 0.075)),
            ((0.285, -0.125, 0.0), (0.42, 0.125, 0.126)),
            ((0.22, -0.125, 0.0), (0.31, 0.125, 0.106)),
            ((0.16, -0.052, 0.0), (0.31, 0.052, 0.147)),
        ),
        tube_capacity=3,
        # Where a ball goto stops, the ball centred this far ahead of the rear axle: 9 cm past
        # the top roller's axis (x 0.386 m, radius 25 mm, 85 mm up; models/car/car.xml), which
        # first touches a ball centred at 0.414 m and has it once the centre passes 0.39 m. A
        # car that stops up to 11 cm short (its pose estimate's error, 4-6 cm, and its own)
        # still leaves the ball in the rollers' reach; the intake pulls it in from there.
        intake_x_m=0.30,
        roller_reach_m=0.414,  # a ball centred nearer than this touches the top roller
        encoder_counts_per_m=204.0,
        mount_position_m=(0.10, 0.0, 0.30),
        stereo_baseline_m=0.162,
        pan_range_rad=math.pi / 2.0,
        tilt_range_rad=math.pi / 2.0,
        image_width_px=320,
        image_height_px=240,
        diagonal_fov_rad=math.radians(75.0),
        max_camera_rate_hz=100.0,
    )
