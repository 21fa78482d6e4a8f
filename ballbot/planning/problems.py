"""The paper's three Fig. 8 planning problems, as this project poses them (§V-C).

The paper gives them as pictures: (a) pick up a ball ahead, (b) deliver a ball at a specific
pose, (c) retrieve a ball across the net. The numbers here are ours, in the spirit of the
figure: the tests, the benchmark and ``ballbot plan``'s docs use them.
"""

from __future__ import annotations

import math

import numpy as np

from ballbot.planning.goals import Goal, approach_ball, pose_goal
from ballbot.planning.primitives import Lattice


def fig8_problems(lattice: Lattice | None = None) -> dict[str, tuple[np.ndarray, Goal]]:
    """The three problems as (start pose, goal); a ball approached from the lattice's headings."""
    return {
        "a": (np.array([-9.0, -3.0, 0.0]), approach_ball((-6.0, -2.5), lattice=lattice)),
        "b": (np.array([-6.0, -2.0, 0.0]), pose_goal(-10.0, 2.0, math.pi / 2)),
        "c": (np.array([-3.0, -2.0, 0.0]), approach_ball((3.0, -1.0), lattice=lattice)),
    }


FIG8 = fig8_problems()
