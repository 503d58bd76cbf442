"""Offscreen rendering of a recorded run to MP4 (after the run, so video never slows control).

Backend: unless the user set ``MUJOCO_GL``, :func:`select_backend` (called on
``import tenseg_sim``) picks ``egl`` when libEGL is installed, else ``osmesa``
when libOSMesa is. MuJoCo reads ``MUJOCO_GL`` when it is imported, so a script
must import tenseg_sim before mujoco (or set the variable itself); otherwise
rendering raises :class:`RenderError` saying so. Shadows, reflections, the
skybox and multisampling are off and round shapes are tessellated more
coarsely (together about 5x faster on a software renderer such as Mesa's
llvmpipe).
"""

from __future__ import annotations

import ctypes.util
import os
import queue
import threading
from pathlib import Path

import numpy as np

from tenseg_sim.errors import RenderError

INSTALL_HINT = ("install EGL (Debian: apt-get install libegl1 libegl-mesa0) or OSMesa "
                "(apt-get install libosmesa6, then MUJOCO_GL=osmesa)")


def select_backend() -> str | None:
    """Set ``MUJOCO_GL`` to the first available offscreen backend unless already set."""
    if "MUJOCO_GL" not in os.environ:
        for backend, library in (("egl", "EGL"), ("osmesa", "OSMesa")):
            if ctypes.util.find_library(library):
                os.environ["MUJOCO_GL"] = backend
                break
    return os.environ.get("MUJOCO_GL")


def _renderer(model, width: int, height: int):
    import mujoco
    from mujoco.rendering.classic import gl_context

    wanted, loaded = os.environ.get("MUJOCO_GL", ""), getattr(gl_context, "_MUJOCO_GL", None)
    if loaded is not None and loaded != wanted.lower().strip():
        raise RenderError(f"mujoco was imported with MUJOCO_GL={loaded!r} before tenseg_sim chose {wanted!r}; "
                          "import tenseg_sim before mujoco, or set MUJOCO_GL before starting Python")
    try:
        renderer = mujoco.Renderer(model, height=height, width=width, max_geom=20000)
    except Exception as exc:  # noqa: BLE001 - any GL failure means the same thing to the user
        raise RenderError(f"no offscreen OpenGL context (MUJOCO_GL={wanted!r}: {exc}); {INSTALL_HINT}") from None
    for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_SKYBOX):
        renderer.scene.flags[flag] = False
    return renderer


def _decorate(scene, path: np.ndarray, goal: np.ndarray, trail: np.ndarray) -> None:
    """Planned path (orange), executed end-effector trail (red) and goal (red sphere)."""
    import mujoco

    def add(kind, size, pos, rgba):
        if scene.ngeom >= scene.maxgeom:
            return None
        g = scene.geoms[scene.ngeom]
        pos3 = np.append(np.asarray(pos, float)[:2], 0.006)
        mujoco.mjv_initGeom(g, kind, np.asarray(size, float), pos3, np.eye(3).ravel(),
                            np.asarray(rgba, np.float32))
        scene.ngeom += 1
        return g

    def polyline(points, width, rgba):  # line primitives: width in pixels, far cheaper than capsules
        for a, b in zip(points[:-1], points[1:], strict=True):
            g = add(mujoco.mjtGeom.mjGEOM_LINE, [width, 0, 0], a, rgba)
            if g is not None:
                mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, width, np.append(a, 0.006), np.append(b, 0.006))

    polyline(path, 3.0, [1.0, 0.55, 0.0, 1.0])
    if len(trail) > 1:
        polyline(trail, 2.0, [0.85, 0.1, 0.1, 1.0])
    add(mujoco.mjtGeom.mjGEOM_SPHERE, [0.015, 0, 0], goal, [0.9, 0.1, 0.1, 1.0])


def _encode(frames: queue.Queue, writer) -> None:
    while (frame := frames.get()) is not None:
        writer.append_data(frame)


def render_model(spec):
    """Compile ``spec`` for rendering: no multisampling, coarser round shapes (2-3x faster on llvmpipe)."""
    model = spec.compile()
    model.vis.quality.offsamples = 0
    model.vis.quality.numslices, model.vis.quality.numstacks = 12, 6
    return model


def frame_times(t_end: float, fps: int) -> np.ndarray:
    """Times of the video frames [s]."""
    return np.arange(0.0, t_end + 1e-9, 1.0 / fps)


def render_video(result, out: str | Path, width: int = 640, height: int = 480, fps: int = 30,
                 progress: bool = True) -> int:
    """Render a :class:`~tenseg_sim.simulation.RunResult` to an MP4 from its recorded trajectory.

    Args:
        result: The run.
        out: MP4 file to write.
        width: Frame width [px] (even).
        height: Frame height [px] (even).
        fps: Frames per second.
        progress: Show a progress bar.

    Returns:
        Number of frames written.

    Raises:
        RenderError: No offscreen OpenGL backend works.
    """
    import imageio.v2 as imageio
    import mujoco
    from tqdm import tqdm

    tr = result.trajectory.arrays()
    model = render_model(result.spec)
    data = mujoco.MjData(model)
    renderer = _renderer(model, width, height)
    path = result.path.waypoints[:: max(1, len(result.path.waypoints) // 60)]
    times = frame_times(tr["t"][-1], fps)
    index = np.clip(np.searchsorted(tr["t"], times, side="right") - 1, 0, len(tr["t"]) - 1)
    goal = np.asarray(result.scenario.goal)
    frames: queue.Queue = queue.Queue(maxsize=8)
    with imageio.get_writer(str(out), fps=fps, codec="libx264", macro_block_size=2, quality=7,
                            ffmpeg_params=["-preset", "ultrafast"]) as writer:
        encoder = threading.Thread(target=_encode, args=(frames, writer))  # overlaps encoding and rendering
        encoder.start()
        try:
            for i in tqdm(index, desc="render", unit="frame", disable=not progress, leave=False, mininterval=1.0):
                data.qpos[:] = tr["q"][i]
                mujoco.mj_forward(model, data)
                renderer.update_scene(data, camera="top")
                _decorate(renderer.scene, path, goal, tr["ee"][: i + 1 : max(1, (i + 1) // 60)])
                frames.put(renderer.render())
        finally:
            frames.put(None)
            encoder.join()
            renderer.close()
    return len(index)
