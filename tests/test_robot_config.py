"""The robot's config: the samples load; every kind of mistake is one line naming file and key."""

from __future__ import annotations

import copy
import importlib.util
import math
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest

from ballbot.cli.robot_config import load_robot_config, parse_robot_config, with_port
from ballbot.config import ConfigError
from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.calibration_file import load_rig_calibration
from ballbot.localization.priors import StartPrior
from ballbot.mission.ball_boy_task import BallBoyTask
from ballbot.mission.goto_task import GotoTask
from ballbot.scenario import load_scenario

ROOT = Path(__file__).parent.parent
EXAMPLES = ROOT / "deploy" / "examples"
FILES = EXAMPLES / "robot_files.toml"
ROBOT = EXAMPLES / "robot.toml"


def files_data() -> dict:
    return tomllib.loads(FILES.read_text())


def parsed(data: dict):
    return parse_robot_config(data, source="robot.toml", folder=EXAMPLES)


def refused(data: dict) -> str:
    with pytest.raises(ConfigError) as caught:
        parsed(data)
    message = str(caught.value)
    assert message.startswith("robot.toml: ") and "\n" not in message
    return message


def changed(path: str, value, data: dict | None = None) -> dict:
    """The files sample with the dotted key ``path`` set to ``value`` (None: removed)."""
    data = copy.deepcopy(data or files_data())
    *tables, key = path.split(".")
    table = data
    for name in tables:
        table = table.setdefault(name, {})
    if value is None:
        del table[key]
    else:
        table[key] = value
    return data


def test_the_files_sample_loads_with_its_folders_and_a_goto():
    config = load_robot_config(FILES)
    assert config.cameras.left == str(EXAMPLES / "robot_files" / "left")
    assert config.cameras.calibration == EXAMPLES / "robot_files" / "rig.yaml"
    assert config.cameras.mode.rate_hz == 15.0 and config.cameras.pairing().output_rate_hz is None
    assert isinstance(config.brief.task, GotoTask) and config.brief.localization.enabled
    assert config.brief.prior is StartPrior.PARKED
    assert config.brief.parked_at == pytest.approx((-1.2, -6.6, math.radians(90.0)))
    assert config.seed == 1 and config.record.folder is None


def test_the_robot_sample_parks_the_ball_boy_where_its_driver_says():
    config = load_robot_config(ROBOT)
    task = config.brief.task
    assert isinstance(task, BallBoyTask)
    assert config.brief.parked_at == task.park  # the one parking spot, said once
    assert config.base.port == "/dev/ballbot-base" and config.cameras.left == "/dev/ballbot-left"
    assert config.cameras.pairing().output_rate_hz == 15.0  # of 60 fps
    assert config.record.folder == Path("/var/lib/ballbot/runs")
    assert config.planner_timeout_s == 2.0 and config.seed is None


def test_the_ball_boy_is_told_the_same_as_in_a_scenario_with_the_same_tables():
    scenario = load_scenario(ROOT / "scenarios" / "ball_boy_far.toml")
    data = files_data()
    data["driver"] = tomllib.loads((ROOT / "scenarios" / "ball_boy_far.toml").read_text())["driver"]
    data["robot"] = {"prior": "parked", "tilt_deg": 12.0}
    data["court"] = {}
    assert parsed(data).brief == scenario.brief()


def test_the_port_on_the_command_line_replaces_the_configs():
    config = with_port(load_robot_config(FILES), "/dev/pts/7")
    assert config.base.port == "/dev/pts/7" and config.base.baud == 115200
    assert with_port(config, None) is config
    with pytest.raises(ConfigError, match="no serial port"):
        with_port(config, "")


