"""What the rerun recording draws, as rerun archetypes: the court, the robot, and their styles.

Pure functions of ``ballbot.geometry`` and the Brief's colours (no recording stream): the court's
surface (run-off, court, painted lines) as flat meshes, the net, the robot's footprint in its own
frame, a camera's frustum. Sizes that must read at court scale (a 37 m view: about 25 pixels a
metre) are in the viewer's UI points (rerun's negative radii), not metres: a 5 cm line or a
6.7 cm ball drawn to scale is a pixel or less there.
"""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

import ballbot.transcendental as tm
from ballbot.court_raster import SurfaceColours
from ballbot.geometry import Court, Robot, regulation_ball

# Radii in UI points (rerun reads a negative radius as UI points, whatever the zoom).
LINE_UI = rr.components.Radius.ui_points(1.1)
PATH_UI = rr.components.Radius.ui_points(1.5)
TRAIL_UI = rr.components.Radius.ui_points(1.0)
BALL_UI = rr.components.Radius.ui_points(5.0)
POINT_UI = rr.components.Radius.ui_points(4.0)
PARTICLE_UI = (1.5, 4.5)  # UI points for the lightest and the heaviest particle

BODY_HEIGHT_M = 0.12  # the footprint box's height (the chassis and the pickup's hood)
ARROW_M = 0.6  # the heading arrow drawn on each pose, from the rear axle
FRUSTUM_M = 0.8  # how far the camera frusta reach (the image plane's distance)
FRUSTUM_RGB = (235, 235, 235)  # light, apart from the poses' colours
BALL_HEIGHT_M = regulation_ball().radius_m  # a ball given on the ground (K, 2) sits on it
LINE_RGB = (250, 250, 250)
NET_RGB = (35, 35, 40)
NET_TAPE_RGB = (245, 245, 245)

# The footprint box per pose: truth solid, estimates as outlines in their colour.
POSE_RGB = {
    "truth": (40, 220, 90),
    "mcl": (255, 140, 0),
    "odometry": (200, 80, 230),
}
BALL_RGB = {
    "truth": (255, 240, 0),  # optic yellow
    "tracked": (0, 220, 255),
    "target": (255, 60, 60),
}
SERIES_RGB = {**POSE_RGB, "command": (60, 140, 255)}  # a scalar's line by its last name
FENCE_RGB = (150, 150, 150)
PATH_RGB = {"plan": (60, 140, 255), "lookahead": (255, 40, 40), "obstacles": (255, 140, 0)}
OTHER_RGB = (0, 160, 255)


def rgb8(rgb: tuple[float, float, float]) -> tuple[int, int, int]:
    """A colour in [0, 1] as uint8 RGB."""
    r, g, b = (round(255.0 * min(max(c, 0.0), 1.0)) for c in rgb)
    return r, g, b


def quad_mesh(
    rectangles: list[tuple[float, float, float, float]],
    colours: list[tuple[int, int, int]],
    z_m: list[float],
) -> rr.Mesh3D:
    """Flat axis-aligned rectangles (x0, x1, y0, y1) on the ground, one colour each, facing up.

    Each is lifted to its ``z_m`` so the layers (run-off, court) do not fight for depth.
    """
    vertices, triangles, vertex_colours = [], [], []
    for k, ((x0, x1, y0, y1), colour, z) in enumerate(zip(rectangles, colours, z_m, strict=True)):
        vertices += [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]
        triangles += [[4 * k, 4 * k + 1, 4 * k + 2], [4 * k, 4 * k + 2, 4 * k + 3]]
        vertex_colours += [colour] * 4
    return rr.Mesh3D(
        vertex_positions=np.array(vertices, dtype=np.float32),
        triangle_indices=np.array(triangles, dtype=np.uint32),
        vertex_normals=np.tile(np.array([0.0, 0.0, 1.0], dtype=np.float32), (len(vertices), 1)),
        vertex_colors=np.array(vertex_colours, dtype=np.uint8),
    )


