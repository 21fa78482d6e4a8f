"""Named regions of the court, for drawing places in randomized sweeps (court frame, metres).

Each region is an axis-aligned rectangle ``(x_min, x_max, y_min, y_max)`` taken from the court's
geometry (``ballbot.geometry``), never typed in. The near half is the one at negative x, where
the robot parks in the shipped scenarios; the far half is beyond the net from it. The service
boxes are named as tennis names them, by the side of the receiver standing at that half's
baseline facing the net: the deuce box is on their right, the ad box on their left. So the near
deuce box is at negative y, the far deuce box at positive y.
"""

from __future__ import annotations

from ballbot.geometry import Court

Rect = tuple[float, float, float, float]  # x_min, x_max, y_min, y_max


def court_regions(court: Court) -> dict[str, Rect]:
    """Every named region of ``court``, by name."""
    hx, hy = court.half_length_m, court.doubles_width_m / 2.0
    sy, sx = court.singles_width_m / 2.0, court.service_line_from_net_m
    ax, ay = court.area_half_extent_m
    regions: dict[str, Rect] = {
        "area": (-ax, ax, -ay, ay),  # everything inside the fence
        "court": (-hx, hx, -hy, hy),  # the doubles court
        "near_half": (-hx, 0.0, -hy, hy),
        "far_half": (0.0, hx, -hy, hy),
        "near_backcourt": (-hx, -sx, -hy, hy),  # service line to baseline
        "far_backcourt": (sx, hx, -hy, hy),
        "near_deuce_box": (-sx, 0.0, -sy, 0.0),
        "near_ad_box": (-sx, 0.0, 0.0, sy),
        "far_deuce_box": (0.0, sx, 0.0, sy),
        "far_ad_box": (0.0, sx, -sy, 0.0),
        # Run-off beside each half's doubles sideline, out to the fence: where a ball boy parks.
        "near_runoff_left": (-hx, 0.0, hy, ay),  # left and right as the near baseline sees them
        "near_runoff_right": (-hx, 0.0, -ay, -hy),
        "far_runoff_left": (0.0, hx, -ay, -hy),  # as the far baseline sees them
        "far_runoff_right": (0.0, hx, hy, ay),
        "near_behind_baseline": (-ax, -hx, -hy, hy),
        "far_behind_baseline": (hx, ax, -hy, hy),
    }
    return regions


def shrunk(rect: Rect, margin_m: float) -> Rect | None:
    """``rect`` with ``margin_m`` taken off every side; None if nothing is left."""
    x0, x1, y0, y1 = rect
    x0, x1, y0, y1 = x0 + margin_m, x1 - margin_m, y0 + margin_m, y1 - margin_m
    return (x0, x1, y0, y1) if x0 < x1 and y0 < y1 else None
