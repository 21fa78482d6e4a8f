"""Obstacles in the twin's renders, against MuJoCo's depth, the mount and the players' places.

Disparity and range against the depth image, the ground's fit against the mount's angles, no
blob on an empty court, and players found where they stand. One world serves every test: a
court with trees, a bench and stones, and two players (one in the white kit, one in the dark)
who stand 3 m behind the car, out of its view, until a test places one. Each pair is rendered,
then blurred and given sensor noise (``ImageModel``) from a generator seeded by the test's
case, so no result depends on the order the tests run in.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from ballbot.hal.rig_frames import Side, T_court_from_camera, T_court_from_robot
from ballbot.mission.obstacle_watch import seen_low, view_top_m
from ballbot.perception.obstacles import Detection, ObstacleDetector
from ballbot.perception.self_mask import self_mask
from ballbot.planning.costmap import CostMap
from sim import names
from sim.calibration import rig_calibration
from sim.rendering import StereoRenderer
from sim.scene import compile_scene
from sim.sensors import ImageModel
from sim.world import World
from tests.conftest import scenario_from

pytestmark = [pytest.mark.sim, pytest.mark.render]

START = (-9.0, -3.0, 0.0)  # facing the net 9 m away: open court out to the detector's 6.5 m
DEFAULT_TILT_RAD = math.radians(12.0)
WHITE, DARK = 0, 1  # the players' indices
BENCH_REACH_M = 1.2  # the bench is 1.8 m long and 0.4 m deep: a blob this near is the bench


@dataclass
class Twin:
    """The world, its renderers and the detector that looks at its renders."""

    world: World
    renderer: StereoRenderer
    depth: mujoco.Renderer
    detector: ObstacleDetector
    costmap: CostMap

    def known(self, xy_m: np.ndarray) -> np.ndarray:
        """What the robot's map holds for good: the filter the robot passes to ``detect``."""
        return self.costmap.static_distance_at(xy_m) < 0.3

    def pose(
        self, car=START, tilt_rad: float = DEFAULT_TILT_RAD, player=None, pan_rad: float = 0.0
    ) -> None:
        """Put the car and the mount there, and one player (index, (x, y, yaw)) if given."""
        world = self.world
        world.place_car(car)
        world.place_mount(pan_rad, tilt_rad)
        x, y, heading = car
        for index in (WHITE, DARK):
            world.place_player(index, (x - 3.0 * math.cos(heading), y - 3.0 * math.sin(heading), 0))
        if player is not None:
            world.place_player(*player)
        mujoco.mj_forward(world.model, world.data)

    def detect(self, case: str) -> Detection:
        """The detector's view of a noisy render of the world as it stands."""
        rng = np.random.default_rng(zlib.crc32(case.encode()))
        left, right = (
            ImageModel().apply(i, rng) for i in self.renderer.render_pair(self.world.data)
        )
        pan, tilt = self.world.mount_angles_rad()
        return self.detector.detect(
            left, right, pan, tilt, pose_court=self.world.car_pose(), known=self.known
        )

    def depth_m(self) -> np.ndarray:
        """(H, W) MuJoCo's depth along the left camera's optical axis (z-depth)."""
        camera = self.world.model.camera(names.CAMERA_LEFT).id
        self.depth.update_scene(self.world.data, camera=camera)
        return self.depth.render().astype(float)

    def camera_court_m(self) -> np.ndarray:
        """(2,) where the left camera stands on the court."""
        pan, tilt = self.world.mount_angles_rad()
        camera = self.detector.T_robot_from_rect(pan, tilt)[:, 3]
        return (T_court_from_robot(self.world.car_pose()) @ camera)[:2]


@pytest.fixture(scope="module")
def twin():
    scenario = scenario_from(
        {
            "court": {"distractors": ["trees", "bench", "stones"]},
            "robot": {"start": [START[0], START[1], 0.0]},
            "players": [
                {"path": [[-12.0, -3.0], [-12.0, -2.9]], "start_s": 1000.0},
                {"path": [[-12.0, 3.0], [-12.0, 3.1]], "start_s": 1000.0, "kit": "dark"},
            ],
        }
    )
    world = World(compile_scene(scenario, np.random.default_rng(0)), scenario)
    renderer = StereoRenderer(world.model)
    depth = mujoco.Renderer(world.model, height=240, width=320)
    depth.enable_depth_rendering()
    made = Twin(world, renderer, depth, ObstacleDetector(rig_calibration(world.model)), CostMap())
    yield made
    depth.close()
    renderer.close()


def own_pixels(detection: Detection, obstacle) -> np.ndarray:
    """(H, W) the obstacle pixels of one blob: its columns, within 2 px of its disparity."""
    mask = detection.obstacle_mask.copy()
    u0, u1 = obstacle.columns
    mask[:, :u0] = False
    mask[:, u1 + 1 :] = False
    return mask & (np.abs(detection.disparity - obstacle.disparity_px) <= 2.0)


