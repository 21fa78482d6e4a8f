"""Model lint: every MJCF compiles and steps cleanly; names exist; numbers agree with geometry."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from ballbot.geometry import ballbot_robot, itf_doubles_court, regulation_ball  # noqa: E402
from ballbot.hal.calibration import ideal_rig_calibration  # noqa: E402
from ballbot.hal.rig_frames import Side, T_robot_from_camera  # noqa: E402
from ballbot.scenario import Distractor  # noqa: E402
from ballbot.scenario.placement import PLAYER_REACH_M  # noqa: E402
from sim import names  # noqa: E402
from sim.calibration import rig_calibration  # noqa: E402
from sim.runner import seed_streams  # noqa: E402
from sim.scene import MODELS_DIR, compile_scene, distractor_model  # noqa: E402
from sim.world import TYRES  # noqa: E402
from tests.conftest import scenario_from  # noqa: E402

pytestmark = pytest.mark.sim
MODEL_FILES = sorted(MODELS_DIR.glob("*/*.xml"))
ROBOT = ballbot_robot()
COURT = itf_doubles_court()


def warnings_of(data) -> dict[str, int]:
    return {
        mujoco.mjtWarning(i).name: data.warning[i].number
        for i in range(len(data.warning))
        if data.warning[i].number
    }


@pytest.mark.parametrize(
    "path", MODEL_FILES, ids=[p.parent.name + "/" + p.stem for p in MODEL_FILES]
)
def test_every_model_compiles_and_steps_without_warnings(path: Path):
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=200)
    assert warnings_of(data) == {}


def test_every_model_folder_has_a_readme_with_sources():
    for folder in {p.parent for p in MODEL_FILES}:
        readme = folder / "README.md"
        assert readme.is_file(), f"{folder} has no README.md"
        assert "ource" in readme.read_text()  # "Source"/"source" of the numbers


@pytest.fixture(scope="module")
def full_scene():
    scenario = scenario_from(
        {
            "court": {"distractors": ["trees", "stones", "bench"]},
            "balls": [{"position": [-6.0, -2.0]}, {"position": [3.0, 1.0]}],
            "players": [{"path": [[2.0, 2.0], [4.0, 2.0]]}],
        }
    )
    return compile_scene(scenario, seed_streams(0)[0]).model


def test_full_scene_steps_without_warnings(full_scene):
    data = mujoco.MjData(full_scene)
    data.ctrl[full_scene.actuator(names.DRIVE_ACTUATOR).id] = 0.2
    data.ctrl[full_scene.actuator(names.STEERING_ACTUATOR).id] = 0.3
    mujoco.mj_step(full_scene, data, nstep=1500)
    assert warnings_of(data) == {}


def test_every_name_the_code_uses_exists(full_scene):
    m = full_scene
    lookups = {
        "body": [
            names.CHASSIS_BODY,
            names.PAN_BODY,
            names.TILT_BODY,
            names.TUBE_BODY,
            names.TOP_ROLLER_BODY,
            names.BOTTOM_ROLLER_BODY,
            names.ball_body(1),
            names.player_body(0),
        ],
        "joint": [
            names.PAN_JOINT,
            names.TILT_JOINT,
            names.STEERING_JOINT,
            names.FRONT_LEFT_STEER_JOINT,
            names.FRONT_RIGHT_STEER_JOINT,
            names.REAR_LEFT_WHEEL_JOINT,
            names.REAR_RIGHT_WHEEL_JOINT,
        ],
        "actuator": list(names.ACTUATORS),
        "sensor": [names.GYRO_SENSOR, names.DIFFERENTIAL_SENSOR],
        "camera": [names.CAMERA_LEFT, names.CAMERA_RIGHT],
        "geom": [
            names.GROUND_GEOM,
            *names.NET_GEOMS,
            *(
                names.player_geom(0, g)
                for g in (
                    *names.PLAYER_SHIRT_GEOMS,
                    *names.PLAYER_SHORTS_GEOMS,
                    *names.PLAYER_SHOE_GEOMS,
                )
            ),
        ],
        "site": [names.IMU_SITE],
        "texture": [names.SURFACE_TEXTURE],
    }
    for kind, wanted in lookups.items():
        for name in wanted:
            getattr(m, kind)(name)  # raises KeyError if missing


def test_every_tyre_and_stone_name_the_world_uses_exists(full_scene):
    """sim/world.py builds these from TYRES and sim.scene.distractor_model."""
    m = full_scene
    for tyre in TYRES:
        m.joint(f"{names.CAR}/{tyre}_tyre_slip")
        m.geom(f"{names.CAR}/{tyre}_tyre")
        m.sensor(f"{names.CAR}/{tyre}_patch_velocity")
        m.sensor(f"{names.CAR}/{tyre}_tyre_load")
    for index in range(8):
        stone = distractor_model(Distractor.STONES, index)
        m.body(f"{stone}/")
        m.body(f"{stone}/stone")


def test_car_dimensions_agree_with_the_geometry(full_scene):
    m = full_scene
    rear = m.body("car/rear_left_wheel").pos
    front = m.body("car/front_left_knuckle").pos
    assert front[0] - rear[0] == pytest.approx(ROBOT.wheelbase_m)
    assert 2 * rear[1] == pytest.approx(ROBOT.track_m)
    assert rear[2] == pytest.approx(ROBOT.wheel_radius_m)
    assert m.geom("car/rear_left_tyre").size[0] == pytest.approx(ROBOT.wheel_radius_m)
    car_bodies = [i for i in range(m.nbody) if m.body(i).name.startswith("car/")]
    assert sum(m.body_mass[i] for i in car_bodies) == pytest.approx(ROBOT.mass_kg)
    steering = m.joint(names.STEERING_JOINT)
    assert steering.range[1] == pytest.approx(ROBOT.max_steering_rad, abs=1e-4)


def _geom_corners(m, data, geom):
    """(8, 3) corners of a geom's bounding box, in the world frame."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    box = m.geom_aabb[geom]
    rotation = data.geom_xmat[geom].reshape(3, 3)
    return data.geom_xpos[geom] + (corners * box[3:] + box[:3]) @ rotation.T