def surface_mesh(court: Court, colours: SurfaceColours) -> rr.Mesh3D:
    """The run-off (to the fence line) and the doubles court on top of it, in their colours."""
    fx, fy = court.area_half_extent_m
    hx, hy = court.half_length_m, court.doubles_width_m / 2.0
    return quad_mesh(
        [(-fx, fx, -fy, fy), (-hx, hx, -hy, hy)],
        [rgb8(colours.runoff_rgb), rgb8(colours.court_rgb)],
        [-0.004, -0.002],
    )


def fence_strip(court: Court) -> rr.LineStrips3D:
    """The fence line: the edge of the run-off."""
    fx, fy = court.area_half_extent_m
    corners = np.array([[-fx, -fy], [fx, -fy], [fx, fy], [-fx, fy], [-fx, -fy]])
    return rr.LineStrips3D(
        [on_ground(corners, 0.0)], colors=FENCE_RGB, radii=rr.components.Radius.ui_points(1.0)
    )


def series_style(entity: str) -> rr.SeriesLines:
    """A scalar's line: coloured by its last name where that is a pose's (truth, mcl, ...)."""
    leaf = entity.rsplit("/", 1)[-1]
    return rr.SeriesLines(colors=SERIES_RGB.get(leaf), names=leaf, widths=1.5)


def line_segments(court: Court) -> np.ndarray:
    """The painted lines' centrelines, (L, 2, 2): each line's (start, end), x_m, y_m."""
    return np.array([[line.start_m, line.end_m] for line in court.lines], dtype=float)


def net_mesh(court: Court) -> rr.Mesh3D:
    """The net as a dark vertical sheet from the ground to its cable, sagging at the centre."""
    y, post, centre = court.post_y_m, court.net_height_posts_m, court.net_height_centre_m
    vertices = np.array(
        [[0.0, -y, 0.0], [0.0, 0.0, 0.0], [0.0, y, 0.0], [0.0, -y, post], [0.0, 0.0, centre]]
        + [[0.0, y, post]],
        dtype=np.float32,
    )
    triangles = np.array([[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]], dtype=np.uint32)
    normals = np.tile(np.array([1.0, 0.0, 0.0], dtype=np.float32), (len(vertices), 1))
    return rr.Mesh3D(
        vertex_positions=vertices,
        triangle_indices=triangles,
        vertex_normals=normals,
        vertex_colors=np.tile(np.array(NET_RGB, dtype=np.uint8), (len(vertices), 1)),
        face_rendering=rr.components.MeshFaceRendering.DoubleSided,
    )


def net_strips(court: Court) -> list[np.ndarray]:
    """The net's outline: the taped top cable, the posts."""
    y, post, centre = court.post_y_m, court.net_height_posts_m, court.net_height_centre_m
    return [
        np.array([[0.0, -y, post], [0.0, 0.0, centre], [0.0, y, post]]),
        np.array([[0.0, -y, 0.0], [0.0, -y, post]]),
        np.array([[0.0, y, 0.0], [0.0, y, post]]),
    ]


def footprint_box(robot: Robot, name: str) -> rr.Boxes3D:
    """The robot's footprint (``Robot.footprint_m``) as a box in the robot frame.

    Truth is drawn solid, estimates as outlines, each in its colour (``POSE_RGB``).
    """
    x_rear, x_front, half_width = robot.footprint_m
    fill = (
        rr.components.FillMode.Solid if name == "truth" else rr.components.FillMode.MajorWireframe
    )
    return rr.Boxes3D(
        centers=[[(x_rear + x_front) / 2.0, 0.0, BODY_HEIGHT_M / 2.0]],
        half_sizes=[[(x_front - x_rear) / 2.0, half_width, BODY_HEIGHT_M / 2.0]],
        colors=POSE_RGB.get(name, OTHER_RGB),
        radii=rr.components.Radius.ui_points(1.5),
        fill_mode=fill,
    )


