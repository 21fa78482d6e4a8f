"""A rerun recording of what the stack publishes (the ``viz`` extra; not on the robot).

Entity paths mirror frames: ``court/...`` is the court frame (metres, z up): its lines and the
net, ``court/particles`` (coloured and sized by weight), ``court/robot/<name>`` each pose (truth,
mcl, odometry) as an arrow with its path (the driven path), ``court/robot/mcl/covariance`` the
2-sigma position ellipse, ``court/paths/plan`` the path being followed and
``court/points/lookahead`` the steering law's aim point; ``camera/left`` is the left image (JPEG)
with the detected lines and the lines the best modes expect drawn on it; ``series/...`` are
scalars; ``log`` the text lines. The timeline is ``sim_time`` (the HAL clock: sim time in the
twin, the robot's clock on the robot).

Rerun has no wheel for 32-bit ARM: the robot records HAL events, a laptop renders them.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ballbot.geometry import itf_doubles_court

POSE_RGB = {
    "truth": (40, 200, 40),
    "mcl": (255, 140, 0),
    "odometry": (200, 60, 200),
}
PATH_RGB = {"plan": (60, 120, 255), "lookahead": (255, 40, 40), "obstacles": (255, 140, 0)}
TRAIL_EVERY = 5  # a path is re-logged every this many poses (each log carries the whole path)
TRAIL_MAX = 4000  # points kept per path
ARROW_M = 0.45


def weight_colours(weights: np.ndarray) -> np.ndarray:
    """(N, 3) uint8: dark blue for the lightest particles through to yellow for the heaviest."""
    w = np.asarray(weights, dtype=float)
    top = w.max() if len(w) and w.max() > 0 else 1.0
    s = np.sqrt(np.clip(w / top, 0.0, 1.0))[:, None]
    low, high = np.array([30, 40, 120]), np.array([255, 230, 40])
    return (low + s * (high - low)).astype(np.uint8)


def ellipse_points(centre: np.ndarray, covariance: np.ndarray, sigmas: float = 2.0) -> np.ndarray:
    """(33, 3) points of the ``sigmas`` ellipse of a 2x2 position covariance, on the ground."""
    values, vectors = np.linalg.eigh(np.asarray(covariance, dtype=float)[:2, :2])
    axes = vectors * (sigmas * np.sqrt(np.maximum(values, 0.0)))
    angle = np.linspace(0.0, 2.0 * math.pi, 33)
    xy = centre[:2] + np.column_stack([np.cos(angle), np.sin(angle)]) @ axes.T
    return np.column_stack([xy, np.full(len(xy), 0.03)])


def net_strips() -> list[np.ndarray]:
    """The net as line strips: posts, top cable sagging to the centre height, the ground line."""
    court = itf_doubles_court()
    y, post, centre = court.post_y_m, court.net_height_posts_m, court.net_height_centre_m
    top = np.array([[0.0, -y, post], [0.0, 0.0, centre], [0.0, y, post]])
    return [
        top,
        np.array([[0.0, -y, 0.0], [0.0, -y, post]]),
        np.array([[0.0, y, 0.0], [0.0, y, post]]),
        np.array([[0.0, -y, 0.0], [0.0, y, 0.0]]),
    ]


class RerunTelemetry:
    """Telemetry into a ``.rrd`` file, headless.

    The recording goes into a temporary file beside ``path``, which becomes ``path`` when it is
    closed: a recording already at ``path`` stays until the new one is whole, and stays for good
    if the run is abandoned (``close(keep=False)``).

    Args:
        path: the recording to write (its folder is created).
        application_id: rerun's application id.
    """

    def __init__(self, path: Path | str, application_id: str = "ballbot") -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._partial = self.path.with_name(f".{self.path.stem}.{os.getpid()}.partial.rrd")
        self._rec = rr.RecordingStream(application_id)
        self._rec.set_log_time_enabled(False)  # one timeline: sim time
        self._rec.set_log_tick_enabled(False)
        self._rec.save(self._partial, default_blueprint=self._blueprint())
        self._closed = False
        self._trails: dict[str, list[tuple[float, float]]] = {}
        self._logged_static = False

    @staticmethod
    def _blueprint() -> rrb.Blueprint:
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="court", name="court"),
                rrb.Vertical(
                    rrb.Spatial2DView(origin="camera/left", name="left camera"),
                    rrb.TimeSeriesView(origin="series", name="series"),
                    rrb.TextLogView(origin="log", name="log"),
                ),
                column_shares=[3, 2],
            ),
            collapse_panels=True,
        )

    # --- the Telemetry Protocol --------------------------------------------------------------

    def set_time(self, t_s: float) -> None:
        """Stamp what follows with this time."""
        self._rec.set_time("sim_time", duration=float(t_s))

    def court_lines(self, segments_m: np.ndarray) -> None:
        """The court's lines and the net, once (static)."""
        if self._logged_static:
            return
        segments = np.asarray(segments_m, dtype=float)
        strips = np.concatenate([segments, np.zeros(segments.shape[:2] + (1,))], axis=2)
        self._rec.log(
            "court/lines", rr.LineStrips3D(strips, colors=(235, 235, 235), radii=0.025), static=True
        )
        self._rec.log(
            "court/net", rr.LineStrips3D(net_strips(), colors=(60, 60, 60), radii=0.02), static=True
        )
        self._logged_static = True

    def pose(self, name: str, pose: np.ndarray, covariance: np.ndarray | None = None) -> None:
        """A pose: an arrow at the rear axle, its path so far, its 2-sigma ellipse if given."""
        x, y, theta = (float(v) for v in np.asarray(pose, dtype=float)[:3])
        colour = POSE_RGB.get(name, (0, 160, 255))
        entity = f"court/robot/{name}"
        self._rec.log(
            entity,
            rr.Arrows3D(
                origins=[[x, y, 0.05]],
                vectors=[[ARROW_M * math.cos(theta), ARROW_M * math.sin(theta), 0.0]],
                colors=colour,
                radii=0.03,
                labels=name,
            ),
        )
        trail = self._trails.setdefault(name, [])
        trail.append((x, y))
        del trail[:-TRAIL_MAX]
        if len(trail) % TRAIL_EVERY == 1:
            path = np.column_stack([np.array(trail), np.full(len(trail), 0.04)])
            self._rec.log(f"{entity}/path", rr.LineStrips3D([path], colors=colour, radii=0.015))
        if covariance is not None:
            ellipse = ellipse_points(np.array([x, y]), covariance)
            self._rec.log(
                f"{entity}/covariance", rr.LineStrips3D([ellipse], colors=colour, radii=0.01)
            )

    def particles(self, particles: np.ndarray, weights: np.ndarray) -> None:
        """The particle set: colour and size by weight."""
        p = np.asarray(particles, dtype=float)
        w = np.asarray(weights, dtype=float)
        top = w.max() if len(w) and w.max() > 0 else 1.0
        radii = 0.02 + 0.08 * np.sqrt(np.clip(w / top, 0.0, 1.0))
        positions = np.column_stack([p[:, 0], p[:, 1], np.full(len(p), 0.02)])
        self._rec.log(
            "court/particles", rr.Points3D(positions, colors=weight_colours(w), radii=radii)
        )

    def line(self, name: str, points_m: np.ndarray) -> None:
        """A path on the ground (``court/paths/<name>``), replacing the one of that name."""
        xy = np.asarray(points_m, dtype=float).reshape(-1, 2)
        strip = np.column_stack([xy, np.full(len(xy), 0.03)])
        colour = PATH_RGB.get(name, (0, 160, 255))
        self._rec.log(f"court/paths/{name}", rr.LineStrips3D([strip], colors=colour, radii=0.02))

    def point(self, name: str, xy_m: np.ndarray) -> None:
        """A point on the ground (``court/points/<name>``)."""
        x, y = (float(v) for v in np.asarray(xy_m, dtype=float)[:2])
        colour = PATH_RGB.get(name, (0, 160, 255))
        self._rec.log(
            f"court/points/{name}", rr.Points3D([[x, y, 0.05]], colors=colour, radii=0.05)
        )

    def outlines(self, name: str, outlines_m: list[np.ndarray]) -> None:
        """Closed outlines on the ground (``court/outlines/<name>``), replacing the last ones."""
        strips = []
        for outline in outlines_m:
            xy = np.asarray(outline, dtype=float).reshape(-1, 2)
            closed = np.vstack([xy, xy[:1]])
            strips.append(np.column_stack([closed, np.full(len(closed), 0.04)]))
        colour = PATH_RGB.get(name, (0, 160, 255))
        self._rec.log(f"court/outlines/{name}", rr.LineStrips3D(strips, colors=colour, radii=0.02))

    def image(self, name: str, image_bgr: np.ndarray) -> None:
        """A camera image, JPEG-compressed (raw images make huge recordings)."""
        rgb = np.ascontiguousarray(np.asarray(image_bgr)[..., ::-1])
        self._rec.log(name, rr.Image(rgb).compress(jpeg_quality=80))

    def image_segments(
        self, name: str, segments_px: np.ndarray, colour: tuple[int, int, int]
    ) -> None:
        """Pixel segments drawn on an image (an empty set clears the previous one)."""
        strips = np.asarray(segments_px, dtype=float).reshape(-1, 2, 2)
        self._rec.log(name, rr.LineStrips2D(strips, colors=colour, radii=1.0, draw_order=10.0))

    def scalar(self, name: str, value: float) -> None:
        """A number over time."""
        self._rec.log(name, rr.Scalars(float(value)))

    def text(self, message: str) -> None:
        """A log line."""
        self._rec.log("log", rr.TextLog(message))

    # --- the file ----------------------------------------------------------------------------

    def close(self, keep: bool = True) -> None:
        """Flush and close the recording; it becomes ``path`` (``keep``) or is thrown away."""
        if self._closed:
            return
        self._closed = True
        self._rec.flush()
        self._rec.disconnect()
        if keep:
            os.replace(self._partial, self.path)
        else:
            self._partial.unlink(missing_ok=True)

    def __enter__(self) -> RerunTelemetry:
        return self

    def __exit__(self, kind: object, *exc: object) -> None:
        self.close(keep=kind is None)
