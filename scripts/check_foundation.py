"""Foundation figures: Jacobian error, statics settle error, generator time.

    python scripts/check_foundation.py [--json FILE]
"""

import argparse
import json
import time

import mujoco
import numpy as np

from tenseg_sim.config.scenario import Robot, Scenario
from tenseg_sim.robot import kinematics, statics
from tenseg_sim.sim import model


def jacobian_error(rng, trials=5):
    worst = 0.0
    for n in range(1, 51):
        for _ in range(trials):
            q = rng.uniform(-1.0, 1.0, n)
            k = kinematics.evaluate(q, 0.05)
            for s in range(n):
                dq = np.zeros(n)
                dq[s] = 1e-6
                jp, ep = kinematics.forward(q + dq, 0.05)
                jm, em = kinematics.forward(q - dq, 0.05)
                worst = max(worst, np.abs((jp - jm) / 2e-6 - k.joint_jacobians[:, :, s]).max(),
                            np.abs((ep - em) / 2e-6 - k.ee_jacobian[:, s]).max())
    return worst


def settle_error(rng, n, hold=8.0):
    robot = Robot(n, 0.03, 0.05, damping_ratio=1.0)  # a step command would swing a lightly damped hinge over
    m = model.compile_model(Scenario.for_robot(robot))
    d = mujoco.MjData(m)
    q = rng.uniform(-robot.working_limit, robot.working_limit, n)
    d.ctrl[:] = statics.inverse(q, robot.a, robot.b, robot.stiffness, robot.preload).interleaved()
    while d.time < hold:
        mujoco.mj_step(m, d)
    return float(np.degrees(np.abs(d.qpos - q).max()))


def generator_time(n=50, repeats=5):
    robot = Robot(n, 0.03, 0.05)
    sc = Scenario.for_robot(robot)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        model.compile_model(sc)
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json")
    args = p.parse_args()
    rng = np.random.default_rng(0)
    res = {"jacobian_fd_max_error": jacobian_error(rng)}
    for n in (1, 4, 8, 10):
        res[f"settle_error_deg_n{n}"] = max(settle_error(rng, n) for _ in range(3))
    res["generator_s_n50"] = generator_time()
    print(f"{'figure':32s} value")
    for k, v in res.items():
        print(f"{k:32s} {v:.3e}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=2)


if __name__ == "__main__":
    main()