@pytest.mark.parametrize(
    ("data", "said"),
    [
        (changed("camera", {}), "key 'camera': unknown key; allowed: base, cameras"),
        (changed("cameras.rate", 60), "key 'cameras.rate': unknown key"),
        (changed("base.baud", "fast"), "key 'base.baud': expected an integer, got string"),
        (changed("base.baud", 9600), "key 'base.baud': must be in [19200"),
        (changed("base", None), "missing required key 'base'"),
        (changed("base.port", None), "missing required key 'base.port'"),
        (changed("base.port", ""), "key 'base.port': no serial port given"),
        (changed("cameras.calibration", None), "missing required key 'cameras.calibration'"),
        (changed("cameras.left", 3), "key 'cameras.left': expected a string, got integer"),
        (changed("cameras.right", "robot_files/left"), "key 'cameras.right': the same camera"),
        (changed("cameras.rate_hz", 500.0), "key 'cameras.rate_hz': must be in [1, 187]"),
        (changed("cameras.stack_rate_hz", 30.0), "key 'cameras.stack_rate_hz': must be in"),
        (changed("driver", None), "missing required key 'driver'"),
        (changed("driver.kind", "fetch"), "key 'driver.kind': unknown driver 'fetch'"),
        (changed("driver.pose", "mocap"), "key 'driver.pose': the robot has no motion capture"),
        (changed("localization.enabled", False), "key 'localization.enabled': the goto drives"),
        (changed("robot.parked_at", None), "key 'robot.parked_at': prior = \"parked\" needs"),
        (changed("court.surface", "clay"), "key 'court.surface': unknown surface 'clay'"),
        (changed("court.lighting", "midday"), "key 'court.lighting': unknown key"),
        (changed("record.compression", "zstd"), "key 'record.compression': unknown compression"),
        (changed("record.folder", ""), "key 'record.folder': empty"),
        (changed("runtime.seed", -1), "key 'runtime.seed': must be in [0, 4294967295]"),
        (changed("runtime.planner_timeout_s", 0), "key 'runtime.planner_timeout_s': must be"),
    ],
    ids=lambda v: v if isinstance(v, str) else "",
)
def test_a_mistake_is_refused_naming_the_key(data, said):
    assert said in refused(data)


def test_a_ball_boy_whose_parking_spot_is_said_twice_is_refused():
    data = files_data()
    data["driver"] = {"kind": "ball_boy", "park": [-1.2, -6.6, 90.0], "deliver": [-13.7, -4.5, 0]}
    data["robot"]["parked_at"] = [-1.2, -6.6, 90.0]
    assert "key 'robot.parked_at': the ball boy parks at [driver] park" in refused(data)


def test_a_parking_spot_off_the_grounds_is_refused():
    message = refused(changed("robot.parked_at", [40.0, 0.0, 0.0]))
    assert "key 'robot.parked_at'" in message


@pytest.mark.parametrize(
    ("write", "said"),
    [
        (None, "no such robot config"),
        ("[base\nport = 1", "not valid TOML"),
    ],
    ids=["missing", "not TOML"],
)
def test_a_missing_or_broken_file_is_named(tmp_path, write, said):
    path = tmp_path / "robot.toml"
    if write is not None:
        path.write_text(write)
    with pytest.raises(ConfigError) as caught:
        load_robot_config(path)
    assert str(caught.value).startswith(str(path)) and said in str(caught.value)


def test_the_files_samples_cameras_and_rig_are_what_the_script_makes():
    spec = importlib.util.spec_from_file_location(
        "make_robot_files", ROOT / "scripts" / "make_robot_files.py"
    )
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    folder = EXAMPLES / "robot_files"
    rig = load_rig_calibration(folder / "rig.yaml")
    ideal = ideal_rig_calibration(ballbot_robot())
    assert np.allclose(rig.left.camera_matrix, ideal.left.camera_matrix)
    assert np.allclose(rig.stereo_T_m, ideal.stereo_T_m)
    for side, view in script.camera_views().items():
        frames = sorted((folder / side).glob("*.png"))
        assert len(frames) == script.FRAMES
        shown = cv2.imread(str(frames[0]))
        # another OpenCV's warp may round a pixel the other way
        assert np.abs(shown.astype(int) - view.astype(int)).mean() < 0.5