def heading_arrow(name: str) -> rr.Arrows3D:
    """The pose's heading, an arrow along the robot's x axis from the rear axle."""
    return rr.Arrows3D(
        origins=[[0.0, 0.0, BODY_HEIGHT_M + 0.02]],
        vectors=[[ARROW_M, 0.0, 0.0]],
        colors=POSE_RGB.get(name, OTHER_RGB),
        radii=rr.components.Radius.ui_points(2.0),
    )


def pose_transform(pose: np.ndarray) -> rr.Transform3D:
    """The robot frame in the court frame for a pose (3,): x_m, y_m, theta_rad."""
    x, y, theta = (float(v) for v in np.asarray(pose, dtype=float)[:3])
    return rr.Transform3D(
        translation=[x, y, 0.0], rotation=rr.RotationAxisAngle(axis=[0, 0, 1], radians=theta)
    )


def camera_transform(T_robot_from_camera: np.ndarray) -> rr.Transform3D:
    """A camera's optical frame (OpenCV: x right, y down, z forward) in the robot frame."""
    t = np.asarray(T_robot_from_camera, dtype=float)
    return rr.Transform3D(translation=t[:3, 3], mat3x3=t[:3, :3])


def frustum(camera_matrix: np.ndarray, width_px: int, height_px: int) -> rr.Pinhole:
    """A camera's pinhole, drawn by the 3D view as its frustum ``FRUSTUM_M`` long."""
    return rr.Pinhole(
        image_from_camera=np.asarray(camera_matrix, dtype=float),
        resolution=[width_px, height_px],
        camera_xyz=rr.ViewCoordinates.RDF,
        image_plane_distance=FRUSTUM_M,
        color=FRUSTUM_RGB,
        line_width=rr.components.Radius.ui_points(1.0),
    )


def weight_colours(weights: np.ndarray) -> np.ndarray:
    """(N, 3) uint8: dark blue for the lightest particles through to yellow for the heaviest."""
    s = relative_weights(weights)[:, None]
    low, high = np.array([30, 40, 120]), np.array([255, 230, 40])
    return (low + s * (high - low)).astype(np.uint8)


def relative_weights(weights: np.ndarray) -> np.ndarray:
    """(N,) in [0, 1]: the square root of each weight over the heaviest (0 for an empty set)."""
    w = np.asarray(weights, dtype=float)
    top = w.max() if len(w) and w.max() > 0 else 1.0
    return np.sqrt(np.clip(w / top, 0.0, 1.0))


def particle_radii(weights: np.ndarray) -> np.ndarray:
    """(N,) radii in UI points (negative, rerun's convention), growing with the weight."""
    low, high = PARTICLE_UI
    return -(low + (high - low) * relative_weights(weights))


def ellipse_points(centre: np.ndarray, covariance: np.ndarray, sigmas: float = 2.0) -> np.ndarray:
    """(33, 3) points of the ``sigmas`` ellipse of a 2x2 position covariance, on the ground."""
    values, vectors = np.linalg.eigh(np.asarray(covariance, dtype=float)[:2, :2])
    axes = vectors * (sigmas * np.sqrt(np.maximum(values, 0.0)))
    angle = np.linspace(0.0, 2.0 * math.pi, 33)
    xy = centre[:2] + np.column_stack([tm.cos(angle), tm.sin(angle)]) @ axes.T
    return np.column_stack([xy, np.full(len(xy), 0.03)])


def on_ground(xy_m: np.ndarray, z_m: float) -> np.ndarray:
    """(K, 3) points from (K, 2) or (K, 3) ones: (K, 2) are lifted to ``z_m``."""
    p = np.asarray(xy_m, dtype=float)
    p = p.reshape(-1, p.shape[-1]) if p.size else np.zeros((0, 2))
    if p.shape[1] >= 3:
        return p[:, :3]
    return np.column_stack([p[:, :2], np.full(len(p), z_m)])
