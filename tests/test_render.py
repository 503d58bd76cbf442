import mujoco
import numpy as np
import pytest

from tenseg_sim.errors import RenderError, UnknownNameError
from tenseg_sim.outputs import camera, render

pytestmark = pytest.mark.xdist_group("narrow_gap_daqp")  # shares conftest's narrow_gap_daqp_run


@pytest.fixture(scope="module")
def gap_run(narrow_gap_daqp_run):
    return narrow_gap_daqp_run


def _segmentation(run, view, width=160, height=120):
    """The geom id seen at every pixel of each of 13 instants of ``run`` (-1: none), and the robot's geoms."""
    model = render.render_model(run.spec)
    camera.frame_camera(model, *camera.scene_extent([run]), width / height, view)
    renderer = render.offscreen_renderer(model, width, height)
    renderer.enable_segmentation_rendering()
    data = mujoco.MjData(model)
    robot = {i for i in range(model.ngeom) if model.geom(i).name.endswith("_visual")}
    qs = run.trajectory.arrays()["q"]
    images = []
    try:
        for q in qs[:: max(1, len(qs) // 12)].tolist() + [qs[-1]]:
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera="top")
            seg = renderer.render()
            images.append(np.where(seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM, seg[..., 0], -1))
    finally:
        renderer.close()
    return images, robot, model


@pytest.mark.parametrize("view", camera.VIEWS)
def test_the_video_camera_frames_the_whole_body_at_every_instant_clear_of_the_edges(gap_run, view):
    """Bugs: the last frame of the narrow-gap video showed half the body out of frame; the start tip touched the top."""
    images, robot, _ = _segmentation(gap_run, view)
    for ids in images:
        assert robot <= set(ids.ravel().tolist()), "a link is out of frame"
        rows, cols = np.nonzero(np.isin(ids, list(robot)))
        h, w = ids.shape
        assert rows.min() >= 0.08 * h and rows.max() < 0.92 * h, "a link comes within 8 % of the top or bottom"
        assert cols.min() >= 0.08 * w and cols.max() < 0.92 * w, "a link comes within 8 % of a side"


def test_the_default_view_looks_straight_down_so_an_obstacle_is_its_disk(gap_run):
    """Bug: the perspective view showed the cylinders' sides, so the body seemed to overlap an obstacle 10 mm away."""
    images, _, model = _segmentation(gap_run, "top")
    scale = 120 / model.cam_fovy[model.camera("top").id]  # px per m
    for j, ob in enumerate(gap_run.scenario.obstacles):
        area = (images[0] == model.geom(f"obstacle_{j}").id).sum()
        assert area == pytest.approx(np.pi * (ob.radius * scale) ** 2, rel=0.15)


def test_the_oblique_view_is_a_tilted_perspective_and_an_unknown_view_is_refused(gap_run):
    model = render.render_model(gap_run.spec)
    cam = model.camera("top").id
    camera.frame_camera(model, *camera.scene_extent([gap_run]), 4 / 3, "oblique")
    assert model.cam_projection[cam] == mujoco.mjtProjection.mjPROJ_PERSPECTIVE and model.cam_quat[cam][1] > 0.2
    camera.frame_camera(model, *camera.scene_extent([gap_run]), 4 / 3)
    assert model.cam_projection[cam] == mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC
    with pytest.raises(UnknownNameError, match="unknown view 'side'; available: oblique, top"):
        render.render_video(gap_run, "never.mp4", view="side")


def test_the_drawn_plan_is_not_the_springs_orange(gap_run):
    """Bug: springs and planned path shared one orange."""
    model = render.render_model(gap_run.spec)
    springs = {tuple(np.round(model.tendon_rgba[k][:3], 2)) for k in range(model.ntendon)}
    assert springs and all(np.abs(np.subtract(render.PLAN_RGBA[:3], rgb)).max() > 0.4 for rgb in springs)


def test_the_overlay_says_time_distance_to_goal_and_status(gap_run):
    tr, m, goal = gap_run.trajectory.arrays(), gap_run.metrics, np.asarray(gap_run.scenario.goal)
    first = render.status_lines(tr, m, goal, 0, "daqp")
    assert first[0].startswith("daqp: t =  0.00 s") and f"goal {np.linalg.norm(tr['ee'][0] - goal):.3f} m" in first[0]
    assert first[1] == "running"
    assert render.status_lines(tr, m, goal, len(tr["t"]) - 1)[1] == "success: reached the goal"
    stopped = {**m, "success": False, "contacts": 3, "reason": "no progress for 2 s (goal 0.2 m away); but 3 contacts"}
    assert render.status_lines(tr, stopped, goal, len(tr["t"]) - 1)[1] == "stopped: no progress for 2 s, 3 contacts"


def test_the_overlay_draws_only_in_its_corner():
    frame = np.full((120, 160, 3), 255, np.uint8)
    render.Overlay(120).draw(frame, ["t = 1.00 s   goal 0.100 m", "running"])
    dark = np.argwhere(frame.min(axis=2) < 128)
    assert len(dark) > 20 and dark[:, 0].max() < 30 and dark[:, 1].max() < 160


def test_a_missing_gl_library_disables_gl_and_names_the_packages(monkeypatch):
    monkeypatch.setattr(render, "_backend_problem", None)
    monkeypatch.setattr(render.ctypes.util, "find_library", lambda name: None)
    for backend, packages in (("osmesa", "apt-get install libosmesa6"),
                              ("egl", "apt-get install libegl1 libegl-mesa0")):
        monkeypatch.setenv("MUJOCO_GL", backend)
        assert render.select_backend() == "disable"
        with pytest.raises(RenderError, match=f"MUJOCO_GL={backend} but lib.* is not installed.*{packages}"):
            render.check_backend()
