import mujoco
import numpy as np
import pytest

from tenseg_sim.errors import RenderError
from tenseg_sim.outputs import render

pytestmark = pytest.mark.xdist_group("narrow_gap_daqp")  # shares conftest's narrow_gap_daqp_run


@pytest.fixture(scope="module")
def gap_run(narrow_gap_daqp_run):
    return narrow_gap_daqp_run


def test_the_video_camera_frames_the_whole_body_at_every_instant(gap_run):
    """Bug: the last frame of the narrow-gap video showed half the body out of frame."""
    model = render.render_model(gap_run.spec)
    render.frame_camera(model, *render.scene_extent([gap_run]), 160 / 120)
    renderer = render._renderer(model, 160, 120)
    renderer.enable_segmentation_rendering()
    data = mujoco.MjData(model)
    robot = {i for i in range(model.ngeom) if model.geom(i).name.endswith("_visual")}
    qs = gap_run.trajectory.arrays()["q"]
    try:
        for q in qs[:: max(1, len(qs) // 12)].tolist() + [qs[-1]]:
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera="top")
            seg = renderer.render()
            ids = np.where(seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM, seg[..., 0], -1)
            border = np.concatenate((ids[0], ids[-1], ids[:, 0], ids[:, -1]))
            assert robot <= set(ids.ravel().tolist()), "a link is out of frame"
            assert not robot & set(border.tolist()), "a link touches the edge of the frame"
    finally:
        renderer.close()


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
