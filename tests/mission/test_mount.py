"""The mount's parked sweep: its pans are for the parking spot's heading, not the car's."""

from __future__ import annotations

import math

import numpy as np

from ballbot.mission.mount import DWELL_S, MAX_PAN_RAD, SCAN_PANS_DEG, Mount

SPOT_RAD = math.pi / 2  # the parking spot faces the court


class Commands:
    """The mount setpoints sent, as a robot would take them."""

    def __init__(self) -> None:
        self.pans_rad: list[float] = []

    def send_mount(self, cmd) -> None:
        self.pans_rad.append(cmd.pan_rad)


def _sweep(car_heading_rad: float, jitter_rad: float = 0.0) -> list[float]:
    """One whole parked sweep's pans (deg) with the car parked at ``car_heading_rad``."""
    mount, robot = Mount(math.radians(12.0)), Commands()
    mount.robot = robot
    rng = np.random.default_rng(3)
    for k in range(int(len(SCAN_PANS_DEG) * DWELL_S / 0.1)):
        heading = car_heading_rad + rng.uniform(-jitter_rad, jitter_rad)
        mount.parked_sweep(0.1 * k, np.array([-1.2, -6.6, heading]), [], SPOT_RAD)
    return [math.degrees(p) for p in robot.pans_rad]


def test_parked_on_the_spots_heading_the_sweep_is_its_own():
    # the first, straight ahead, is where the mount already points: nothing sent for it
    assert np.allclose(_sweep(SPOT_RAD), SCAN_PANS_DEG[1:])


def test_parked_short_of_the_spots_heading_the_sweep_turns_to_cover_the_same_court():
    """Each pan 14 deg the other way, the widest held at the mount's stop.

    14 deg short: a re-park that stopped inside the planner's goal region.
    """
    pans = _sweep(SPOT_RAD - math.radians(14.0))
    want = [min(p + 14.0, math.degrees(MAX_PAN_RAD)) for p in SCAN_PANS_DEG]
    assert np.allclose(pans, want)


def test_the_estimates_jitter_does_not_move_the_pans_within_a_stay():
    pans = _sweep(SPOT_RAD + math.radians(6.0), jitter_rad=math.radians(2.0))
    assert len(pans) == len(SCAN_PANS_DEG)  # one setpoint per pan, none for the jitter
