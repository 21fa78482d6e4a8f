"""Motion primitives: drivable by the car, on the lattice, and the .mprim round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot
from ballbot.planning.mprim import MprimError, format_mprim, load_mprim, parse_mprim, save_mprim
from ballbot.planning.primitives import Lattice, PrimitiveSpec, curve_to, motion_primitives, wrap

LATTICE = Lattice()
PRIMS = motion_primitives(LATTICE)
R_MIN = ballbot_robot().min_turning_radius_m


def test_every_start_angle_has_forward_and_reverse_straights_and_turns():
    for angle in range(LATTICE.num_angles):
        mine = [p for p in PRIMS if p.start_angle == angle]
        assert {p.reverse for p in mine} == {False, True}
        for reverse in (False, True):
            ends = {(p.end_angle - angle) % 8 for p in mine if p.reverse is reverse}
            assert ends == {0, 1, 7}


@pytest.mark.parametrize("prim", PRIMS, ids=lambda p: f"a{p.start_angle}-{p.primitive_id}")
def test_every_primitive_ends_on_the_lattice_at_its_declared_heading(prim):
    start = prim.poses[0]
    assert start[:2] == pytest.approx((0.0, 0.0), abs=1e-12)
    assert wrap(start[2] - LATTICE.angle(prim.start_angle)) == pytest.approx(0.0, abs=1e-9)
    end = prim.poses[-1]
    assert end[:2] == pytest.approx(np.array(prim.end_cell) * LATTICE.resolution_m, abs=1e-12)
    assert wrap(end[2] - LATTICE.angle(prim.end_angle)) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("prim", PRIMS, ids=lambda p: f"a{p.start_angle}-{p.primitive_id}")
def test_every_primitive_is_drivable(prim):
    """Never tighter than the car turns; poses close together; heading along the motion."""
    assert np.all(np.abs(prim.curvature) <= 1.0 / R_MIN + 1e-9)
    steps = np.diff(prim.poses[:, :2], axis=0)
    assert np.hypot(*steps.T).max() <= 0.025
    # The car moves along its heading (forwards) or against it (reverse), never sideways.
    mid = prim.poses[:-1, 2] + 0.5 * np.array(
        [wrap(b - a) for a, b in zip(prim.poses[:-1, 2], prim.poses[1:, 2], strict=True)]
    )
    along = steps[:, 0] * np.cos(mid) + steps[:, 1] * np.sin(mid)
    across = -steps[:, 0] * np.sin(mid) + steps[:, 1] * np.cos(mid)
    assert np.all(np.sign(along) == (-1 if prim.reverse else 1))
    assert np.abs(across).max() < 1e-3 * np.abs(along).max() + 1e-12


def test_the_turn_uses_the_widest_arc_that_fits():
    poses, curvature = curve_to(np.array([0.7, 0.35]), 0.0, math.pi / 4, R_MIN)
    radius = 1.0 / np.abs(curvature).max()
    assert radius >= R_MIN
    # The widest: a slightly wider arc no longer fits between the two rays.
    assert curve_to(np.array([0.7, 0.35]), 0.0, math.pi / 4, radius + 0.01) is None


def test_a_turn_tighter_than_the_car_is_refused():
    with pytest.raises(ValueError, match="radius"):
        motion_primitives(LATTICE, PrimitiveSpec(min_radius_m=5.0, search_cells=6))


def test_mprim_round_trip_is_exact(tmp_path):
    path = tmp_path / "ballbot.mprim"
    save_mprim(path, LATTICE, PRIMS)
    lattice, prims = load_mprim(path)
    assert lattice == LATTICE and len(prims) == len(PRIMS)
    for a, b in zip(PRIMS, prims, strict=True):
        assert (a.primitive_id, a.start_angle, a.end_cell, a.end_angle, a.cost_mult) == (
            b.primitive_id,
            b.start_angle,
            b.end_cell,
            b.end_angle,
            b.cost_mult,
        )
        np.testing.assert_array_equal(a.poses, b.poses)
        assert a.reverse == b.reverse
        np.testing.assert_allclose(a.curvature, b.curvature, atol=1e-3)
    assert format_mprim(lattice, prims) == path.read_text()


SBPL_STYLE = """resolution_m: 0.175000
numberofangles: 8
totalnumberofprimitives: 1
primID: 0
startangle_c: 0
endpose_c: 1 0 0
additionalactioncostmult: 1
intermediateposes: 3
0.0000 0.0000 0.0000
0.0875 0.0000 0.0000
0.1750 0.0000 0.0000
"""


def test_an_sbpl_style_file_reads():
    lattice, (prim,) = parse_mprim(SBPL_STYLE)
    assert lattice.resolution_m == 0.175 and prim.end_cell == (1, 0) and not prim.reverse
    assert prim.length_m == pytest.approx(0.175)


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        ("numberofangles: 8", "numberofangles: eight", "'numberofangles' needs 1 integer"),
        ("numberofangles: 8", "numberofangles: 16", "only 8 are exact"),
        ("endpose_c: 1 0 0", "endpose_c: 1 0", "'endpose_c' needs 3 integer"),
        ("0.0875 0.0000 0.0000", "0.0875 0.0000", "expected 3 numbers"),
        ("primID: 0", "primid: 0", "expected 'primID: ...'"),
        ("intermediateposes: 3", "intermediateposes: 4", "ended early"),
        ("totalnumberofprimitives: 1", "totalnumberofprimitives: 2", "ended early"),
    ],
)
def test_a_bad_mprim_names_the_line(old, new, fragment):
    with pytest.raises(MprimError) as caught:
        parse_mprim(SBPL_STYLE.replace(old, new), "set.mprim")
    assert "set.mprim:" in str(caught.value) and fragment in str(caught.value)


def test_unreadable_mprim_file(tmp_path):
    with pytest.raises(MprimError, match="cannot read"):
        load_mprim(tmp_path / "none.mprim")
