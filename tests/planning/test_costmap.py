"""The cost map's bounds: any shape is clipped to the grid, points far off it are off it."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from ballbot.planning.costmap import DISTANCE_CAP_M, MAX_SHAPE_M, Circle, CostMap, Polygon


def brute_disc(cm: CostMap, centre: tuple[float, float], radius: float) -> np.ndarray:
    """Cells whose centres lie within the radius of the centre's cell, over the whole grid."""
    c = np.rint(np.array(centre) / cm.resolution_m) + cm.half_cells
    ix, iy = np.meshgrid(np.arange(cm.shape[0]), np.arange(cm.shape[1]), indexing="ij")
    return (ix - c[0]) ** 2 + (iy - c[1]) ** 2 <= (radius / cm.resolution_m) ** 2


@pytest.mark.parametrize(
    ("centre", "radius"),
    [((-5.0, 1.0), 0.4), ((18.2, -9.1), 0.7), ((0.013, -0.012), 0.0125), ((30.0, 0.0), 12.0)],
    ids=["inside", "over a corner", "a cell", "mostly off the map"],
)
def test_a_circle_covers_the_cells_whose_centres_it_holds(centre, radius):
    cm = CostMap(margin_m=0.0)
    disc = cm._rasterize(Circle(centre, radius))
    np.testing.assert_array_equal(disc, brute_disc(cm, centre, radius))


def test_an_obstacle_larger_than_the_map_is_clipped_to_it_not_allocated_whole():
    """The reported 596 GiB: a radius of 1e9 m (now refused; 10 km is the most a shape is)."""
    cm = CostMap()
    cm.add("everything", Circle((0.0, 0.0), MAX_SHAPE_M))
    assert cm.occupied.all()
    cm.move("everything", Circle((MAX_SHAPE_M, MAX_SHAPE_M), 1.0))  # far off: covers nothing
    assert not cm.occupied[cm.shape[0] // 4, cm.shape[1] // 4]


@pytest.mark.parametrize(
    ("make", "said"),
    [
        (lambda: Circle((0.0, 0.0), 1e9), "radius"),
        (lambda: Circle((0.0, 0.0), 0.0), "radius"),
        (lambda: Circle((0.0, 0.0), -1.0), "radius"),
        (lambda: Circle((0.0, 0.0), math.nan), "radius"),
        (lambda: Circle((math.nan, 0.0), 1.0), "centre"),
        (lambda: Circle((math.inf, 0.0), 1.0), "centre"),
        (lambda: Circle((2e4, 0.0), 1.0), "centre"),
        (lambda: Polygon(((0.0, 0.0), (1.0, 0.0))), "at least 3"),
        (lambda: Polygon(((0.0, 0.0), (1.0, 0.0), (math.nan, 1.0))), "vertex"),
        (lambda: Polygon(((0.0, 0.0), (1.0, 0.0), (0.0, 1e5))), "vertex"),
    ],
)
def test_a_shape_out_of_bounds_is_refused_naming_the_bound(make, said):
    with pytest.raises(ValueError, match=said) as caught:
        make()
    assert "10000" in str(caught.value) or "at least 3" in str(caught.value)


def test_a_polygon_reaching_off_the_map_is_not_bent_by_clipping():
    cm = CostMap(margin_m=0.0)
    triangle = Polygon(((0.0, 2.0), (5000.0, 2.0), (0.0, 3.0)))
    cells = cm._rasterize(triangle)
    # Its long edge runs from (0, 3) to (5000, 2): at x = 10 m it is still near y = 3.
    column = cells[cm.to_cell(np.array([10.0, 0.0]))[0]]
    ys = cm.to_xy(np.column_stack([np.zeros(column.sum()), np.flatnonzero(column)]))[:, 1]
    assert ys.min() == pytest.approx(2.0, abs=0.03) and ys.max() == pytest.approx(3.0, abs=0.03)


def test_points_far_off_the_grid_or_not_numbers_are_off_it_without_warnings():
    cm = CostMap()
    points = np.array([[1e300, 0.0], [-1e20, 5.0], [np.nan, 0.0], [np.inf, 1.0], [1.0, 1.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        inside = cm.inside(points)
        occupied = cm.occupied_at(points)
        clearance = cm.clearance_at(points)
    assert inside.tolist() == [False, False, False, False, True]
    assert occupied.tolist() == [True, True, True, True, False]
    assert clearance[:4].tolist() == [0.0] * 4 and clearance[4] > 0.5


def test_grids_rebuilt_near_each_change_equal_grids_built_from_scratch():
    """Obstacles come, move and go: grids rebuilt near each change equal grids built afresh.

    After each change, the grids rebuilt only near it are those of a map that held the same
    obstacles from the start.
    """
    rng = np.random.default_rng(1)
    cm = CostMap()
    cm.occupied  # noqa: B018 - the grids are built once, then only rebuilt near changes
    names: list[str] = []
    for step in range(40):
        roll = rng.random()
        centre = tuple(float(v) for v in rng.uniform((-17.0, -8.5), (17.0, 8.5)))
        if names and roll < 0.3:
            cm.remove(names.pop(int(rng.integers(len(names)))))
        elif names and roll < 0.6:
            cm.move(names[int(rng.integers(len(names)))], Circle(centre, rng.uniform(0.2, 1.2)))
        else:
            names.append(f"seen/{step}")
            corners = np.array(centre) + rng.uniform(-1.0, 1.0, (4, 2))
            shape = Polygon(tuple(map(tuple, corners))) if roll > 0.8 else Circle(centre, 0.85)
            cm.add(names[-1], shape)
        fresh = CostMap()
        for name, shape in cm.obstacles.items():
            fresh.add(name, shape)
        assert np.array_equal(cm.occupied, fresh.occupied), step
        assert np.array_equal(cm.distance_m, fresh.distance_m), step
    assert cm.distance_m.max() == DISTANCE_CAP_M
