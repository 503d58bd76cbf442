"""Offscreen rendering of recorded runs to MP4 (after the run, so video never slows control).

:func:`render_video` draws a recorded run; the camera frames everything that appears during the
run (:mod:`tenseg_sim.outputs.camera`; by default straight down, orthographic), the plan the run
followed is drawn in black, the executed end-effector trail in red, and each frame carries an
overlay with the time, the distance to the goal and the status. Shadows, reflections and multisampling are off (about
5x faster on a software renderer). Backend: unless ``MUJOCO_GL`` is set, :func:`select_backend`
(called on ``import tenseg_sim``) picks ``egl`` when libEGL is installed, else ``osmesa``; where
the named backend's library is missing it sets ``MUJOCO_GL=disable``, so everything but rendering
works, and rendering raises :class:`RenderError` naming the packages to install
(:func:`check_backend`). MuJoCo reads ``MUJOCO_GL`` on import: import tenseg_sim before mujoco.

More: the documentation's *Running scenarios* page (``docs/running.md``).
"""

from __future__ import annotations

import ctypes.util
import os
import queue
import threading
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from tenseg_sim.errors import RenderError
from tenseg_sim.outputs.camera import check_view, frame_camera, scene_extent
from tenseg_sim.outputs.summary import followed_plan, outcome

#: Offscreen backends: MUJOCO_GL value -> (library name for ctypes.util.find_library, Debian packages).
BACKENDS = {"egl": ("EGL", "libegl1 libegl-mesa0"), "osmesa": ("OSMesa", "libosmesa6")}
INSTALL_HINT = ("install EGL (Debian: apt-get install libegl1 libegl-mesa0) or OSMesa "
                "(apt-get install libosmesa6, then MUJOCO_GL=osmesa)")
#: Why rendering cannot work in this process (set by :func:`select_backend`), or ``None``.
_backend_problem: str | None = None
#: Colours of the drawn-in paths: the plan the reference followed, and the executed end-effector trail
#: (RGBA; the springs are orange, the body blue).
PLAN_RGBA, TRAIL_RGBA = (0.1, 0.1, 0.1, 1.0), (0.85, 0.1, 0.1, 1.0)


def select_backend() -> str | None:
    """Set ``MUJOCO_GL`` to the first available offscreen backend unless already set.

    A user's ``MUJOCO_GL=egl`` or ``osmesa`` whose library is missing becomes ``disable`` (mujoco
    then imports without OpenGL) and the problem is kept for :func:`check_backend`.

    Returns:
        The value of ``MUJOCO_GL`` now set (``None`` if no offscreen library was found).
    """
    global _backend_problem
    wanted = os.environ.get("MUJOCO_GL", "").lower().strip()
    if not wanted:
        for backend, (library, _) in BACKENDS.items():
            if ctypes.util.find_library(library):
                os.environ["MUJOCO_GL"] = backend
                break
    elif wanted in BACKENDS and not ctypes.util.find_library(BACKENDS[wanted][0]):
        library, packages = BACKENDS[wanted]
        _backend_problem = (f"MUJOCO_GL={wanted} but lib{library} is not installed; install it (Debian: apt-get "
                            f"install {packages}), or pick another backend (unset MUJOCO_GL to choose one), or "
                            "skip the video (--no-video)")
        os.environ["MUJOCO_GL"] = "disable"
    return os.environ.get("MUJOCO_GL")


def check_backend() -> None:
    """Raise now if rendering cannot work (call before a long run that ends in a video).

    Raises:
        RenderError: ``MUJOCO_GL`` names a backend whose library is not installed.
    """
    if _backend_problem is not None:
        raise RenderError(_backend_problem)


def offscreen_renderer(model, width: int, height: int):
    """A ``mujoco.Renderer`` of ``model`` without shadows, reflections and skybox.

    Raises:
        RenderError: No offscreen OpenGL context.
    """
    import mujoco
    from mujoco.rendering.classic import gl_context

    check_backend()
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
    """The plan (:data:`PLAN_RGBA`), the executed end-effector trail (:data:`TRAIL_RGBA`) and the goal (red sphere)."""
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

    polyline(path, 2.0, PLAN_RGBA)
    if len(trail) > 1:
        polyline(trail, 2.0, TRAIL_RGBA)
    add(mujoco.mjtGeom.mjGEOM_SPHERE, [0.015, 0, 0], goal, [0.9, 0.1, 0.1, 1.0])


