"""The obstacle benchmark's twin: one scene per lighting, placements on the court, the truth.

Each scene has the distractors (six trees past the fences, the bench beside a net post, eight
stones moved off the lines into the run-off) and two players, one in white and one in the dark
kit; a player not in the picture stands far past the fence. The cameras' images go through
``sim.sensors.ImageModel`` (lens blur, sensor noise), as the robot's do. The truth is the left
camera's metric z-depth (``mujoco.Renderer`` with depth rendering) and the bench's place.

How the robot and the player are put down is ``PLACEMENT`` (it goes into the JSON).
"""

from __future__ import annotations

import math
import tomllib

import mujoco
import numpy as np

from ballbot.geometry import itf_doubles_court
from ballbot.hal.rig_frames import Side, T_court_from_camera
from ballbot.mission.obstacle_watch import KNOWN_M
from ballbot.perception.obstacles import Detection, Obstacle, ObstacleDetector
from ballbot.planning.costmap import CostMap
from ballbot.scenario import Distractor, Lighting, parse_scenario
from sim import names
from sim.calibration import rig_calibration
from sim.rendering import StereoRenderer
from sim.scene import compile_scene, distractor_model
from sim.sensors import ImageModel
from sim.world import World

COURT = itf_doubles_court()
FENCE_X_M, FENCE_Y_M = COURT.area_half_extent_m
LINES_X_M, LINES_Y_M = COURT.half_length_m, COURT.doubles_width_m / 2
ROBOT_FENCE_M = 1.0  # the robot's rear axle stays this far inside the fence ...
ROBOT_NET_M = 1.0  # ... and from the net's plane
PLAYER_FENCE_M = 0.5  # a player stands this far inside the fence ...
PLAYER_NET_M = 1.5  # ... and from the net and its posts ...
BENCH_CLEAR_M = 1.5  # ... and from the bench (the robot keeps 1.2 m)
BENCH_HALF_LENGTH_M = 0.9  # models/distractors/bench.xml: the seat's half length
FAR_DEPTH_M = 90.0  # nearer than the depth's far plane (100 m): something, not the sky
PARKED_M = ((40.0, 40.0), (40.0, 45.0))  # where a player out of the picture stands
ALONG_ACROSS_JITTER_RAD = math.radians(15.0)
PLACEMENT = (
    "Recall renders: for each (range, bearing, kit, lighting, place) the robot's pose is drawn "
    f"uniformly on the half of the sample (halves alternate; at least {ROBOT_FENCE_M} m inside "
    f"the fence and {ROBOT_NET_M} m from the net, 1.2 m from the bench), facing along the court "
    "(0 or 180 deg) or across it (+-90 deg) by turns, +-15 deg; the player stands at the range "
    "(horizontal, from the left camera to the player's vertical axis) and bearing (from the left "
    "camera's optical axis) with a uniform heading, and the draw is repeated until the player "
    f"stands {PLAYER_FENCE_M} m inside the fence, {PLAYER_NET_M} m from the net's plane, "
    f"{BENCH_CLEAR_M} m from the bench and on the robot's side of the net (the detector leaves "
    "out by design what stands behind the map's net). Drives: a start uniform on the drive's "
    "half, a uniform heading and a curvature of 0, +-0.15 or +-0.3 /m, redrawn until every pose "
    "stays as far inside the fence, from the net and from the bench as the robot's above."
)
SCENE = """
name = "obstacles_{lighting}"
seed = 1
duration_s = 1.0
[court]
lighting = "{lighting}"
distractors = ["trees", "bench", "stones"]
[robot]
start = [-9.0, -3.0, 0.0]
[[players]]
kit = "white"
path = [[-17.0, -8.5], [-17.0, -8.4]]  # inside the fence, as the loader wants
speed_mps = 1.0
start_s = 1000.0
[[players]]
kit = "dark"
path = [[-17.0, 8.4], [-17.0, 8.5]]
speed_mps = 1.0
start_s = 1000.0
"""