def _car_geom_corners_in_robot_frame(m, data, geom):
    """(8, 3) corners of a geom's bounding box, in the robot frame."""
    chassis = m.body("car/chassis").id
    origin, rotation = data.xpos[chassis], data.xmat[chassis].reshape(3, 3)
    return (_geom_corners(m, data, geom) - origin) @ rotation


def test_the_planners_footprint_covers_every_part_of_the_car(full_scene):
    m = full_scene
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    chassis = m.body("car/chassis").id
    points = np.vstack(
        [
            _car_geom_corners_in_robot_frame(m, data, g)
            for g in range(m.ngeom)
            if m.body_rootid[m.geom_bodyid[g]] == m.body_rootid[chassis]
        ]
    )
    rear, front, half_width = ROBOT.footprint_m
    assert points[:, 0].min() >= rear - 1e-6 and points[:, 0].max() <= front + 1e-6
    assert np.abs(points[:, 1]).max() <= half_width + 1e-6
    assert points[:, 0].min() == pytest.approx(rear, abs=0.01)  # and it is not much bigger
    assert points[:, 0].max() == pytest.approx(front, abs=0.01)


def test_a_player_reaches_no_farther_than_the_placement_checks_allow(full_scene):
    m = full_scene
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    frame = m.body(names.player_body(0)).id
    player = np.vstack(
        [
            _geom_corners(m, data, g)
            for g in range(m.ngeom)
            if m.body(m.geom_bodyid[g]).name.startswith(names.player_body(0))
        ]
    )
    ground = player[player[:, 2] < 0.3]  # what a car, 0.3 m high, can touch
    reach = np.hypot(*(ground[:, :2] - data.xpos[frame][:2]).T)
    assert reach.max() <= PLAYER_REACH_M
    assert reach.max() > PLAYER_REACH_M - 0.02  # and not much more


def test_ackermann_polynomial_is_the_fit_to_the_geometry(full_scene):
    x = np.linspace(-ROBOT.max_steering_rad, ROBOT.max_steering_rad, 201)
    for equality, ideal in zip(
        ("car/ackermann_left", "car/ackermann_right"),
        ROBOT.ackermann_wheel_angles_rad(x),
        strict=True,
    ):
        coef = full_scene.eq(equality).data[:5]
        fitted = sum(c * x**k for k, c in enumerate(coef))
        assert np.abs(fitted - ideal).max() < 2e-4


def test_pickup_opening_is_the_papers_24_cm(full_scene):
    """The side plates are 24 cm apart (paper §II-A2) and both rollers span the gap."""
    m = full_scene
    inner_y = [
        abs(m.geom(f"car/side_plate_{side}").pos[1]) - m.geom(f"car/side_plate_{side}").size[1]
        for side in ("left", "right")
    ]
    assert sum(inner_y) == pytest.approx(ROBOT.roller_opening_m, abs=1e-6)
    for roller in ("car/top_roller", "car/bottom_roller"):
        length_m = 2 * m.geom(roller).size[1]
        assert ROBOT.roller_opening_m - 0.005 < length_m < ROBOT.roller_opening_m


