"""Every MJCF name the code uses, in one place (as they read after dm_control.mjcf attach).

``tests/models/test_model_lint.py`` checks that each exists in a composed scene.
"""

from __future__ import annotations

CAR = "car"
COURT = "court"
NET = "net"

CAR_FRAME_BODY = "car/"  # the attachment frame, which carries the freejoint
CHASSIS_BODY = "car/chassis"
IMU_SITE = "car/imu"
CAMERA_LEFT = "car/cam_left"
CAMERA_RIGHT = "car/cam_right"
PAN_JOINT = "car/pan"
TILT_JOINT = "car/tilt"
TILT_BODY = "car/tilt"
PAN_BODY = "car/pan"
STEERING_JOINT = "car/steering"
FRONT_LEFT_STEER_JOINT = "car/front_left_steer"
FRONT_RIGHT_STEER_JOINT = "car/front_right_steer"
REAR_LEFT_WHEEL_JOINT = "car/rear_left_wheel"
REAR_RIGHT_WHEEL_JOINT = "car/rear_right_wheel"
TOP_ROLLER_BODY = "car/top_roller"
BOTTOM_ROLLER_BODY = "car/bottom_roller"
TUBE_BODY = "car/tube"

DRIVE_ACTUATOR = "car/drive_motor"
STEERING_ACTUATOR = "car/steering"
TOP_ROLLER_ACTUATOR = "car/top_roller"
BOTTOM_ROLLER_ACTUATOR = "car/bottom_roller"
PAN_ACTUATOR = "car/pan"
TILT_ACTUATOR = "car/tilt"

ACTUATORS = (
    DRIVE_ACTUATOR,
    STEERING_ACTUATOR,
    TOP_ROLLER_ACTUATOR,
    BOTTOM_ROLLER_ACTUATOR,
    PAN_ACTUATOR,
    TILT_ACTUATOR,
)

GYRO_SENSOR = "car/imu_gyro"
DIFFERENTIAL_SENSOR = "car/rear_differential_angle"

GROUND_GEOM = "court/ground"
SURFACE_TEXTURE = "court/surface"
NET_GEOMS = ("net/net_left", "net/net_right")

# The chessboard of the calibration scene (sim/chessboard_views.py), on its mocap frame.
CHESSBOARD = "chessboard"
CHESSBOARD_FRAME = "chessboard/"
CHESSBOARD_FACE_GEOM = "chessboard/face"
CHESSBOARD_BACKING_GEOM = "chessboard/backing"
CHESSBOARD_TEXTURE = "chessboard/board"


def ball_model(index: int) -> str:
    """Model name (and prefix) of the ball with this index."""
    return f"ball_{index}"


def ball_frame(index: int) -> str:
    """Attachment frame of the ball with this index: it carries the ball's freejoint."""
    return f"ball_{index}/"


def ball_body(index: int) -> str:
    """Body of the ball with this index."""
    return f"ball_{index}/ball"


def player_model(index: int) -> str:
    """Model name of the scripted player with this index."""
    return f"player_{index}"


def player_body(index: int) -> str:
    """Mocap body of the scripted player with this index (its attachment frame)."""
    return f"player_{index}/"


# The geoms of a player that its kit colours, as models/player/player.xml names them.
PLAYER_SHIRT_GEOMS = ("torso", "shoulders")
PLAYER_SHORTS_GEOMS = ("shorts",)
PLAYER_SHOE_GEOMS = ("shoe_left", "shoe_right")


def player_geom(index: int, geom: str) -> str:
    """Geom ``geom`` (a name in models/player/player.xml) of the player with this index."""
    return f"player_{index}/{geom}"