class Twin:
    """One lighting preset's scene, its renderers, the robot's detector and map.

    Args:
        lighting: the preset.
        seed: draws the distractors' layout and the sensor noise.
    """

    def __init__(self, lighting: Lighting, seed: int) -> None:
        text = SCENE.format(lighting=lighting.value)
        scenario = parse_scenario(tomllib.loads(text), source=f"<obstacles {lighting.value}>")
        scene = compile_scene(scenario, np.random.default_rng([seed, 1]))
        self.lighting = lighting
        self.world = World(scene, scenario)
        model = self.world.model
        self.renderer = StereoRenderer(model)
        self.depth_renderer = mujoco.Renderer(model, height=240, width=320)
        self.depth_renderer.enable_depth_rendering()
        self.rig = rig_calibration(model)
        self.pan_rad, self.tilt_rad = self.world.mount_angles_rad()
        self.detector = ObstacleDetector(self.rig)
        if not np.allclose(self.detector.rectified.R_rect_from_left, np.eye(3)):
            raise RuntimeError("the truth needs the twin's ideal rig: rectification is identity")
        self.costmap = CostMap(COURT)
        self.image_model = ImageModel()
        self.noise = np.random.default_rng([seed, 2])
        self._stones_off_the_lines(np.random.default_rng([seed, 3]))
        self.bench_m = self._bench()

    def known(self, xy_m: np.ndarray) -> np.ndarray:
        """What the robot's map holds for good, as ``ObstacleWatch.known`` says."""
        return self.costmap.static_distance_at(xy_m) < KNOWN_M

    def _bench(self) -> np.ndarray:
        """(2, 2) the ends of the bench's seat on the court."""
        data, body = (
            self.world.data,
            self.world.model.body(distractor_model(Distractor.BENCH, 0) + "/"),
        )
        centre, along = data.xpos[body.id][:2], data.xmat[body.id].reshape(3, 3)[:2, 0]
        return np.array(
            [centre - BENCH_HALF_LENGTH_M * along, centre + BENCH_HALF_LENGTH_M * along]
        )

    def _stones_off_the_lines(self, rng: np.random.Generator) -> None:
        """Every stone put down in the run-off, off the court's lines by 0.3 m."""
        for index in range(len(self.world.stone_positions_m())):
            while True:
                xy = rng.uniform(
                    (-FENCE_X_M + 0.5, -FENCE_Y_M + 0.5), (FENCE_X_M - 0.5, FENCE_Y_M - 0.5)
                )
                off = abs(xy[0]) > LINES_X_M + 0.3 or abs(xy[1]) > LINES_Y_M + 0.3
                if off and bench_distance_m(self._bench(), xy) > 1.0:
                    break
            self.world.place_stone(index, (float(xy[0]), float(xy[1])))

    def stage(
        self, pose: np.ndarray, player: tuple[int, float, float, float] | None = None
    ) -> None:
        """The car at ``pose``; ``player`` (index, x_m, y_m, heading_rad) standing, or nobody."""
        for index, xy in enumerate(PARKED_M):
            self.world.place_player(index, (*xy, 0.0))
        if player is not None:
            self.world.place_player(player[0], player[1:])
        self.world.place_car(tuple(float(v) for v in pose))  # and mj_forward

    def pair(self) -> tuple[np.ndarray, np.ndarray]:
        """The stereo pair the robot's cameras record now."""
        return tuple(
            self.image_model.apply(i, self.noise)
            for i in self.renderer.render_pair(self.world.data)
        )

    def depth_m(self) -> np.ndarray:
        """(240, 320) float32 the left camera's z-depth now (metres along its optical axis)."""
        self.depth_renderer.update_scene(self.world.data, camera=names.CAMERA_LEFT)
        return self.depth_renderer.render().copy()

    def camera(self, pose: np.ndarray) -> tuple[np.ndarray, float]:
        """The left camera's place (2,) on the court and its optical axis' heading there."""
        t = T_court_from_camera(pose, self.rig, self.pan_rad, self.tilt_rad, Side.LEFT)
        return t[:2, 3].copy(), math.atan2(t[1, 2], t[0, 2])

    def detect(
        self, left: np.ndarray, right: np.ndarray, pose: np.ndarray, detector=None
    ) -> Detection:
        """The robot's detection: through the true pose, the map's things left out."""
        detector = detector or self.detector
        return detector.detect(
            left, right, self.pan_rad, self.tilt_rad, pose_court=pose, known=self.known
        )

    def close(self) -> None:
        """Free the GL contexts."""
        self.renderer.close()
        self.depth_renderer.close()


def bench_distance_m(bench_m: np.ndarray, xy_m: np.ndarray) -> float:
    """Distance from a point to the bench's seat (a segment on the court)."""
    a, b = bench_m
    along = b - a
    s = np.clip(np.dot(np.asarray(xy_m) - a, along) / np.dot(along, along), 0.0, 1.0)
    return float(np.hypot(*(np.asarray(xy_m) - (a + s * along))))


def on_half(rng: np.random.Generator, half: float) -> np.ndarray:
    """A point drawn uniformly inside the fence on one half (-1: x < 0, 1: x > 0)."""
    return np.array([half * rng.uniform(0.0, FENCE_X_M), rng.uniform(-FENCE_Y_M, FENCE_Y_M)])


def robot_fits(twin: Twin, xy_m: np.ndarray, half: float) -> bool:
    """Whether the rear axle may stand here, on this half (-1 or 1) of the court."""
    x, y = xy_m
    inside = abs(x) <= FENCE_X_M - ROBOT_FENCE_M and abs(y) <= FENCE_Y_M - ROBOT_FENCE_M
    return inside and half * x >= ROBOT_NET_M and bench_distance_m(twin.bench_m, xy_m) >= 1.2


