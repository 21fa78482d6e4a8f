"""Labelled frames from the twin: stereo renders with their ground truth, for perception.

One scene is compiled per lighting preset with the distractors (trees, a bench, stones, two
players whose legs and white shoes the low cameras see) and two balls; each frame then moves the
car, the balls, the players and the stones, and renders. Ground truth: each ball's visible
pixel box (from a segmentation render, so occlusion by the pickup or a leg counts), its world
position and distance, and the court lines' visible segments within a range of the camera.
Deterministic by seed.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np

from ballbot.geometry import itf_doubles_court
from ballbot.hal.calibration import RigCalibration
from ballbot.perception.camera import (
    Side,
    T_court_from_camera,
    backproject_to_plane,
    project_points,
    project_segments,
)
from ballbot.scenario import Lighting, parse_scenario
from sim import names
from sim.calibration import rig_calibration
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

    def T_court_from(self, side: Side) -> np.ndarray:  # noqa: N802
        """The camera's optical frame in the court frame."""
        return T_court_from_camera(
            np.array(self.pose), self.calibration, self.pan_rad, self.tilt_rad, side
        )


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
        camera = T_court_from_camera(np.array(pose), self.calibration, 0.0, tilt, Side.LEFT)
        self._place_ball(0, camera, distance_m, bearing_deg=rng.uniform(-24.0, 24.0))
        self._place_ball(1, camera, rng.uniform(9.0, 14.0), bearing_deg=rng.uniform(-28.0, 28.0))
        if self.distractors:
            self._place_distractors(camera, rng)
        left, right = (
            self._image_model.apply(image, self._image_rng)
            for image in self._renderer.render_pair(world.data)
        )
        labels = {side: self._ball_labels(side, pose, tilt) for side in Side}
        frame = LabelledFrame(
            index=self._index,
            lighting=self.lighting,
            left=left,
            right=right,
            balls_left=labels[Side.LEFT],
            balls_right=labels[Side.RIGHT],
            lines_left=self._line_labels(camera),
            pose=pose,
            pan_rad=0.0,
            tilt_rad=tilt,
            calibration=self.calibration,
        )
        self._index += 1
        return frame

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

    def _segmentation(self, side: Side) -> np.ndarray:
        camera = names.CAMERA_LEFT if side is Side.LEFT else names.CAMERA_RIGHT
        self._segmenter.update_scene(self.world.data, camera=camera)
        return self._segmenter.render()[:, :, 0].copy()

    def _ball_labels(self, side: Side, pose: tuple, tilt: float) -> tuple[BallLabel, ...]:
        seg = self._segmentation(side)
        camera = T_court_from_camera(np.array(pose), self.calibration, 0.0, tilt, side)
        intrinsics = self.calibration.left if side is Side.LEFT else self.calibration.right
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
            r = intrinsics.fx_px * self.world.ball_radius_m / distance
            points_cam = (centre - camera[:3, 3]) @ camera[:3, :3]
            k = intrinsics.camera_matrix
            u = k[0, 0] * points_cam[0] / points_cam[2] + k[0, 2]
            v = k[1, 1] * points_cam[1] / points_cam[2] + k[1, 2]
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
        seg = self._segmentation(Side.LEFT)
        ground = seg == self._ground_geom
        origin = camera[:3, 3]
        labels = []
        for line in COURT.lines:
            clipped = _clip_to_disc(
                np.array(line.start_m), np.array(line.end_m), origin[:2], self.line_range_m
            )
            if clipped is None:
                continue
            ends = np.array([[*clipped[0], 0.0], [*clipped[1], 0.0]])
            pixels, visible = project_segments(ends[None], camera, self.calibration.left)
            if not visible[0]:
                continue
            (u0, v0), (u1, v1) = pixels[0]
            samples = np.linspace(0.0, 1.0, 24)
            us = np.clip(np.round(u0 + samples * (u1 - u0)).astype(int), 0, 319)
            vs = np.clip(np.round(v0 + samples * (v1 - v0)).astype(int), 0, 239)
            widths = self._half_widths_px(line, pixels[0], camera)
            # Visible: long enough, on open court, and at least a pixel thick in its middle.
            if (
                math.hypot(u1 - u0, v1 - v0) >= 20.0
                and ground[vs, us].mean() >= 0.6
                and widths[1] >= 0.5
            ):
                labels.append(
                    LineLabel(
                        name=line.name,
                        segment_px=(u0, v0, u1, v1),
                        half_width_px=float(widths.max()),
                    )
                )
        return tuple(labels)

    def _half_widths_px(self, line, segment_px: np.ndarray, camera: np.ndarray) -> np.ndarray:
        """Half the stripe's image width at the visible segment's two ends and middle."""
        (u0, v0), (u1, v1) = segment_px
        pixels = np.array([[u0, v0], [(u0 + u1) / 2, (v0 + v1) / 2], [u1, v1]])
        ground, hit = backproject_to_plane(pixels, camera, self.calibration.left)
        along = np.array(line.end_m) - np.array(line.start_m)
        normal = np.array([-along[1], along[0], 0.0]) / np.linalg.norm(along)
        offsets = np.vstack(
            [ground + normal * line.width_m / 2, ground - normal * line.width_m / 2]
        )
        projected, _ = project_points(offsets, camera, self.calibration.left)
        widths = np.linalg.norm(projected[:3] - projected[3:], axis=1) / 2
        return np.where(hit, widths, 0.0)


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
