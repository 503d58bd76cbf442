"""The video of a spatial run: a three-quarter perspective view, fixed or orbiting, from the recorded trajectory.

The camera looks at the centre of everything that appears during the run (the base, the body at
every record, the obstacles, the plan, the goal) from :data:`ELEVATION` above the horizon, far
enough back that all of it stays in frame from every azimuth it takes: ``oblique`` holds the
azimuth :data:`AZIMUTH`, ``orbit`` turns it by :data:`ORBIT` over the run so that the motion out
of any one plane shows. The plan (black) and the executed end-effector trail (red) are drawn in 3D,
with the goal (red sphere) and the planar video's overlay (time, distance to the goal, status).

Documentation: *The spatial manipulator* (``docs/spatial.md``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tenseg_sim.errors import UnknownNameError
from tenseg_sim.outputs.render import PLAN_RGBA, TRAIL_RGBA, Panel, render_model, render_panels
from tenseg_sim.robot import spatial_body

#: Camera views of the spatial video.
VIEWS = ("oblique", "orbit")
#: Azimuth of the ``oblique`` view, and where the orbit starts [deg] (MuJoCo's: 90 looks along +y).
AZIMUTH = 135.0
#: Elevation of the camera [deg] (negative: from above).
ELEVATION = -25.0
#: Azimuth the ``orbit`` view turns through over the run [deg].
ORBIT = 90.0
#: Vertical field of view MuJoCo's free camera uses [deg].
FOVY = 45.0


def check_view(view: str) -> None:
    """Raise unless ``view`` is one of :data:`VIEWS`.

    Raises:
        UnknownNameError: Naming the views.
    """
    if view not in VIEWS:
        raise UnknownNameError("view", view, list(VIEWS))


def scene_points(result) -> np.ndarray:
    """Everything that appears during the run, shape (k, 3) [m] (capsule obstacles by their end spheres' boxes)."""
    sc, r = result.scenario, result.scenario.robot
    tr = result.trajectory.arrays()
    points = [np.zeros((1, 3)), result.planned, np.atleast_2d(sc.goal)]
    points += [spatial_body.triangles(q, r.a, r.b).reshape(-1, 3) for q in tr["q"][:: max(1, len(tr["q"]) // 50)]]
    box = np.array([[1.0, 1.0, 1.0], [-1.0, -1.0, -1.0]])
    for start, end, radius in zip(*sc.arrays(), strict=True):
        points += [start + radius * box, end + radius * box]
    return np.vstack(points)


def _decorate(scene, path: np.ndarray, goal: np.ndarray, trail: np.ndarray) -> None:
    """The plan, the trail and the goal as scene geoms (lines: their width is in pixels)."""
    import mujoco

    def add(kind, size, pos, rgba):
        if scene.ngeom >= scene.maxgeom:
            return None
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, kind, np.asarray(size, float), np.asarray(pos, float), np.eye(3).ravel(),
                            np.asarray(rgba, np.float32))
        scene.ngeom += 1
        return g

    for points, rgba in ((path, PLAN_RGBA), (trail, TRAIL_RGBA)):
        for a, b in zip(points[:-1], points[1:], strict=True):
            g = add(mujoco.mjtGeom.mjGEOM_LINE, [2.0, 0, 0], a, rgba)
            if g is not None:
                mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, 2.0, a, b)
    add(mujoco.mjtGeom.mjGEOM_SPHERE, [0.015, 0, 0], goal, [0.9, 0.1, 0.1, 1.0])


def camera(points: np.ndarray, aspect: float):
    """A free ``mujoco.MjvCamera`` at :data:`AZIMUTH` that keeps ``points`` in frame from any azimuth."""
    import mujoco

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius = float(np.linalg.norm(points - centre, axis=1).max()) * 1.05
    half = np.radians(FOVY) / 2
    cam.lookat[:] = centre
    cam.distance = radius / np.sin(min(half, np.arctan(aspect * np.tan(half))))
    cam.azimuth, cam.elevation = AZIMUTH, ELEVATION
    return cam


class SpatialPanel(Panel):
    """One spatial run in its part of the frame: a free camera shared by the panels, the plan and trail in 3D.

    Args:
        result: The run.
        label: Its name in the overlay, or ``None``.
        cam: The ``mujoco.MjvCamera`` (:func:`camera`).
        orbit: Turn it by :data:`ORBIT` over the video.
    """

    def __init__(self, result, label: str | None, cam, orbit: bool) -> None:
        super().__init__(result, label, result.planned)
        self.cam, self.orbit = cam, orbit

    def camera(self, share: float):
        """The free camera, turned by ``share`` of :data:`ORBIT` when orbiting."""
        self.cam.azimuth = AZIMUTH + ORBIT * share * self.orbit
        return self.cam

    def decorate(self, scene, trail: np.ndarray) -> None:
        """The plan, the trail and the goal in 3D."""
        _decorate(scene, self.path, self.goal, trail)


def render_runs(results, out: str | Path, labels=None, width: int = 640, height: int = 480, fps: int = 30,
                progress: bool = True, view: str = "oblique") -> int:
    """Render spatial runs of one scenario side by side into one MP4, one camera for all (each panel ``width`` wide).

    Args:
        results: :class:`~tenseg_sim.sim.spatial_simulation.SpatialRunResult` objects of one scenario.
        out: MP4 file to write.
        labels: A name per panel (in its overlay), or ``None``.
        width: Panel width [px] (even).
        height: Frame height [px] (even).
        fps: Frames per second.
        progress: Show a progress bar.
        view: ``oblique`` (a fixed three-quarter view) or ``orbit`` (:data:`VIEWS`).

    Returns:
        Number of frames written.

    Raises:
        RenderError: No offscreen OpenGL backend works.
        UnknownNameError: An unknown ``view``.
    """
    check_view(view)
    model = render_model(results[0].spec)
    cam = camera(np.vstack([scene_points(r) for r in results]), width / height)
    panels = [SpatialPanel(r, None if labels is None else labels[k], cam, view == "orbit")
              for k, r in enumerate(results)]
    return render_panels(model, panels, out, width, height, fps, progress)


def render_video(result, out: str | Path, width: int = 640, height: int = 480, fps: int = 30,
                 progress: bool = True, view: str = "oblique") -> int:
    """Render a :class:`~tenseg_sim.sim.spatial_simulation.SpatialRunResult` to an MP4 (:func:`render_runs`)."""
    return render_runs([result], out, None, width, height, fps, progress, view)
