"""Framing of the video and the plots: the box everything in a run occupies, and the camera that frames it.

:func:`scene_extent` bounds the base, the body at every recorded step, the obstacles, the plan
followed and the goal; :func:`frame_camera` places the model's camera ``top`` on that box in one of
:data:`VIEWS`: ``top`` (the default) looks straight down with an orthographic projection, so
that what touches in the frame touches in the plane; ``oblique`` is a perspective camera tilted
:data:`OBLIQUE_TILT` from the vertical, which shows the obstacles as cylinders (their tops then
seem to overlap a body passing close by).

Documentation: *Running scenarios* (``docs/running.md``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tenseg_sim.errors import UnknownNameError
from tenseg_sim.outputs.summary import followed_plan
from tenseg_sim.robot import geometry

#: Extra margin around the scene in the video and plots, as a fraction of its size.
FRAME_PAD = 0.06
#: Further margin of the video on each side, as a fraction of the box's larger side: with
#: :data:`FRAME_PAD`, about a tenth of the frame, clear of the overlay in the top left corner.
VIDEO_MARGIN = 0.06
#: Camera views of the video.
VIEWS = ("top", "oblique")
#: Vertical field of view of the ``oblique`` camera [deg].
FOVY = 45.0
#: Tilt of the ``oblique`` camera from the vertical, looking towards +y [deg].
OBLIQUE_TILT = 35.0


def scene_points(results: Sequence) -> np.ndarray:
    """Points of everything that appears during the runs, shape (k, 2) [m].

    That is the base, every body triangle at every recorded step, the obstacles (their bounding
    boxes), the plans the runs followed (:func:`~tenseg_sim.outputs.summary.followed_plan`) and the goal.

    Args:
        results: :class:`~tenseg_sim.sim.simulation.RunResult` objects (of one scenario or several).
    """
    points = [np.zeros((1, 2))]
    for result in results:
        sc, r = result.scenario, result.scenario.robot
        points += [geometry.triangles(q, r.a, r.b).reshape(-1, 2) for q in result.trajectory.arrays()["q"]]
        points += [followed_plan(result)[0], np.atleast_2d(sc.goal)]
        points += [np.asarray(ob.center) + ob.radius * np.array([[1.0, 1.0], [-1.0, -1.0]]) for ob in sc.obstacles]
    return np.vstack(points)


def padded_box(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Corners ``(lo, hi)`` of the bounding box of ``points`` [m], padded by :data:`FRAME_PAD` of its size + 1 cm."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = FRAME_PAD * float(np.max(hi - lo)) + 0.01
    return lo - pad, hi + pad


def scene_extent(results: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """The padded bounding box (:func:`padded_box`) of the runs' :func:`scene_points` [m]."""
    return padded_box(scene_points(results))


def check_view(view: str) -> None:
    """Raise unless ``view`` is one of :data:`VIEWS`.

    Raises:
        UnknownNameError: Naming the views.
    """
    if view not in VIEWS:
        raise UnknownNameError("view", view, list(VIEWS))


def frame_camera(model, lo: np.ndarray, hi: np.ndarray, aspect: float, view: str = "top") -> None:
    """Place the model's camera ``top`` so that the box ``lo``-``hi`` [m] fills the frame.

    The box is widened by :data:`VIDEO_MARGIN` first.

    Args:
        model: Compiled model (changed in place).
        lo: Lower-left corner of the box [m].
        hi: Upper-right corner [m].
        aspect: Frame width over height.
        view: One of :data:`VIEWS`.

    Raises:
        UnknownNameError: An unknown ``view``.
    """
    import mujoco  # not at import: tenseg_sim.outputs.render must come first (MUJOCO_GL)

    from tenseg_sim.sim.model import OBSTACLE_HEIGHT

    check_view(view)
    cam = model.camera("top").id
    grow = VIDEO_MARGIN * float(np.max(hi - lo))
    lo, hi = lo - grow, hi + grow
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    if view == "top":
        model.cam_projection[cam] = mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC
        model.cam_quat[cam] = [1.0, 0.0, 0.0, 0.0]
        model.cam_pos[cam] = [centre[0], centre[1], 1.0 + OBSTACLE_HEIGHT]
        model.cam_fovy[cam] = 2.0 * max(half[1], half[0] / aspect)  # orthographic: the frame height [m]
        return
    tilt = np.radians(OBLIQUE_TILT)
    model.cam_projection[cam] = mujoco.mjtProjection.mjPROJ_PERSPECTIVE
    model.cam_quat[cam] = [np.cos(tilt / 2), np.sin(tilt / 2), 0.0, 0.0]  # about x: looks towards +y, down
    model.cam_pos[cam] = [*centre, 0.0] + _oblique_distance(lo, hi, aspect, tilt, OBSTACLE_HEIGHT) * np.array(
        [0.0, -np.sin(tilt), np.cos(tilt)])
    model.cam_fovy[cam] = FOVY


def _oblique_distance(lo: np.ndarray, hi: np.ndarray, aspect: float, tilt: float, height: float) -> float:
    """Distance from the box's centre of a camera tilted by ``tilt`` [rad] that sees the whole box [m].

    The box is taken from the floor to the obstacles' tops (``height`` [m] apart); a corner at ``(x, y, z)`` from the
    centre in camera axes is in frame where ``|y| <= t (d - z)`` and ``|x| <= aspect t (d - z)``,
    ``t = tan(FOVY / 2)``.
    """
    right, up = np.array([1.0, 0.0, 0.0]), np.array([0.0, np.cos(tilt), np.sin(tilt)])
    back = np.array([0.0, -np.sin(tilt), np.cos(tilt)])
    centre, t = 0.5 * (lo + hi), np.tan(np.radians(FOVY) / 2)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (-height / 2, height / 2)]) - [*centre, 0.0]
    need = np.maximum(np.abs(corners @ up) / t, np.abs(corners @ right) / (aspect * t)) + corners @ back
    return float(need.max())
