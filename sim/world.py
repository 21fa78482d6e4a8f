"""The World: MuJoCo model and data behind named accessors, in the court frame.

Nothing outside this module indexes qpos or ctrl: names are resolved once (sim/names.py) and
read through methods that say what they return and in which frame. Ground truth read here goes
to the referee and to telemetry, never into the stack.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ballbot.geometry import ballbot_robot, regulation_ball
from ballbot.scenario import Distractor, Scenario
from sim import names
from sim.ball_schedule import BallSchedule, ball_start
from sim.contacts import ContactMonitor
from sim.players import PlayerClocks, body_radius_m, player_pose
from sim.scene import CompiledScene, distractor_model

# Where a ball counts as held by the pickup, in the robot frame, off the ground: between the
# tube's end wall and the top roller's axis; within the tube's walls behind the tray, anywhere
# across the roller opening (the pinch and the tray) ahead of it (models/car/car.xml).
PICKUP_HOLD_X_M = (0.16, 0.39)
PICKUP_TUBE_HALF_Y_M = 0.05
PICKUP_TRAY_FROM_X_M = 0.228
PICKUP_HOLD_MIN_Z_M = 0.045
# Ahead of the front axle (robot frame x), where an ejected ball lands.
BALL_IN_FRONT_X_M = 0.3

# Roller joint sign that pulls a ball in (models/car/car.xml): the top roller's underside and
# the bottom roller's top both move rearwards.
TOP_ROLLER_INTAKE_SIGN = 1.0
BOTTOM_ROLLER_INTAKE_SIGN = -1.0


# The four tyres, as their MJCF elements are named (models/car/car.xml): a slip joint
# "<tyre>_tyre_slip", a patch velocimeter "<tyre>_patch_velocity", a touch sensor
# "<tyre>_tyre_load".
TYRES = ("front_left", "front_right", "rear_left", "rear_right")


@dataclass(frozen=True, slots=True, kw_only=True)
class TyreParams:
    """The tyres' lateral law: a force proportional to the slip angle up to the friction limit.

    F_y = -mu C_S F_z alpha, alpha = v_y / max(|v_x|, v_min), per tyre: the single-track tyre
    of f1tenth_gym (CommonRoad's F_y = mu C_S F_z alpha). The court contact caps it: past
    mu F_z, along and across together (MuJoCo's elliptic cone), the tyre slides. mu is the
    tyre-court friction (models/car/car.xml), F_z each tyre's load.

    Attributes:
        front_cornering_stiffness_per_rad: C_S of the front tyres (f1tenth_gym's identified
            1:10 car: C_Sf = 4.718 / rad).
        rear_cornering_stiffness_per_rad: C_S of the rear tyres (C_Sr = 5.4562 / rad).
        min_rolling_speed_mps: the law divides by at least this speed (f1tenth_gym switches to
            its kinematic model below 0.1 m/s): a stopped tyre is a stiff lateral damper.
        update_period_s: the law follows each tyre's speed and load at this period.
    """

    front_cornering_stiffness_per_rad: float = 4.718
    rear_cornering_stiffness_per_rad: float = 5.4562
    min_rolling_speed_mps: float = 0.1
    update_period_s: float = 0.01

    def __post_init__(self) -> None:
        values = (
            self.front_cornering_stiffness_per_rad,
            self.rear_cornering_stiffness_per_rad,
            self.min_rolling_speed_mps,
            self.update_period_s,
        )
        if not all(np.isfinite(v) and v > 0.0 for v in values):
            raise ValueError(f"TyreParams needs positive values, got {self!r}")


class TyreSlip:
    """The slip-angle law on each tyre's slip joint: damping c = mu C_S F_z / |v_x|.

    Each tyre hangs from its hub on a slide along the axle (models/car/car.xml). Below the
    friction limit the tyre sticks to the court, so the slide's speed is the hub's lateral slip
    velocity -v_y and its damper passes F_y = c v_y = mu C_S F_z alpha to the hub; past the
    limit the contact slides and passes mu F_z. The damping is passive and integrated
    implicitly; here it follows each tyre's rolling speed and load (the patch velocimeters and
    touch sensors, one step old), and the slide's travel is set back to zero: the court contact
    keeps no tangential position, so that moves nothing but the tyre's drift along its axle.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: TyreParams) -> None:
        car = names.CAR
        joints = [model.joint(f"{car}/{t}_tyre_slip").id for t in TYRES]
        self._dof = model.jnt_dofadr[joints]
        self._qpos = model.jnt_qposadr[joints]
        _weigh_bodies_without(model, data, self._dof)
        self._vx_adr = np.array(
            [model.sensor_adr[model.sensor(f"{car}/{t}_patch_velocity").id] for t in TYRES]
        )
        self._load_adr = np.array(
            [model.sensor_adr[model.sensor(f"{car}/{t}_tyre_load").id] for t in TYRES]
        )
        tyres = [model.geom(f"{car}/{t}_tyre").id for t in TYRES]
        self.mu = model.geom_friction[tyres, 0].copy()
        front = params.front_cornering_stiffness_per_rad
        rear = params.rear_cornering_stiffness_per_rad
        self._stiffness_per_n = self.mu * np.array([front, front, rear, rear])
        self._min_speed = params.min_rolling_speed_mps
        self.period_steps = max(1, round(params.update_period_s / model.opt.timestep))

    def rear_axle_velocity_mps(self, data: mujoco.MjData) -> np.ndarray:
        """(2,) forward and leftward speed of the rear-axle centre: its two patches' mean."""
        rear = self._vx_adr[2:]  # TYRES: rear_left, rear_right
        return np.array([data.sensordata[rear].mean(), data.sensordata[rear + 1].mean()])

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Set each slip joint's damping from its tyre's speed and load; zero its travel."""
        rolling = np.maximum(np.abs(data.sensordata[self._vx_adr]), self._min_speed)
        load = np.maximum(data.sensordata[self._load_adr], 0.0)
        model.dof_damping[self._dof] = self._stiffness_per_n * load / rolling
        data.qpos[self._qpos] = 0.0


def _weigh_bodies_without(model: mujoco.MjModel, data: mujoco.MjData, dofs: np.ndarray) -> None:
    """Body inverse weights as if ``dofs`` were locked.

    MuJoCo scales a contact's softness by its bodies' inverse weights at qpos0. A slip joint
    lets the 45 g tyre move alone along its axle: its weight would drop 15-fold and its court
    contact turn soft (the car rolled 1.3% further on its wheels than over the court).
    """
    armature = model.dof_armature.copy()
    model.dof_armature[dofs] = 1e6
    mujoco.mj_setConst(model, data)
    locked = model.body_invweight0.copy()
    model.dof_armature[:] = armature
    mujoco.mj_setConst(model, data)
    model.body_invweight0[:] = locked


@dataclass(frozen=True, slots=True, kw_only=True)
class Truth:
    """Ground truth at one instant (court frame), for the referee and telemetry only.

    Attributes:
        t_s: sim time.
        pose: (3,) x_m, y_m, theta_rad of the rear-axle centre.
        speed_mps: signed forward speed of the rear-axle centre.
        yaw_rate_radps: body yaw rate.
        ball_positions_m: (N, 3) ball centres.
        balls_held: (N,) bool, ball inside the pickup.
        ball_in_front: (N,) bool, ball ahead of the car's front axle (robot frame x > 0.3 m).
        player_xy_m: (P, 2) where each scripted player stands.
    """

    t_s: float
    pose: np.ndarray
    speed_mps: float
    yaw_rate_radps: float
    ball_positions_m: np.ndarray
    balls_held: np.ndarray
    ball_in_front: np.ndarray
    player_xy_m: np.ndarray


class World:
    """One scenario's MuJoCo world, with named accessors and the truth."""

    def __init__(
        self, scene: CompiledScene, scenario: Scenario, tyres: TyreParams | None = None
    ) -> None:
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        self.tyres = TyreSlip(self.model, self.data, tyres or TyreParams())
        self._steps = 0
        self.scenario = scenario
        self.distractor_positions_m = scene.distractor_positions_m
        self._robot = ballbot_robot()
        m = self.model
        self._chassis = m.body(names.CHASSIS_BODY).id
        self._ball_bodies = [m.body(names.ball_body(i)).id for i in range(len(scenario.balls))]
        self._ball_joints = [
            _free_joint(m, names.ball_frame(i)) for i in range(len(scenario.balls))
        ]
        self._car_joint = _free_joint(m, names.CAR_FRAME_BODY)
        stones = len(scene.distractor_positions_m.get(Distractor.STONES.value, ()))
        self._stones = [distractor_model(Distractor.STONES, i) for i in range(stones)]
        self._player_mocap = [
            m.body_mocapid[m.body(names.player_body(i)).id] for i in range(len(scenario.players))
        ]
        self._act = {name: m.actuator(name).id for name in names.ACTUATORS}
        self._qpos = {
            name: m.jnt_qposadr[m.joint(name).id]
            for name in (
                names.PAN_JOINT,
                names.TILT_JOINT,
                names.STEERING_JOINT,
                names.FRONT_LEFT_STEER_JOINT,
                names.FRONT_RIGHT_STEER_JOINT,
            )
        }
        gyro = m.sensor(names.GYRO_SENSOR).id
        diff = m.sensor(names.DIFFERENTIAL_SENSOR).id
        self._gyro_adr = m.sensor_adr[gyro]
        self._diff_adr = m.sensor_adr[diff]
        self._start_mount(scenario)
        self.balls_due = BallSchedule(scenario.balls)  # the balls still to come
        for index, ball in enumerate(scenario.balls):
            self.place_ball(index, *ball_start(ball, index, self.ball_radius_m))
        self._player_clocks: PlayerClocks | None = None
        self.update_players()
        mujoco.mj_forward(self.model, self.data)
        self.tyres.update(self.model, self.data)
        self.contacts = ContactMonitor(m, len(scenario.players))
        # Each player's body as a vertical cylinder about where they stand (the referee's).
        self.player_radius_m = tuple(
            body_radius_m(m, self.data, m.body(names.player_body(i)).id)
            for i in range(len(scenario.players))
        )
        self._player_clocks = PlayerClocks(scenario.players, self.player_radius_m)
        self.update_players()

    def _start_mount(self, scenario: Scenario) -> None:
        self.place_mount(scenario.robot.pan_rad, scenario.robot.tilt_rad)

    # --- time -------------------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        """Sim time."""
        return float(self.data.time)

    @property
    def timestep_s(self) -> float:
        """Physics step."""
        return float(self.model.opt.timestep)

    def step(self, n: int = 1) -> None:
        """Advance physics by ``n`` steps.

        The tyres' lateral law is refreshed every ``tyres.period_steps`` steps counted from the
        start, whatever ``n`` the caller steps by: the physics does not depend on how it is
        stepped (with cameras or without). Every step's contacts go to ``contacts``. A ball
        whose ``appear_s`` has come is put on the court before the step (``balls_due``).
        """
        period = self.tyres.period_steps
        while n > 0:
            if self._steps % period == 0:
                self.tyres.update(self.model, self.data)
            chunk = min(n, period - self._steps % period)
            for _ in range(chunk):
                if self.data.time >= self.balls_due.next_s - 1e-9:
                    self.balls_due.release(self)
                mujoco.mj_step(self.model, self.data)
                self.contacts.observe(self.data)
            self._steps += chunk
            n -= chunk

    # --- actuators --------------------------------------------------------------------------

    def set_drive_duty(self, duty: float) -> None:
        """Drive motor duty in [-1, 1], forward positive (the speed controller's input)."""
        self.data.ctrl[self._act[names.DRIVE_ACTUATOR]] = duty

    def set_steering(self, steering_rad: float) -> None:
        """Steering servo setpoint (bicycle-model angle, positive left)."""
        self.data.ctrl[self._act[names.STEERING_ACTUATOR]] = steering_rad

    def set_rollers(self, top: int, bottom: int) -> None:
        """Roller relays: +1 intake direction, 0 off, -1 reversed.

        An idle relay shorts its motor through its normally-closed contacts, so an idle roller
        is braked by its own back-EMF (models/car/car.xml): the eject pulse rolls the ball over
        the braked bottom roller.
        """
        self.data.ctrl[self._act[names.TOP_ROLLER_ACTUATOR]] = TOP_ROLLER_INTAKE_SIGN * top
        self.data.ctrl[self._act[names.BOTTOM_ROLLER_ACTUATOR]] = BOTTOM_ROLLER_INTAKE_SIGN * bottom

    def set_mount(self, pan_rad: float, tilt_rad: float) -> None:
        """Pan/tilt servo setpoints."""
        self.data.ctrl[self._act[names.PAN_ACTUATOR]] = pan_rad
        self.data.ctrl[self._act[names.TILT_ACTUATOR]] = tilt_rad

    # --- sensors (raw, before the sensor models) --------------------------------------------

    def rolled_distance_m(self) -> float:
        """Mean rear-wheel angle times the wheel radius: what the encoder measures."""
        return float(self.data.sensordata[self._diff_adr]) * self._robot.wheel_radius_m

    def gyro_yaw_rate_radps(self) -> float:
        """The IMU's true rate about its z axis (the body's yaw rate when level)."""
        return float(self.data.sensordata[self._gyro_adr + 2])

    def mount_angles_rad(self) -> tuple[float, float]:
        """Measured pan and tilt joint angles."""
        q = self.data.qpos
        return float(q[self._qpos[names.PAN_JOINT]]), float(q[self._qpos[names.TILT_JOINT]])

    def front_wheel_angles_rad(self) -> tuple[float, float]:
        """Left and right front knuckle angles (positive turns left)."""
        q = self.data.qpos
        return (
            float(q[self._qpos[names.FRONT_LEFT_STEER_JOINT]]),
            float(q[self._qpos[names.FRONT_RIGHT_STEER_JOINT]]),
        )

    def steering_angle_rad(self) -> float:
        """The virtual steering joint's angle."""
        return float(self.data.qpos[self._qpos[names.STEERING_JOINT]])

    # --- truth ------------------------------------------------------------------------------

    def car_pose(self) -> np.ndarray:
        """(3,) x_m, y_m, theta_rad of the rear-axle centre in the court frame."""
        xpos = self.data.xpos[self._chassis]
        xmat = self.data.xmat[self._chassis].reshape(3, 3)
        return np.array([xpos[0], xpos[1], np.arctan2(xmat[1, 0], xmat[0, 0])])

    def car_speed_mps(self) -> float:
        """Signed forward speed of the rear-axle centre."""
        velocity = np.zeros(6)
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, self._chassis, velocity, 1
        )
        return float(velocity[3])

    def rear_axle_velocity_mps(self) -> tuple[float, float]:
        """Forward and leftward speed of the rear-axle centre, in the robot frame.

        The rear wheels are not steered: atan(-v_y / v_x) is the rear tyres' slip angle.
        """
        vx, vy = self.tyres.rear_axle_velocity_mps(self.data)
        return float(vx), float(vy)

    def car_yaw_rate_radps(self) -> float:
        """Body yaw rate in the court frame."""
        velocity = np.zeros(6)
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, self._chassis, velocity, 0
        )
        return float(velocity[2])

    def ball_positions_m(self) -> np.ndarray:
        """(N, 3) ball centres in the court frame."""
        return self.data.xpos[self._ball_bodies].copy()

    def place_ball(
        self,
        index: int,
        position_m: tuple[float, float, float],
        velocity_mps: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Put ball ``index`` at a court-frame position with a velocity (a referee's hand)."""
        m = self.model
        joint = self._ball_joints[index]
        qpos, dof = m.jnt_qposadr[joint], m.jnt_dofadr[joint]
        self.data.qpos[qpos : qpos + 3] = position_m
        self.data.qpos[qpos + 3 : qpos + 7] = (1.0, 0.0, 0.0, 0.0)
        self.data.qvel[dof : dof + 6] = (*velocity_mps, 0.0, 0.0, 0.0)
        mujoco.mj_forward(m, self.data)

    def place_car(self, pose: tuple[float, float, float]) -> None:
        """Put the car at rest at (x_m, y_m, theta_rad), wheels on the court (a referee's hand)."""
        m = self.model
        joint = self._car_joint
        qpos, dof = m.jnt_qposadr[joint], m.jnt_dofadr[joint]
        x_m, y_m, theta_rad = pose
        self.data.qpos[qpos : qpos + 7] = (
            x_m,
            y_m,
            0.0,
            np.cos(theta_rad / 2),
            0.0,
            0.0,
            np.sin(theta_rad / 2),
        )
        self.data.qvel[dof : dof + 6] = 0.0
        mujoco.mj_forward(m, self.data)

    def stone_positions_m(self) -> np.ndarray:
        """(S, 3) centres of the loose stones, in the court frame."""
        return np.array([self.data.xipos[self.model.body(f"{s}/stone").id] for s in self._stones])

    def place_stone(self, index: int, xy_m: tuple[float, float]) -> None:
        """Put stone ``index`` at rest on the court at (x_m, y_m) (a referee's hand)."""
        m, stone = self.model, self._stones[index]
        m.body_pos[m.body(f"{stone}/").id] = (*xy_m, 0.0)
        body = m.body(f"{stone}/stone").id
        joints = range(m.body_jntadr[body], m.body_jntadr[body] + m.body_jntnum[body])
        for joint in joints:
            qpos, dof = m.jnt_qposadr[joint], m.jnt_dofadr[joint]
            if m.jnt_type[joint] == mujoco.mjtJoint.mjJNT_BALL:
                self.data.qpos[qpos : qpos + 4] = (1.0, 0.0, 0.0, 0.0)
                self.data.qvel[dof : dof + 3] = 0.0
            else:
                self.data.qpos[qpos] = 0.0
                self.data.qvel[dof] = 0.0
        mujoco.mj_forward(m, self.data)

    def place_mount(self, pan_rad: float, tilt_rad: float) -> None:
        """Set the pan/tilt joints (and their servos' setpoints) to these angles."""
        self.data.qpos[self._qpos[names.PAN_JOINT]] = pan_rad
        self.data.qpos[self._qpos[names.TILT_JOINT]] = tilt_rad
        self.set_mount(pan_rad, tilt_rad)
        mujoco.mj_forward(self.model, self.data)

    def player_position_m(self, index: int) -> np.ndarray:
        """(3,) where player ``index`` stands."""
        return self.data.mocap_pos[self._player_mocap[index]].copy()

    def place_player(self, index: int, pose: tuple[float, float, float]) -> None:
        """Stand player ``index`` at (x_m, y_m, heading_rad) until the next update_players."""
        mocap = self._player_mocap[index]
        x_m, y_m, yaw_rad = pose
        self.data.mocap_pos[mocap] = (x_m, y_m, 0.0)
        self.data.mocap_quat[mocap] = (np.cos(yaw_rad / 2), 0.0, 0.0, np.sin(yaw_rad / 2))

    def balls_in_robot_frame_m(self) -> np.ndarray:
        """(N, 3) ball centres in the robot frame."""
        xpos = self.data.xpos[self._chassis]
        xmat = self.data.xmat[self._chassis].reshape(3, 3)
        return (self.ball_positions_m() - xpos) @ xmat

    def balls_held(self) -> np.ndarray:
        """(N,) bool: which balls are inside the pickup (tube, tray or roller pinch)."""
        return _held_by_pickup(self.balls_in_robot_frame_m(), self._robot.roller_opening_m)

    def truth(self) -> Truth:
        """Ground truth now."""
        local = self.balls_in_robot_frame_m()
        return Truth(
            t_s=self.time_s,
            pose=self.car_pose(),
            speed_mps=self.car_speed_mps(),
            yaw_rate_radps=self.car_yaw_rate_radps(),
            ball_positions_m=self.ball_positions_m(),
            balls_held=_held_by_pickup(local, self._robot.roller_opening_m),
            ball_in_front=local[:, 0] > BALL_IN_FRONT_X_M,
            player_xy_m=self.data.mocap_pos[self._player_mocap, :2].reshape(-1, 2).copy(),
        )

    # --- players ----------------------------------------------------------------------------

    def update_players(self) -> None:
        """Move every scripted player to where its script puts it now (late if it gave way)."""
        if self._player_clocks is None:
            poses = [player_pose(player, self.time_s) for player in self.scenario.players]
        else:
            poses = self._player_clocks.poses(self.time_s, self.car_pose())
        for index, (x_m, y_m, yaw_rad) in enumerate(poses):
            mocap = self._player_mocap[index]
            self.data.mocap_pos[mocap] = (x_m, y_m, 0.0)
            self.data.mocap_quat[mocap] = (np.cos(yaw_rad / 2), 0.0, 0.0, np.sin(yaw_rad / 2))

    @staticmethod
    def mujoco_version() -> str:
        """Version of the MuJoCo this world runs on."""
        return mujoco.__version__

    @property
    def ball_radius_m(self) -> float:
        """Radius of every ball."""
        return regulation_ball().radius_m


def _held_by_pickup(balls_in_robot_frame_m: np.ndarray, opening_m: float) -> np.ndarray:
    """(N,) bool: ball centres (N, 3, robot frame) inside the pickup's hold volume.

    ``opening_m`` is the roller opening: the tray and the pinch are that wide, the tube is not.
    """
    x, y, z = balls_in_robot_frame_m.T
    half_width = np.where(x >= PICKUP_TRAY_FROM_X_M, opening_m / 2.0, PICKUP_TUBE_HALF_Y_M)
    return (
        (x > PICKUP_HOLD_X_M[0])
        & (x < PICKUP_HOLD_X_M[1])
        & (np.abs(y) < half_width)
        & (z > PICKUP_HOLD_MIN_Z_M)
    )


def _free_joint(model: mujoco.MjModel, body: str) -> int:
    """The free joint on ``body`` (an attachment frame); ValueError if it has none."""
    joint = int(model.body_jntadr[model.body(body).id])
    if joint < 0 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
        raise ValueError(f"body {body!r} has no free joint")
    return joint