def test_a_players_range_agrees_with_the_depth_of_its_own_pixels(twin):
    """A player 3 m ahead: the blob's range within 5% of the range its pixels truly have.

    The range is the horizontal distance from the left camera to the median ground-plane point
    of the blob's pixels; the truth is the same over the same pixels, each placed by MuJoCo's
    depth instead of its disparity. That surface lies between the player's axis and its
    outermost reach (the body radius) in front of it.
    """
    axis = twin.camera_court_m() + (3.0, 0.0)
    twin.pose(player=(WHITE, (*axis, math.pi)))
    detection = twin.detect("range")
    player = [o for o in detection.obstacles if np.hypot(*(o.court_m - axis)) < 0.5]
    assert len(player) == 1, [o.court_m for o in detection.obstacles]
    (obstacle,) = player
    pixels = own_pixels(detection, obstacle)
    assert pixels.sum() > 0.9 * obstacle.pixels
    rect, depth = twin.detector.rectified, twin.depth_m()
    v, u = np.nonzero(pixels)
    t_robot = twin.detector.T_robot_from_rect(*twin.world.mount_angles_rad())
    points = (rect.rays(u, v) * depth[v, u][:, None]) @ t_robot[:3, :3].T + t_robot[:3, 3]
    truth = float(np.hypot(*(np.median(points[:, :2], axis=0) - t_robot[:2, 3])))
    assert obstacle.range_m == pytest.approx(truth, rel=0.05)
    assert 3.0 - twin.world.player_radius_m[WHITE] < truth < 3.0


def test_the_disparity_is_f_b_over_mujocos_depth(twin):
    """Median error under half a pixel, with the camera's blur and noise.

    Over the pixels the matcher could measure: those with a disparity, off the pickup's mask,
    and nearer than the search range reaches (f b / depth under 63 px; the court just in front
    of the pickup is nearer than 0.66 m, and SGBM gives it a wrong disparity in range there).
    """
    axis = twin.camera_court_m() + (3.0, 0.0)
    twin.pose(player=(DARK, (*axis, math.pi)))
    detection = twin.detect("disparity")
    rect = twin.detector.rectified
    truth = rect.disparity_px(twin.depth_m())
    detector = twin.detector
    pickup = self_mask(
        detector.robot,
        detector.rig,
        *twin.world.mount_angles_rad(),
        Side.LEFT,
        margin_px=detector.params.mask_margin_px,
    )
    disparity = detection.disparity
    judged = (disparity > 0.0) & ~detector.matcher.rectify_mask(pickup) & (truth < 63.0)
    assert judged.mean() > 0.15
    error = np.abs(disparity - truth)[judged]
    assert np.median(error) < 0.5
    on_player = judged & (np.abs(truth - rect.disparity_px(3.0)) < 1.5)
    assert on_player.sum() > 500
    assert np.median(np.abs(disparity - truth)[on_player]) < 0.5


@pytest.mark.parametrize("tilt_deg", [12.0, 20.0])
@pytest.mark.parametrize("car", [START, (-6.0, 2.0, -math.pi / 2)], ids=["along", "across"])
def test_the_ground_fit_measures_the_mounts_tilt_and_the_cameras_height(twin, car, tilt_deg):
    twin.pose(car=car, tilt_rad=math.radians(tilt_deg))
    ground = twin.detect(f"ground {car} {tilt_deg}").ground
    assert ground.plane is not None
    assert ground.agrees
    rect = twin.detector.rectified
    # SGBM reads the slanted court 0.1-0.5 px low (its blocks assume a surface facing the
    # camera): single frames measure the tilt up to 0.3-0.65 deg high and the height 5-13 mm
    # high; the same fit on the true disparity is within 0.07 deg and 1.2 mm.
    assert math.degrees(ground.plane.tilt_rad(rect)) == pytest.approx(tilt_deg, abs=0.75)
    assert ground.plane.height_m == pytest.approx(0.30, abs=0.015)
    assert ground.expected.height_m == pytest.approx(0.30, abs=1e-9)


EMPTY_VIEWS = [
    (-9.0, -3.0, 0.0),  # along the court, towards the net
    (-9.0, 3.0, 0.0),
    (9.0, 0.0, math.pi),  # from the far end
    (-11.0, 0.0, 0.3),
    (-6.0, -3.0, math.pi / 2),  # across, towards either side fence
    (-6.0, 3.0, -math.pi / 2),
    (-3.0, 0.0, math.pi / 2),
    (4.0, 3.0, math.pi / 2),
    (8.0, -2.0, -math.pi / 2),
]