def test_the_self_mask_boxes_hold_every_part_of_the_pickup(full_scene):
    """Each pickup geom lies inside one of ROBOT.pickup_boxes_m (what the cameras mask)."""
    m = full_scene
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    pickup = [
        g
        for g in range(m.ngeom)
        if m.geom(g).name.startswith(
            ("car/tube", "car/tray", "car/rear_guide", "car/hood", "car/side_plate", "car/guide")
        )
        or m.geom(g).name in ("car/top_roller", "car/bottom_roller")
    ]
    assert len(pickup) >= 17
    for g in pickup:
        points = _car_geom_corners_in_robot_frame(m, data, g)
        inside = [
            bool(((points >= np.array(low) - 2e-3) & (points <= np.array(high) + 2e-3)).all())
            for low, high in ROBOT.pickup_boxes_m
        ]
        assert any(inside), f"{m.geom(g).name} is outside every pickup box"


def test_cameras_match_the_designed_rig(full_scene):
    measured, designed = rig_calibration(full_scene), ideal_rig_calibration(ROBOT)
    assert measured.left.camera_matrix == pytest.approx(designed.left.camera_matrix, abs=1e-3)
    for pan, tilt in ((0.0, 0.0), (0.7, -0.3), (-1.2, 0.9)):
        for side in Side:
            assert T_robot_from_camera(measured, pan, tilt, side) == pytest.approx(
                T_robot_from_camera(designed, pan, tilt, side), abs=1e-9
            )


def test_court_net_and_ball_agree_with_the_geometry(full_scene):
    m = full_scene
    half_x, half_y = COURT.area_half_extent_m
    assert m.geom(names.GROUND_GEOM).size[:2] == pytest.approx((half_x, half_y))
    far, left = m.geom("court/fence_far"), m.geom("court/fence_left")
    assert far.pos[0] - far.size[0] == pytest.approx(half_x)  # the fence's inner faces
    assert left.pos[1] - left.size[1] == pytest.approx(half_y)
    post = m.geom("net/post_left")
    assert post.pos[1] == pytest.approx(COURT.post_y_m)
    assert post.pos[2] + post.size[1] == pytest.approx(COURT.net_height_posts_m)
    net = m.geom("net/net_left")
    mesh = m.mesh(net.dataid[0])
    local = m.mesh_vert[mesh.vertadr[0] : mesh.vertadr[0] + mesh.vertnum[0]]
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)  # compiled meshes sit in their inertial frame: use the geom's
    vertices = data.geom_xpos[net.id] + local @ data.geom_xmat[net.id].reshape(3, 3).T
    top_at = {
        round(float(y), 3): float(vertices[np.isclose(vertices[:, 1], y, atol=1e-4), 2].max())
        for y in (vertices[:, 1].min(), vertices[:, 1].max())
    }
    assert min(top_at.values()) == pytest.approx(COURT.net_height_centre_m, abs=1e-3)
    assert max(top_at.values()) == pytest.approx(COURT.net_height_posts_m, abs=1e-3)
    ball = regulation_ball()
    geom = m.geom("ball_0/ball")
    assert geom.size[0] == pytest.approx(ball.radius_m)
    body = m.body("ball_0/ball")
    assert body.mass[0] == pytest.approx(ball.mass_kg)
    assert body.inertia == pytest.approx(np.full(3, ball.inertia_kgm2), rel=1e-3)


def test_shadows_are_off_by_default_and_on_when_asked():
    rng = seed_streams(0)[0]
    assert compile_scene(scenario_from(), rng).model.vis.quality.shadowsize == 0
    shadowed = compile_scene(scenario_from({"court": {"shadows": True}}), rng).model
    assert shadowed.vis.quality.shadowsize > 0
    assert shadowed.light_castshadow.all()
    assert math.isclose(shadowed.opt.timestep, 0.002)


def test_stones_are_loose_and_weigh_what_granite_does(full_scene):
    """A stone moves in six degrees of freedom and weighs 2700 kg/m^3 times its ellipsoid."""
    m = full_scene
    body = m.body("stones_0/stone")
    assert (
        sum(
            3 if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL else 1
            for j in range(body.jntadr[0], body.jntadr[0] + body.jntnum[0])
        )
        == 6
    )
    a, b, c = m.geom("stones_0/stone").size
    assert body.mass[0] == pytest.approx(2700.0 * 4.0 / 3.0 * math.pi * a * b * c, rel=1e-6)
    assert 0.1 < body.mass[0] < 0.4