class Overlay:
    """Dark text in a light box at the top left of a frame.

    Each character is drawn once with Pillow's built-in font and kept as a mask; a frame's text is
    composed from those masks (about 0.3 ms a frame at 640x480, a third of drawing it anew).
    """

    def __init__(self, height: int) -> None:
        from PIL import ImageFont

        self.size = max(10, height // 34)
        try:
            self.font = ImageFont.load_default(size=self.size)
        except (TypeError, OSError, ImportError):  # Pillow without FreeType: the fixed bitmap font
            self.font = ImageFont.load_default()
        self.line = int(1.35 * self.size)
        self._glyphs: dict[str, tuple[np.ndarray, float]] = {}
        self._lines: dict[str, np.ndarray] = {}

    def _glyph(self, char: str) -> tuple[np.ndarray, float]:
        """Coverage of one character, shape (line height, width), values 0 to 1, and its advance [px]."""
        if char not in self._glyphs:
            from PIL import Image, ImageDraw

            advance = self.font.getlength(char)
            image = Image.new("L", (int(np.ceil(advance)) + 2, self.line))
            ImageDraw.Draw(image).text((0, 0), char, fill=255, font=self.font)
            self._glyphs[char] = (np.asarray(image, np.float32) / 255.0, advance)
        return self._glyphs[char]

    def _mask(self, text: str) -> np.ndarray:
        """Coverage of a line of text, shape (line height, width) (the last few lines are kept)."""
        if text in self._lines:
            return self._lines[text]
        if len(self._lines) > 64:
            self._lines.clear()
        glyphs = [self._glyph(c) for c in text]
        starts = np.round(np.cumsum([0.0] + [adv for _, adv in glyphs[:-1]])).astype(int)
        mask = np.zeros((self.line, int(starts[-1]) + glyphs[-1][0].shape[1]), np.float32)
        for x, (glyph, _) in zip(starts, glyphs, strict=True):
            np.maximum(mask[:, x:x + glyph.shape[1]], glyph, out=mask[:, x:x + glyph.shape[1]])
        self._lines[text] = mask
        return mask

    def draw(self, frame: np.ndarray, lines: Sequence[str]) -> np.ndarray:
        """Draw ``lines`` onto ``frame`` (an RGB uint8 array, changed in place); returns it."""
        masks = [self._mask(line) for line in lines if line]
        pad = self.size // 2
        h = min(frame.shape[0], len(masks) * self.line + pad)
        w = min(frame.shape[1], max(m.shape[1] for m in masks) + 2 * pad)
        box = frame[:h, :w]
        np.add(box // 3, 170, out=box, casting="unsafe")  # lighten to 2/3 white
        for k, mask in enumerate(masks):
            y = pad // 2 + k * self.line
            region = box[y:y + self.line, pad:pad + mask.shape[1]]
            cover = mask[:region.shape[0], :region.shape[1], None]
            region[:] = (region * (1.0 - cover) + 20.0 * cover).astype(np.uint8)
        return frame


def status_lines(tr: dict, metrics: dict, goal: np.ndarray, i: int, label: str | None = None) -> list[str]:
    """Overlay text of record ``i`` of a run: time, distance to the goal, status.

    The status is ``running`` (``in contact`` while MuJoCo measures a negative clearance) until
    the loop ends, then, through the hold, the outcome (success, or why it stopped).

    Args:
        tr: The run's trajectory arrays (:meth:`~tenseg_sim.sim.recorder.Trajectory.arrays`).
        metrics: Its metrics.
        goal: The goal [m].
        i: Record index.
        label: Name shown first (side-by-side videos), or ``None``.
    """
    dist = float(np.linalg.norm(tr["ee"][i] - goal))
    if i >= int(np.count_nonzero(tr["phase"] == "loop")) - 1:  # from the loop's last row on: the hold
        status = outcome(metrics)
    else:
        status = "in contact" if tr["clearance"][i] <= 0 else "running"
    head = f"{label}: " if label else ""
    return [f"{head}t = {tr['t'][i]:5.2f} s   goal {dist:.3f} m", status]


def _encode(frames: queue.Queue, writer) -> None:
    while (frame := frames.get()) is not None:
        writer.append_data(frame)


def write_video(out: str | Path, fps: int, frames: Iterable[np.ndarray]) -> None:
    """Encode ``frames`` (RGB arrays) into the MP4 ``out`` (H.264), on a second thread that overlaps the drawing."""
    import imageio.v2 as imageio

    pending: queue.Queue = queue.Queue(maxsize=8)
    with imageio.get_writer(str(out), fps=fps, codec="libx264", macro_block_size=2, quality=7,
                            ffmpeg_params=["-preset", "ultrafast"]) as writer:
        encoder = threading.Thread(target=_encode, args=(pending, writer))
        encoder.start()
        try:
            for frame in frames:
                pending.put(frame)
        finally:
            pending.put(None)
            encoder.join()


def render_model(spec):
    """Compile ``spec`` for rendering: no multisampling, coarser round shapes (2-3x faster on llvmpipe)."""
    model = spec.compile()
    model.vis.quality.offsamples = 0
    model.vis.quality.numslices, model.vis.quality.numstacks = 12, 6
    return model


def frame_times(t_end: float, fps: int) -> np.ndarray:
    """Times of the video frames [s]."""
    return np.arange(0.0, t_end + 1e-9, 1.0 / fps)


class Panel:
    """One run drawn into its part of the frame: the model's camera ``top``, the plan and trail at z = 0.

    Args:
        result: The run.
        label: Its name in the overlay, or ``None``.
        plan: The plan drawn, shape (k, d) [m].
    """

    def __init__(self, result, label: str | None, plan: np.ndarray) -> None:
        self.result, self.label = result, label
        self.tr = result.trajectory.arrays()
        self.path = plan[:: max(1, len(plan) // 60)]
        self.goal = np.asarray(result.scenario.goal, dtype=float)

    def index(self, t: float) -> int:
        """The last record at or before time ``t`` [s]."""
        return int(np.clip(np.searchsorted(self.tr["t"], t, side="right") - 1, 0, len(self.tr["t"]) - 1))

    def camera(self, share: float):
        """The camera at ``share`` (0 to 1) of the video: the model's ``top``."""
        return "top"

    def decorate(self, scene, trail: np.ndarray) -> None:
        """Draw the plan, the executed trail and the goal into ``scene``."""
        _decorate(scene, self.path, self.goal, trail)

    def draw(self, renderer, model, data, overlay: Overlay, t: float, share: float) -> np.ndarray:
        """The frame of time ``t`` [s], at ``share`` of the video."""
        import mujoco

        i = self.index(t)
        data.qpos[:] = self.tr["q"][i]
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=self.camera(share))
        self.decorate(renderer.scene, self.tr["ee"][: i + 1 : max(1, (i + 1) // 60)])
        return overlay.draw(renderer.render(), status_lines(self.tr, self.result.metrics, self.goal, i, self.label))


def render_panels(model, panels: Sequence[Panel], out: str | Path, width: int, height: int, fps: int,
                  progress: bool) -> int:
    """Render :class:`Panel` objects side by side into the MP4 ``out`` (each ``width`` x ``height``); the frame count.

    Raises:
        RenderError: No offscreen OpenGL backend works.
    """
    import mujoco
    from tqdm import tqdm

    data = mujoco.MjData(model)
    renderer = offscreen_renderer(model, width, height)
    overlay = Overlay(height)
    times = frame_times(max(p.tr["t"][-1] for p in panels), fps)

    def frames():
        for k, t in enumerate(tqdm(times, desc="render", unit="frame", disable=not progress, leave=False,
                                   mininterval=1.0)):
            images = [p.draw(renderer, model, data, overlay, t, k / max(1, len(times) - 1)) for p in panels]
            yield images[0] if len(images) == 1 else np.hstack(images)

    try:
        write_video(out, fps, frames())
    finally:
        renderer.close()
    return len(times)


def render_runs(results: Sequence, out: str | Path, labels: Sequence[str] | None = None, width: int = 640,
                height: int = 480, fps: int = 30, progress: bool = True, view: str = "top") -> int:
    """Render runs of one scenario side by side into one MP4 (each panel ``width`` x ``height``).

    Args:
        results: :class:`~tenseg_sim.sim.simulation.RunResult` objects of the same scenario.
        out: MP4 file to write.
        labels: A name per panel (in its overlay), or ``None``.
        width: Panel width [px] (even).
        height: Frame height [px] (even).
        fps: Frames per second.
        progress: Show a progress bar.
        view: The camera (:data:`~tenseg_sim.outputs.camera.VIEWS`): ``top`` looks straight down
            (orthographic), ``oblique`` at an angle (perspective).

    Returns:
        Number of frames written.

    Raises:
        RenderError: No offscreen OpenGL backend works.
        UnknownNameError: An unknown ``view``.
    """
    check_view(view)
    model = render_model(results[0].spec)
    frame_camera(model, *scene_extent(results), width / height, view)
    panels = [Panel(r, None if labels is None else labels[k], followed_plan(r)[0]) for k, r in enumerate(results)]
    return render_panels(model, panels, out, width, height, fps, progress)


def render_video(result, out: str | Path, width: int = 640, height: int = 480, fps: int = 30,
                 progress: bool = True, view: str = "top") -> int:
    """Render a :class:`~tenseg_sim.sim.simulation.RunResult` to an MP4 from its recorded trajectory.

    Args:
        result: The run.
        out: MP4 file to write.
        width: Frame width [px] (even).
        height: Frame height [px] (even).
        fps: Frames per second.
        progress: Show a progress bar.
        view: The camera: ``top`` (orthographic, straight down) or ``oblique`` (see :func:`render_runs`).

    Returns:
        Number of frames written.

    Raises:
        RenderError: No offscreen OpenGL backend works.
        UnknownNameError: An unknown ``view``.
    """
    return render_runs([result], out, None, width, height, fps, progress, view)