@pytest.mark.parametrize("car", EMPTY_VIEWS, ids=lambda c: f"{c[0]:g},{c[1]:g},{c[2]:.2f}")
def test_an_empty_court_shows_no_obstacle(twin, car):
    """The net, the fence and the trees are left out as the map's; the stones are too low."""
    twin.pose(car=car)
    detection = twin.detect(f"empty {car}")
    bench = twin.world.distractor_positions_m["bench"][0]
    false = [o for o in detection.obstacles if np.hypot(*(o.court_m - bench)) > BENCH_REACH_M]
    assert false == [], [(o.court_m.round(2), round(o.range_m, 2), o.pixels) for o in false]
    assert detection.ground.agrees


PLACES = [(r, b) for r in (1.5, 3.0, 5.0) for b in (-20.0, 0.0, 20.0)]


def seen_player(twin: Twin, kit: int, range_m: float, bearing_deg: float):
    """Stand a player facing the camera there; its axis and the blob nearest it (or None)."""
    bearing = math.radians(bearing_deg)
    direction = np.array([math.cos(bearing), math.sin(bearing)])
    twin.pose()
    axis = twin.camera_court_m() + range_m * direction
    twin.pose(player=(kit, (*axis, bearing + math.pi)))
    detection = twin.detect(f"player {kit} {range_m} {bearing_deg}")
    nearest = min(
        detection.obstacles, key=lambda o: float(np.hypot(*(o.court_m - axis))), default=None
    )
    return axis, nearest, detection


@pytest.mark.parametrize("kit", [WHITE, DARK], ids=["white", "dark"])
@pytest.mark.parametrize(("range_m", "bearing_deg"), PLACES)
def test_a_player_is_found_within_half_a_metre(twin, kit, range_m, bearing_deg):
    axis, nearest, _ = seen_player(twin, kit, range_m, bearing_deg)
    assert nearest is not None
    assert np.hypot(*(nearest.court_m - axis)) < 0.5


@pytest.mark.parametrize("kit", [WHITE, DARK], ids=["white", "dark"])
@pytest.mark.parametrize(("range_m", "bearing_deg"), PLACES)
def test_a_players_bearing_is_within_3_degrees(twin, kit, range_m, bearing_deg):
    """The bearing of the blob nearest the player, from the left camera to the player's axis."""
    _, nearest, detection = seen_player(twin, kit, range_m, bearing_deg)
    assert nearest is not None
    error = math.degrees(nearest.bearing_rad) - bearing_deg  # the car faces +x
    blobs = [(o.columns, round(math.degrees(o.bearing_rad), 1)) for o in detection.obstacles]
    assert abs(error) < 3.0, blobs


@pytest.mark.parametrize("kit", [WHITE, DARK], ids=["white", "dark"])
@pytest.mark.parametrize(("range_m", "bearing_deg"), PLACES)
def test_a_player_is_one_obstacle_with_nothing_beside_it(twin, kit, range_m, bearing_deg):
    """No second blob: the legs are one, and so is nothing beside the player.

    The background the right camera cannot see beside the player (SGBM's occlusion shadow), and
    the blocks straddling the player's edges, stand as nothing.
    """
    axis, _, detection = seen_player(twin, kit, range_m, bearing_deg)
    far = [o for o in detection.obstacles if np.hypot(*(o.court_m - axis)) >= 0.5]
    assert len(detection.obstacles) == 1, [(o.columns, round(o.range_m, 2)) for o in far]


def _low_of(twin: Twin, obstacle) -> bool | None:
    rig = rig_calibration(twin.world.model)
    pan, tilt = twin.world.mount_angles_rad()
    camera = T_court_from_camera(twin.world.car_pose(), rig, pan, tilt, Side.LEFT)
    return seen_low(obstacle.top_m, view_top_m(camera, rig, obstacle.range_m))


@pytest.mark.parametrize("kit", [WHITE, DARK])
def test_a_player_reads_tall_seen_whole_and_cannot_tell_where_the_view_cuts_them(twin, kit):
    """The blob's top is the view's top at each range, up to a head 1.7 m up at 6.2 m."""
    for range_m, want in ((1.5, None), (2.5, None), (3.5, None), (5.5, False), (6.2, False)):
        twin.pose(player=(kit, (START[0] + range_m, START[1], math.pi)))
        (player,) = twin.detect(f"height {kit} {range_m}").obstacles
        assert _low_of(twin, player) is want, (range_m, player.top_m)


@pytest.mark.parametrize("range_m", [5.0, 6.0])
def test_the_bench_seen_from_afar_reads_low(twin, range_m):
    """Its back is 0.9 m up; from 5 m the view reaches 1.4 m there."""
    bench = twin.world.distractor_positions_m["bench"][0]
    twin.pose(car=(bench[0] - range_m, bench[1], 0.0))
    detection = twin.detect(f"bench height {range_m}")
    near = [o for o in detection.obstacles if np.hypot(*(o.court_m - bench)) < BENCH_REACH_M]
    assert near and all(_low_of(twin, o) is True for o in near), [o.top_m for o in near]
