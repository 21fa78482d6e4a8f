"""A rerun recording of what the stack publishes (the ``viz`` extra; not on the robot).

Entity paths mirror frames. ``court/...`` is the court frame (metres, z up): ``court/surface``
the run-off and the court in the Brief's colours, ``court/lines`` the painted lines,
``court/net``; ``court/robot/<name>`` each pose (truth, mcl, odometry) as the robot frame, with
its footprint box (``body``: truth solid, estimates as outlines) and heading arrow, and the
cameras' frusta on it (``court/robot/truth/cam_left``); ``court/trails/<name>`` each pose's
path so far, ``court/covariance/<name>`` an estimate's 2-sigma ellipse; ``court/particles``
(coloured and sized by weight); ``court/balls/<name>`` (truth, tracked, target);
``court/paths/plan``, ``court/points/lookahead``, ``court/outlines/obstacles``.
``camera/left`` is the left image (JPEG) with the detected lines and the lines the best modes
expect drawn on it; ``series/<unit>/...`` the scalars, one folder per unit
(``rerun_blueprint.scalar_entity``); ``log`` the text lines and ``log/<name>`` the states.
The timeline is ``sim_time`` (the HAL clock: sim time in the twin, the robot's clock on the
robot). The layout is ``rerun_blueprint.blueprint``, sent again at close with a view for each
unit that was logged.

Rerun has no wheel for 32-bit ARM: the robot records HAL events, a laptop renders them.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import rerun as rr

from ballbot.court_raster import SurfaceColours
from ballbot.geometry import Court, ballbot_robot
from ballbot.hal.calibration import CameraIntrinsics
from ballbot.telemetry import Level
from ballbot.telemetry import rerun_scene as scene
from ballbot.telemetry.rerun_blueprint import DEFAULT_UNITS, blueprint, scalar_entity, scalar_unit
from ballbot.telemetry.rerun_scene import ellipse_points, weight_colours

__all__ = ["RerunTelemetry", "ellipse_points", "weight_colours"]

TRAIL_EVERY = 5  # a path is re-logged every this many poses (each log carries the whole path)
TRAIL_MAX = 4000  # points kept per path
LEVELS = {
    Level.DEBUG: rr.TextLogLevel.DEBUG,
    Level.INFO: rr.TextLogLevel.INFO,
    Level.WARN: rr.TextLogLevel.WARN,
    Level.ERROR: rr.TextLogLevel.ERROR,
}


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
        self._rec.save(self._partial, default_blueprint=blueprint())
        self._closed = False
        self._trails: dict[str, list[tuple[float, float]]] = {}
        self._logged_static = False
        self._logged_surface = False
        self._bodies: set[str] = set()  # poses whose footprint is drawn
        self._cameras: set[str] = set()  # cameras whose pinhole is drawn
        self._states: dict[str, str] = {}
        self._series: set[str] = set()  # scalars' entities whose line style is set
        self.units: set[str] = set()  # the scalars' units so far: a view each at close

    # --- the Telemetry Protocol --------------------------------------------------------------

    def set_time(self, t_s: float) -> None:
        """Stamp what follows with this time."""
        self._rec.set_time("sim_time", duration=float(t_s))

    def court_lines(self, segments_m: np.ndarray) -> None:
        """The court's painted lines, once (static), drawn a steady width at any zoom."""
        self._court_lines(segments_m, scene.LINE_RGB)

    def _court_lines(self, segments_m: np.ndarray, colour: tuple[int, int, int]) -> None:
        if self._logged_static:
            return
        segments = np.asarray(segments_m, dtype=float)
        strips = np.concatenate([segments, np.zeros(segments.shape[:2] + (1,))], axis=2)
        lines = rr.LineStrips3D(strips, colors=colour, radii=scene.LINE_UI)
        self._rec.log("court/lines", lines, static=True)
        self._logged_static = True

    def surface(self, court: Court, colours: SurfaceColours) -> None:
        """The run-off, the court and its lines in their colours, and the net, once (static)."""
        if self._logged_surface:
            return
        self._rec.log("court/surface", scene.surface_mesh(court, colours), static=True)
        self._rec.log("court/fence", scene.fence_strip(court), static=True)
        self._rec.log("court/net", scene.net_mesh(court), static=True)
        cable = rr.LineStrips3D(
            scene.net_strips(court), colors=scene.NET_TAPE_RGB, radii=scene.LINE_UI
        )
        self._rec.log("court/net/cable", cable, static=True)
        self._court_lines(scene.line_segments(court), scene.rgb8(colours.line_rgb))
        self._logged_surface = True

    def pose(self, name: str, pose: np.ndarray, covariance: np.ndarray | None = None) -> None:
        """A pose: the robot frame there (footprint, heading), its path, its 2-sigma ellipse."""
        x, y = (float(v) for v in np.asarray(pose, dtype=float)[:2])
        colour = scene.POSE_RGB.get(name, scene.OTHER_RGB)
        entity = f"court/robot/{name}"
        if name not in self._bodies:
            robot = ballbot_robot()
            self._rec.log(f"{entity}/body", scene.footprint_box(robot, name), static=True)
            self._rec.log(f"{entity}/heading", scene.heading_arrow(name), static=True)
            self._bodies.add(name)
        self._rec.log(entity, scene.pose_transform(pose))
        trail = self._trails.setdefault(name, [])
        trail.append((x, y))
        del trail[:-TRAIL_MAX]
        if len(trail) % TRAIL_EVERY == 1:
            path = np.column_stack([np.array(trail), np.full(len(trail), 0.04)])
            self._rec.log(
                f"court/trails/{name}",
                rr.LineStrips3D([path], colors=colour, radii=scene.TRAIL_UI),
            )
        if covariance is not None:
            ellipse = ellipse_points(np.array([x, y]), covariance)
            self._rec.log(
                f"court/covariance/{name}",
                rr.LineStrips3D([ellipse], colors=colour, radii=scene.TRAIL_UI),
            )

    def particles(self, particles: np.ndarray, weights: np.ndarray) -> None:
        """The particle set: colour and size by weight."""
        p = np.asarray(particles, dtype=float)
        w = np.asarray(weights, dtype=float)
        positions = np.column_stack([p[:, 0], p[:, 1], np.full(len(p), 0.02)])
        self._rec.log(
            "court/particles",
            rr.Points3D(positions, colors=weight_colours(w), radii=scene.particle_radii(w)),
        )

    def camera(
        self,
        name: str,
        pose_name: str,
        T_robot_from_camera: np.ndarray,
        intrinsics: CameraIntrinsics,
    ) -> None:
        """A camera's frustum on the robot at ``pose_name`` (``court/robot/<pose>/<name>``)."""
        entity = f"court/robot/{pose_name}/{name}"
        if entity not in self._cameras:
            pinhole = scene.frustum(
                intrinsics.camera_matrix, intrinsics.width_px, intrinsics.height_px
            )
            self._rec.log(entity, pinhole, static=True)
            self._cameras.add(entity)
        self._rec.log(entity, scene.camera_transform(T_robot_from_camera))

    def balls(self, name: str, positions_m: np.ndarray) -> None:
        """Balls on the court (``court/balls/<name>``), replacing the last ones of the name."""
        points = scene.on_ground(positions_m, scene.BALL_HEIGHT_M)
        colour = scene.BALL_RGB.get(name, scene.OTHER_RGB)
        self._rec.log(
            f"court/balls/{name}", rr.Points3D(points, colors=colour, radii=scene.BALL_UI)
        )

    def line(self, name: str, points_m: np.ndarray) -> None:
        """A path on the ground (``court/paths/<name>``), replacing the one of that name."""
        strip = scene.on_ground(np.asarray(points_m, dtype=float).reshape(-1, 2), 0.03)
        colour = scene.PATH_RGB.get(name, scene.OTHER_RGB)
        self._rec.log(
            f"court/paths/{name}", rr.LineStrips3D([strip], colors=colour, radii=scene.PATH_UI)
        )

    def point(self, name: str, xy_m: np.ndarray) -> None:
        """A point on the ground (``court/points/<name>``)."""
        point = scene.on_ground(np.asarray(xy_m, dtype=float)[:2][None], 0.05)
        colour = scene.PATH_RGB.get(name, scene.OTHER_RGB)
        self._rec.log(
            f"court/points/{name}", rr.Points3D(point, colors=colour, radii=scene.POINT_UI)
        )

    def outlines(self, name: str, outlines_m: list[np.ndarray]) -> None:
        """Closed outlines on the ground (``court/outlines/<name>``), replacing the last ones."""
        strips = []
        for outline in outlines_m:
            xy = np.asarray(outline, dtype=float).reshape(-1, 2)
            strips.append(scene.on_ground(np.vstack([xy, xy[:1]]), 0.04))
        colour = scene.PATH_RGB.get(name, scene.OTHER_RGB)
        self._rec.log(
            f"court/outlines/{name}", rr.LineStrips3D(strips, colors=colour, radii=scene.PATH_UI)
        )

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
        """A number over time, in its unit's folder (``series/<unit>/...``)."""
        entity = scalar_entity(name)
        if entity not in self._series:  # its line's colour and name, once
            self.units.add(scalar_unit(name))
            self._rec.log(entity, scene.series_style(entity), static=True)
            self._series.add(entity)
        self._rec.log(entity, rr.Scalars(float(value)))

    def text(self, message: str, level: Level = Level.INFO) -> None:
        """A log line (``log``), with its level."""
        self._rec.log("log", rr.TextLog(message, level=LEVELS[level]))

    def state(self, name: str, value: str) -> None:
        """A state's new value as a log line (``log/<name>``), when it changes."""
        if self._states.get(name) == value:
            return
        self._states[name] = value
        name = name.strip("/")
        self._rec.log(f"log/{name}", rr.TextLog(f"{name}: {value}", level=LEVELS[Level.INFO]))

    # --- the file ----------------------------------------------------------------------------

    def close(self, keep: bool = True) -> None:
        """Flush and close the recording; it becomes ``path`` (``keep``) or is thrown away."""
        if self._closed:
            return
        self._closed = True
        if keep:  # the layout again, with a view for each unit that was logged
            self._rec.send_blueprint(blueprint(self.units or DEFAULT_UNITS), make_default=True)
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
