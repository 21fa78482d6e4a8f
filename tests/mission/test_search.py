"""The tour's bookkeeping across points (``ballbot.mission.search``)."""

from __future__ import annotations

import math

from ballbot.mission.search import Search
from ballbot.mission.viewpoints import FACING_PANS_DEG, View

VIEWS = [View((x, -7.3, math.pi / 2), FACING_PANS_DEG) for x in (6.4, 12.0, -6.4, -12.0)]


def test_a_point_during_the_tour_makes_the_next_search_a_whole_lap_from_where_it_stood():
    search = Search(None, VIEWS)
    search.touring, search.lap = True, [2, 3]  # two viewpoints looked from, heading to the third
    for _ in range(5):  # play live for a while: every frame says so
        search.on_point()
    assert search.lap == [2, 3, 0, 1] and not search.searched


def test_a_point_while_parked_starts_the_tour_from_its_first_viewpoint():
    search = Search(None, VIEWS)
    search.end()  # the last point's search ended with its first ball taken
    search.lap = [3]
    search.on_point()
    assert search.lap == [0, 1, 2, 3] and not search.searched and not search.touring
