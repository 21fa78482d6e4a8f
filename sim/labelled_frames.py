"""Labelled frames from the twin: stereo renders with their ground truth, for perception.

One scene is compiled per lighting preset with the distractors (trees, a bench, stones, two
players whose legs and white shoes the low cameras see) and two balls; each frame then moves the
car, the balls, the players and the stones, and renders. Ground truth: each ball's visible
pixel box (from a segmentation render, so occlusion by the pickup or a leg counts), its world
position and distance, and the court lines' visible segments within a range of the camera.
Deterministic by seed.

The truth is the simulator's own: camera poses are read from MuJoCo's kinematics and lines are
projected here with a plain pinhole (the renders have no lens distortion), never with the
stack's camera model, which the frames exist to test.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np

from ballbot.geometry import itf_doubles_court
from ballbot.hal.calibration import RigCalibration
from ballbot.scenario import Lighting, parse_scenario
from sim import names
from sim.calibration import camera_pose, rig_calibration
from sim.rendering import StereoRenderer
from sim.scene import compile_scene
from sim.sensors import ImageModel
from sim.world import World

COURT = itf_doubles_court()
STONES = 8


@dataclass(frozen=True, slots=True, kw_only=True)
class BallLabel:
    """A ball in a frame.

    Attributes:
        box_xywh: visible pixel box [x, y, w, h] in the image (zeros when not visible).
        centre_px: the centre's projection (u, v).
        world_m: centre in the court frame.
        distance_m: from the camera's optical centre to the ball's centre.
        visible_px: pixels of the ball in the image.
        expected_px: pixels an unoccluded ball would have there (pi r^2, r = f R / distance).
        main: the frame's subject (the far second ball is not).
    """

    box_xywh: tuple[int, int, int, int]
    centre_px: tuple[float, float]
    world_m: tuple[float, float, float]
    distance_m: float
    visible_px: int
    expected_px: float
    main: bool

    @property
    def occluded(self) -> bool:
        """Less than 40% of the ball shows (or none)."""
        return self.visible_px < 0.4 * self.expected_px


@dataclass(frozen=True, slots=True, kw_only=True)
class LineLabel:
    """The visible part of a court line within range, in pixels (at least 1 px thick).

    Attributes:
        name: which line (ballbot.geometry).
        segment_px: its centreline (u0, v0, u1, v1).
        half_width_px: half the painted stripe's width in the image, at its widest point.
    """

    name: str
    segment_px: tuple[float, float, float, float]
    half_width_px: float

    def found_in(self, segments: np.ndarray) -> bool:
        """Whether a detected segment (u0, v0, u1, v1) lies on the stripe, along it.

        Within 8 deg of its direction and 3 px of its edge, over at least 30% of its length.
        """
        g0, g1 = np.array(self.segment_px[:2]), np.array(self.segment_px[2:])
        length = float(np.linalg.norm(g1 - g0))
        d = (g1 - g0) / length
        n = np.array([-d[1], d[0]])
        for s in segments:
            diff = abs(math.atan2(s[3] - s[1], s[2] - s[0]) - math.atan2(d[1], d[0])) % math.pi
            if min(diff, math.pi - diff) > math.radians(8):
                continue
            if max(abs((s[:2] - g0) @ n), abs((s[2:] - g0) @ n)) > self.half_width_px + 3:
                continue
            t = sorted([(s[:2] - g0) @ d, (s[2:] - g0) @ d])
            if min(t[1], length) - max(t[0], 0.0) >= 0.3 * length:
                return True
        return False


@dataclass(frozen=True, slots=True, kw_only=True)
class LabelledFrame:
    """One stereo frame and its truth."""

    index: int
    lighting: Lighting
    left: np.ndarray
    right: np.ndarray
    balls_left: tuple[BallLabel, ...]
    balls_right: tuple[BallLabel, ...]
    lines_left: tuple[LineLabel, ...]
    pose: tuple[float, float, float]
    pan_rad: float
    tilt_rad: float
    calibration: RigCalibration
    T_court_from_left: np.ndarray  # (4, 4) optical frames in the court frame, from MuJoCo
    T_court_from_right: np.ndarray


class FrameGenerator:
    """Renders labelled frames in one lighting preset.

    Args:
        lighting: the preset.
        seed: seeds the scene layout and every frame's placement.
        distractors: trees, bench, stones and players in the scene and near the view.
        line_range_m: court-line truth is the part of each line this close to the camera.
        image_model: the camera's blur and noise (the PS Eye's by default).
    """

    def __init__(
        self,
        lighting: Lighting,
        seed: int = 0,
        *,
        distractors: bool = True,
        line_range_m: float = 3.0,
        image_model: ImageModel | None = None,
    ) -> None:
        self.lighting = lighting
        self.distractors = distractors
        self.line_range_m = line_range_m
        self._rng = np.random.default_rng(seed)
        scenario = parse_scenario(
            {
                "name": "labelled_frames",
                "duration_s": 1.0,
                "court": {
                    "lighting": lighting.value,
                    "distractors": ["trees", "bench", "stones"] if distractors else [],
                },
                "robot": {"start": [-8.0, 0.0, 0.0]},
                "balls": [{"position": [-6.0, 0.0]}, {"position": [-4.0, 0.0]}],
                "players": (
                    [{"path": [[0.0, 7.0], [0.1, 7.0]]}, {"path": [[1.0, 7.0], [1.1, 7.0]]}]
                    if distractors
                    else []
                ),
            },
            source="sim/labelled_frames.py",
        )
        self.world = World(compile_scene(scenario, self._rng), scenario)
        self.calibration = rig_calibration(self.world.model)
        self._renderer = StereoRenderer(self.world.model)
        self._image_model = image_model or ImageModel()
        self._image_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
        self._segmenter = mujoco.Renderer(self.world.model, height=240, width=320)
        self._segmenter.enable_segmentation_rendering()
        m = self.world.model
        self._ball_geoms = [m.geom(f"{names.ball_model(i)}/ball").id for i in range(2)]
        self._car_geoms = {g for g in range(m.ngeom) if m.geom(g).name.startswith("car/")}
        self._ground_geom = m.geom(names.GROUND_GEOM).id
        self._stones = [m.body(f"stones_{i}/").id for i in range(STONES)] if distractors else []
        self._index = 0

    def close(self) -> None:
        """Free the renderers."""
        self._renderer.close()
        self._segmenter.close()

    def frames(
        self, count: int, distances_m: tuple[float, float] = (0.5, 8.0)
    ) -> Iterator[LabelledFrame]:
        """``count`` frames with the main ball at distances drawn uniformly in the range."""
        for _ in range(count):
            yield self.frame(float(self._rng.uniform(*distances_m)))

    def frame(self, distance_m: float) -> LabelledFrame:
        """One frame with the main ball ``distance_m`` from the left camera."""
        rng, world = self._rng, self.world
        pose = self._place_robot(rng)
        tilt = math.radians(rng.uniform(9.0, 15.0))
        world.place_mount(0.0, tilt)
        camera = camera_pose(world.model, world.data, names.CAMERA_LEFT)
        self._place_ball(0, camera, distance_m, bearing_deg=rng.uniform(-24.0, 24.0))
        self._place_ball(1, camera, rng.uniform(9.0, 14.0), bearing_deg=rng.uniform(-28.0, 28.0))
        if self.distractors:
            self._place_distractors(camera, rng)
        frame = self._render(pose, tilt, self._index)
        self._index += 1
        return frame

    def _render(self, pose: tuple[float, float, float], tilt: float, index: int) -> LabelledFrame:
        """Expose the current scene and label it."""
        model, data = self.world.model, self.world.data
        left_cam = camera_pose(model, data, names.CAMERA_LEFT)
        right_cam = camera_pose(model, data, names.CAMERA_RIGHT)
        left, right = (
            self._image_model.apply(image, self._image_rng)
            for image in self._renderer.render_pair(data)
        )
        return LabelledFrame(
            index=index,
            lighting=self.lighting,
            left=left,
            right=right,
            balls_left=self._ball_labels(
                names.CAMERA_LEFT, left_cam, self.calibration.left.camera_matrix
            ),
            balls_right=self._ball_labels(
                names.CAMERA_RIGHT, right_cam, self.calibration.right.camera_matrix
            ),
            lines_left=self._line_labels(left_cam),
            pose=pose,
            pan_rad=0.0,
            tilt_rad=tilt,
            calibration=self.calibration,
            T_court_from_left=left_cam,
            T_court_from_right=right_cam,
        )

    def sequence(self, distance_m: float, count: int) -> Iterator[LabelledFrame]:
        """``count`` consecutive frames of one placement, the players walking past.

        The robot and the balls keep still; each frame is a new exposure (new sensor noise)
        and the players have moved on 7 cm (a walk at 1 m/s, 15 frames a second).
        """
        first = self.frame(distance_m)
        yield first
        headings = self._rng.uniform(-math.pi, math.pi, size=2)
        for _ in range(1, count):
            for index in range(2 if self.distractors else 0):
                x, y, _ = self.world.player_position_m(index)
                step = 0.067 * np.array([math.cos(headings[index]), math.sin(headings[index])])
                self.world.place_player(index, (x + step[0], y + step[1], headings[index]))
            mujoco.mj_forward(self.world.model, self.world.data)
            yield self._render(first.pose, first.tilt_rad, first.index)

    # --- placement --------------------------------------------------------------------------

    def _place_robot(self, rng: np.random.Generator) -> tuple[float, float, float]:
        half_x, half_y = COURT.half_length_m - 0.5, COURT.doubles_width_m / 2 + 0.5
        while True:
            x, y = rng.uniform(-half_x, half_x), rng.uniform(-half_y, half_y)
            heading = rng.uniform(-math.pi, math.pi)
            # Keep clear of the net, which would hide everything.
            if abs(x) > 1.0 and self._clear(x, heading):
                break
        pose = (float(x), float(y), float(heading))
        self.world.place_car(pose)
        return pose

    @staticmethod
    def _clear(x_m: float, heading: float) -> bool:
        """The view ahead for 8.5 m does not cross the net."""
        ahead = x_m + 8.5 * math.cos(heading)
        return np.sign(ahead) == np.sign(x_m)

    def _ground_point(
        self, camera: np.ndarray, distance_m: float, bearing_deg: float, height_m: float
    ) -> np.ndarray:
        """A point ``distance_m`` from the camera centre at a bearing from its heading."""
        origin = camera[:3, 3]
        forward = camera[:3, 2].copy()
        forward[2] = 0.0
        forward /= np.linalg.norm(forward)
        b = math.radians(bearing_deg)
        direction = np.array(
            [
                forward[0] * math.cos(b) - forward[1] * math.sin(b),
                forward[0] * math.sin(b) + forward[1] * math.cos(b),
                0.0,
            ]
        )
        horizontal = math.sqrt(max(distance_m**2 - (origin[2] - height_m) ** 2, 0.01))
        point = origin + horizontal * direction
        point[2] = height_m
        return point

    def _place_ball(
        self, index: int, camera: np.ndarray, distance_m: float, bearing_deg: float
    ) -> None:
        point = self._ground_point(camera, distance_m, bearing_deg, self.world.ball_radius_m)
        half_x, half_y = COURT.area_half_extent_m
        point[0] = np.clip(point[0], -half_x + 0.1, half_x - 0.1)
        point[1] = np.clip(point[1], -half_y + 0.1, half_y - 0.1)
        self.world.place_ball(index, tuple(point))

    def _place_distractors(self, camera: np.ndarray, rng: np.random.Generator) -> None:
        m = self.world.model
        for body in self._stones:
            spot = self._ground_point(camera, rng.uniform(1.0, 7.0), rng.uniform(-30, 30), 0.0)
            m.body_pos[body] = (spot[0], spot[1], 0.0)
        for index in range(2):
            spot = self._ground_point(camera, rng.uniform(1.5, 7.0), rng.uniform(-35, 35), 0.0)
            self.world.place_player(index, (spot[0], spot[1], rng.uniform(-math.pi, math.pi)))
        mujoco.mj_forward(m, self.world.data)

    # --- truth --------------------------------------------------------------------------------

    def _segmentation(self, camera: str) -> np.ndarray:
        self._segmenter.update_scene(self.world.data, camera=camera)
        return self._segmenter.render()[:, :, 0].copy()

    def _ball_labels(
        self, camera_name: str, camera: np.ndarray, k: np.ndarray
    ) -> tuple[BallLabel, ...]:
        seg = self._segmentation(camera_name)
        labels = []
        for index, geom in enumerate(self._ball_geoms):
            centre = self.world.ball_positions_m()[index]
            distance = float(np.linalg.norm(centre - camera[:3, 3]))
            rows, cols = np.nonzero(seg == geom)
            box = (
                (int(cols.min()), int(rows.min()), int(np.ptp(cols) + 1), int(np.ptp(rows) + 1))
                if rows.size
                else (0, 0, 0, 0)
            )
            r = k[0, 0] * self.world.ball_radius_m / distance
            u, v = _pinhole(centre[None], camera, k)[0]
            labels.append(
                BallLabel(
                    box_xywh=box,
                    centre_px=(float(u), float(v)),
                    world_m=tuple(float(c) for c in centre),
                    distance_m=distance,
                    visible_px=int(rows.size),
                    expected_px=math.pi * r * r,
                    main=index == 0,
                )
            )
        return tuple(labels)

    def _line_labels(self, camera: np.ndarray) -> tuple[LineLabel, ...]:
        seg = self._segmentation(names.CAMERA_LEFT)
        ground = seg == self._ground_geom
        intrinsics = self.calibration.left
        k, width, height = intrinsics.camera_matrix, intrinsics.width_px, intrinsics.height_px
        origin = camera[:3, 3]
        labels = []
        for line in COURT.lines:
            clipped = _clip_to_disc(
                np.array(line.start_m), np.array(line.end_m), origin[:2], self.line_range_m
            )
            if clipped is None:
                continue
            start, end = (np.array([*point, 0.0]) for point in clipped)
            span = _clip_to_frustum(start, end, camera, k, width, height)
            if span is None:
                continue
            # The visible part's two ends and middle on the court, and in the image.
            ground_points = start + np.array(span)[:, None] * (end - start)
            pixels = _pinhole(ground_points, camera, k)
            (u0, v0), _, (u1, v1) = pixels
            samples = np.linspace(0.0, 1.0, 24)
            us = np.clip(np.round(u0 + samples * (u1 - u0)).astype(int), 0, width - 1)
            vs = np.clip(np.round(v0 + samples * (v1 - v0)).astype(int), 0, height - 1)
            widths = _half_widths_px(line, ground_points, camera, k)
            # Visible: long enough, on open court, and at least a pixel thick in its middle.
            if (
                math.hypot(u1 - u0, v1 - v0) >= 20.0
                and ground[vs, us].mean() >= 0.6
                and widths[1] >= 0.5
            ):
                labels.append(
                    LineLabel(
                        name=line.name,
                        segment_px=(float(u0), float(v0), float(u1), float(v1)),
                        half_width_px=float(widths.max()),
                    )
                )
        return tuple(labels)


def _pinhole(points_court: np.ndarray, camera: np.ndarray, k: np.ndarray) -> np.ndarray:
    """(N, 2) pixels of court points in front of a distortion-free camera."""
    optical = (points_court - camera[:3, 3]) @ camera[:3, :3]
    return optical[:, :2] / optical[:, 2:3] * np.diag(k)[:2] + k[:2, 2]


def _clip_to_frustum(
    a: np.ndarray,
    b: np.ndarray,
    camera: np.ndarray,
    k: np.ndarray,
    width: int,
    height: int,
    near_m: float = 0.05,
) -> tuple[float, float, float] | None:
    """(t0, t_mid, t1) of the part of court segment a-b that the camera sees, or None.

    In the optical frame the view is five half-spaces linear in the point: z >= near, and
    0 <= fx x / z + cx <= W - 1 and the same for v, multiplied through by z. Each bounds t
    along the segment (Liang-Barsky).
    """
    pa, pb = ((p - camera[:3, 3]) @ camera[:3, :3] for p in (a, b))
    fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
    planes = np.array(  # rows n: n . p >= 0 (plus the near plane below)
        [
            [fx, 0.0, cx],
            [-fx, 0.0, width - 1 - cx],
            [0.0, fy, cy],
            [0.0, -fy, height - 1 - cy],
        ]
    )
    start, rate = planes @ pa, planes @ (pb - pa)
    start = np.append(start, pa[2] - near_m)
    rate = np.append(rate, pb[2] - pa[2])
    t0, t1 = 0.0, 1.0
    for s0, r in zip(start, rate, strict=True):
        if r == 0.0:
            if s0 < 0.0:
                return None
        elif r > 0.0:
            t0 = max(t0, -s0 / r)
        else:
            t1 = min(t1, -s0 / r)
    if t0 >= t1:
        return None
    return t0, (t0 + t1) / 2, t1


def _half_widths_px(
    line, ground_points: np.ndarray, camera: np.ndarray, k: np.ndarray
) -> np.ndarray:
    """Half the stripe's image width at three points along it (3,)."""
    along = np.array(line.end_m) - np.array(line.start_m)
    normal = np.array([-along[1], along[0], 0.0]) / np.linalg.norm(along)
    sides = _pinhole(
        np.vstack(
            [ground_points + normal * line.width_m / 2, ground_points - normal * line.width_m / 2]
        ),
        camera,
        k,
    )
    return np.linalg.norm(sides[:3] - sides[3:], axis=1) / 2


def _clip_to_disc(
    a: np.ndarray, b: np.ndarray, centre: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """The part of segment a-b inside the disc, or None."""
    d = b - a
    f = a - centre
    qa, qb, qc = d @ d, 2 * f @ d, f @ f - radius**2
    disc = qb * qb - 4 * qa * qc
    if disc <= 0:
        return None
    root = math.sqrt(disc)
    t0, t1 = max(0.0, (-qb - root) / (2 * qa)), min(1.0, (-qb + root) / (2 * qa))
    if t0 >= t1:
        return None
    return a + t0 * d, a + t1 * d
