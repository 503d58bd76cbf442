"""Wall time of the default run, split into plan / control / physics / render, and render speed.

    python scripts/bench_run.py [--scenario default] [--controller daqp] [--json FILE]

Runs the scenario once (as `make run` does), renders its MP4 at 640x480 and
30 fps, and prints the split. Rendering is also timed without video encoding
(update_scene + render only) to show the renderer's own frame rate; both
exclude the one-off creation of the OpenGL context, reported separately.
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.outputs import record, render  # selects MUJOCO_GL before mujoco is imported
from tenseg_sim.sim import simulation


def renderer_fps(result, width, height, frames=120):
    import mujoco

    model = render.render_model(result.spec)
    data = mujoco.MjData(model)
    t = time.perf_counter()
    r = render.offscreen_renderer(model, width, height)
    setup = time.perf_counter() - t
    qs = result.trajectory.arrays()["q"]
    t = time.perf_counter()
    for i in np.linspace(0, len(qs) - 1, frames).astype(int):
        data.qpos[:] = qs[i]
        mujoco.mj_forward(model, data)
        r.update_scene(data, camera="top")
        r.render()
    fps = frames / (time.perf_counter() - t)
    r.close()
    return setup, fps


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--controller", default="daqp")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--json")
    args = ap.parse_args()
    t0 = time.perf_counter()
    result = simulation.run(Scenario.load(args.scenario), args.controller)
    m = result.metrics
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        record.write_run(result, tmp)
        write_s = time.perf_counter() - t
        t = time.perf_counter()
        frames = render.render_video(result, Path(tmp) / "run.mp4", args.width, args.height, 30, progress=False)
        render_s = time.perf_counter() - t
    setup, fps = renderer_fps(result, args.width, args.height)
    total = time.perf_counter() - t0
    other = m["wall_time"] - m["plan_time"] - m["control_time"] - m["physics_time"]
    rows = {"plan_s": m["plan_time"], "control_s": m["control_time"], "physics_s": m["physics_time"],
            "loop_other_s": other, "write_s": write_s, "render_s": render_s, "total_s": total,
            "video_frames": frames, "video_fps_incl_encoding": frames / (render_s - setup),
            "renderer_fps": fps, "gl_context_s": setup, "sim_time_s": m["sim_time"],
            "control_steps": m["steps"], "control_step_us": m["control_step_us"]}
    print(f"{args.scenario} / {args.controller}: {m['reason']}, {m['contacts']} contacts, "
          f"{m['sim_time']:.2f} s simulated, {m['steps']} control steps")
    print(f"{'part':28s} {'value':>10}")
    for k, v in rows.items():
        print(f"{k:28s} {v:10.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