def player_fits(twin: Twin, xy_m: np.ndarray, camera_m: np.ndarray) -> bool:
    """Whether a player may stand here, seen from a camera there (see ``PLACEMENT``)."""
    x, y = xy_m
    inside = abs(x) <= FENCE_X_M - PLAYER_FENCE_M and abs(y) <= FENCE_Y_M - PLAYER_FENCE_M
    same_side = x * camera_m[0] > 0.0
    clear = abs(x) >= PLAYER_NET_M and bench_distance_m(twin.bench_m, xy_m) >= BENCH_CLEAR_M
    return inside and same_side and clear


def player_spot(
    twin: Twin, rng: np.random.Generator, range_m: float, bearing_rad: float, index: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """(robot pose, player's place, redraws) for one recall render (see ``PLACEMENT``).

    ``index`` picks the half (even: the near one, x < 0) and the facing (along, across).
    """
    half = -1.0 if index % 2 == 0 else 1.0
    across = (index // 2) % 2 == 1
    for redraws in range(10_000):
        xy = on_half(rng, half)
        facing = rng.choice([-0.5, 0.5]) * math.pi if across else rng.choice([0.0, math.pi])
        pose = np.array([*xy, facing + rng.uniform(-1, 1) * ALONG_ACROSS_JITTER_RAD])
        if not robot_fits(twin, xy, half):
            continue
        camera, heading = twin.camera(pose)
        player = camera + range_m * np.array(
            [math.cos(heading + bearing_rad), math.sin(heading + bearing_rad)]
        )
        if player_fits(twin, player, camera):
            return pose, player, redraws
    raise RuntimeError(f"no place for a player at {range_m} m, {math.degrees(bearing_rad)} deg")


def drive_poses(
    twin: Twin,
    rng: np.random.Generator,
    half: float,
    duration_s: float,
    rate_hz: float,
    speed_mps: float,
) -> tuple[np.ndarray, float, int]:
    """(K, 3) the poses of one drive at the camera rate, its curvature, and redraws."""
    s = speed_mps * np.arange(0.0, duration_s, 1.0 / rate_hz)
    for redraws in range(10_000):
        x0, y0 = on_half(rng, half)
        h0, kappa = rng.uniform(-math.pi, math.pi), float(rng.choice([0.0, 0.15, -0.15, 0.3, -0.3]))
        h = h0 + kappa * s
        if kappa == 0.0:
            x, y = x0 + s * math.cos(h0), y0 + s * math.sin(h0)
        else:
            x = x0 + (np.sin(h) - math.sin(h0)) / kappa
            y = y0 - (np.cos(h) - math.cos(h0)) / kappa
        poses = np.column_stack([x, y, h])
        if all(robot_fits(twin, p[:2], half) for p in poses):
            return poses, kappa, redraws
    raise RuntimeError("no drive fits the court")


def blob_pixels(detection: Detection, obstacle: Obstacle) -> tuple[np.ndarray, np.ndarray]:
    """(rows, columns) of the obstacle pixels that make up about this blob.

    The detector keeps no label per pixel: these are the frame's obstacle pixels in the blob's
    columns whose disparity lies within max(1 px, 15%) of the blob's median.
    """
    u0, u1 = obstacle.columns
    d = detection.disparity
    near = np.abs(d - obstacle.disparity_px) <= max(1.0, 0.15 * obstacle.disparity_px)
    mask = detection.obstacle_mask & near
    mask[:, :u0] = False
    mask[:, u1 + 1 :] = False
    return np.nonzero(mask)


def true_range_m(
    twin: Twin,
    detector: ObstacleDetector,
    detection: Detection,
    obstacle: Obstacle,
    depth: np.ndarray,
) -> float:
    """The blob's range as the detector computes it, with the twin's depth for the disparity.

    The blob's pixels back-projected at their true z-depth (the rig rectifies to itself, so the
    rendered depth is the rectified camera's), into the robot frame; the median point on the
    ground; its horizontal distance from the left camera: ``Obstacle.range_m``'s computation.
    """
    v, u = blob_pixels(detection, obstacle)
    if not len(u):
        return math.nan
    t_robot = detector.T_robot_from_rect(twin.pan_rad, twin.tilt_rad)
    rays = detector.rectified.rays(u, v) * depth[v, u].astype(float)[:, None]
    points = rays @ t_robot[:3, :3].T + t_robot[:3, 3]
    centre = np.median(points[:, :2], axis=0)
    return float(np.hypot(*(centre - t_robot[:2, 3])))


def disparity_errors_px(
    detector: ObstacleDetector, disparity: np.ndarray, depth: np.ndarray
) -> np.ndarray:
    """The signed error d - f b / z where SGBM found a disparity and could find the true one.

    Pixels nearer than the search range reaches (the robot's own pickup, the ground at its
    wheels: f b / z >= num_disparities) and the sky (the depth's far plane) are left out.
    """
    true = detector.rectified.disparity_px(depth.astype(float))
    reach = detector.params.matcher.num_disparities - 1
    valid = (disparity > 0.0) & (depth < FAR_DEPTH_M) & (true < reach)
    return disparity[valid] - true[valid]
