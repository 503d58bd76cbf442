"""The Kalman filter of the hinges (:mod:`tenseg_sim.control.kalman`) against independent references.

References: the steady-state covariance of :func:`scipy.linalg.solve_discrete_are` on MuJoCo's own
one-period transition (finite differences of ``mj_step``, not the filter's linearisation), the
spread of the estimate against MuJoCo's state in the closed loop (below the raw noise and below
what the margins budget), the innovations' chi-square statistic against its distribution, and
the detector on a broken spring under the noise.
"""

import mujoco
import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from tenseg_sim.config.overrides import override_scenario
from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.settings import TrackingSettings
from tenseg_sim.control import estimation, kalman
from tenseg_sim.control.supervisor import Supervisor
from tenseg_sim.errors import ScenarioError
from tenseg_sim.robot import segment, statics
from tenseg_sim.sim import model, simulation
from tenseg_sim.studies.random_scenario import random_scenario

#: A short task (5 segments, 2 obstacles) for the closed-loop tests.
SMALL = random_scenario(5, 2, 0)
RATE, SIGMA, SHARE = 100.0, 0.004, TrackingSettings().stiffness_uncertainty


def faulty(scenario, **faults):
    for key, value in faults.items():
        scenario = override_scenario(scenario, f"faults.{key}", value)
    return scenario


def held(scenario):
    """The nominal model at its home pose and the rest lengths that hold that pose (statics)."""
    r = scenario.robot
    m = model.build(scenario).compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    cmd = statics.inverse(d.qpos, r.a, r.b, r.stiffness, r.preload)
    return m, d, cmd


def transition(m, d, u, periods_steps):
    """MuJoCo's one-period transition of ``(q, v, tau_e)`` by central differences of ``mj_step``."""
    n = m.nv
    base = (d.qpos.copy(), d.qvel.copy())

    def run(dx):
        e = mujoco.MjData(m)
        e.qpos[:], e.qvel[:], e.ctrl[:] = base[0] + dx[:n], base[1] + dx[n:2 * n], u
        e.qfrc_applied[:] = dx[2 * n:]
        for _ in range(periods_steps):
            mujoco.mj_step(m, e)
        return np.concatenate([e.qpos, e.qvel, dx[2 * n:]])

    phi = np.empty((3 * n, 3 * n))
    for i in range(3 * n):
        dx = np.zeros(3 * n)
        dx[i] = 1e-6
        phi[:, i] = (run(dx) - run(-dx)) / 2e-6
    return phi


def test_the_filter_settles_on_the_steady_state_covariance_of_mujocos_own_dynamics():
    m, d, cmd = held(SMALL)
    r, n = SMALL.robot, m.nv
    u = cmd.interleaved()
    f = kalman.HingeFilter(m, r, RATE, SIGMA, SHARE)
    for k in range(600):  # the measurement on the held pose: the linearisation stays there
        f.update(k / RATE, d.qpos.copy(), u)
    # reference: the torque each spring exerts at the pose (its tension times its arm), its drift at rest
    arms = np.abs(np.array(segment.moment_arms(d.qpos, r.a, r.b)))
    torque = np.array([cmd.tension_left, cmd.tension_right]) * arms
    q_noise = np.zeros((3 * n, 3 * n))
    q_noise[2 * n:, 2 * n:] = np.diag((SHARE ** 2 / 3.0) * kalman.DRIFT / RATE * (torque ** 2).sum(axis=0))
    phi = transition(m, d, u, round(1.0 / RATE / m.opt.timestep))
    h = np.hstack([np.eye(n), np.zeros((n, 2 * n))])
    # the torque changes at the start of the period, before the dynamics carry it over the period
    prior = solve_discrete_are(phi.T, h.T, phi @ q_noise @ phi.T, SIGMA ** 2 * np.eye(n))
    gain = prior @ h.T @ np.linalg.inv(h @ prior @ h.T + SIGMA ** 2 * np.eye(n))
    post = (np.eye(3 * n) - gain @ h) @ prior
    expected = np.sqrt(np.diag(post))
    got = np.sqrt(np.diag(f.P))
    np.testing.assert_allclose(got[:n], expected[:n], rtol=0.1)  # angles
    np.testing.assert_allclose(got[n:2 * n], expected[n:2 * n], rtol=0.15)  # velocities
    assert np.all(got[:n] < 0.5 * SIGMA)  # a model it trusts leaves less than half the raw noise at rest


class Spy:
    """Records what the loop commands from, and the innovations' surprise the rules saw."""

    def __init__(self, monkeypatch):
        self.seen, self.surprise = [], []
        command, fault = simulation._Loop._command, Supervisor.fault

        def spy_command(loop, q, v):
            command(loop, q, v)
            self.seen.append((loop.plant.time, q.copy(), v.copy()))

        def spy_fault(rules, seen, *args):
            self.surprise.append(seen.surprise.copy())
            return fault(rules, seen, *args)

        monkeypatch.setattr(simulation._Loop, "_command", spy_command)
        monkeypatch.setattr(Supervisor, "fault", spy_fault)


def test_at_4_mrad_the_loop_reaches_the_goal_on_estimates_well_inside_the_noise_and_no_alarm(monkeypatch):
    spy = Spy(monkeypatch)
    result = simulation.run(faulty(SMALL, sensor_noise=SIGMA, seed=2))
    m, tr = result.metrics, result.trajectory.arrays()
    assert m["success"], m["reason"]
    assert m["contacts"] == 0
    rows = int(np.count_nonzero(tr["phase"] == "loop")) - 1  # the loop's last row commands nothing
    times = np.array([s[0] for s in spy.seen[:rows]])
    np.testing.assert_allclose(times, tr["t"][:rows])
    q_hat, v_hat = np.array([s[1] for s in spy.seen[:rows]]), np.array([s[2] for s in spy.seen[:rows]])
    # the tracker got the filter's estimate, neither the measurement nor MuJoCo's state
    assert np.abs(q_hat - tr["q_measured"][:rows]).max() > SIGMA
    np.testing.assert_array_equal(v_hat, tr["qdot_estimated"][:rows])
    # Monte Carlo over the run: the estimate's error against MuJoCo's state, after the first 0.2 s
    late = times > 0.2
    q_err, v_err = np.std((q_hat - tr["q"][:rows])[late]), np.std((v_hat - tr["qdot"][:rows])[late])
    sigma_eps, sigma_v = estimation.noise_left(SIGMA, RATE, 5.0)  # what the margins and the speed floor budget
    assert q_err < sigma_eps < SIGMA
    assert v_err < sigma_v / 3
    # the innovations are white with the covariance the filter computes: their chi-square has its mean
    surprise = np.array(spy.surprise[kalman.WINDOW + 20:])
    assert surprise.mean() == pytest.approx(kalman.WINDOW, rel=0.3)
    assert surprise.max() < kalman.surprise_limit()


def test_a_broken_spring_under_4_mrad_of_noise_is_named_at_once_by_the_chi_square_test():
    failure = {"segment": 2, "side": "right", "time": 1.0}
    m = simulation.run(faulty(SMALL, sensor_noise=SIGMA, tendon_failure=failure)).metrics
    assert m["reason"].startswith("fault: segment 2 is not following its command (tendon failure?)"), m["reason"]
    assert "left the model's prediction" in m["reason"]
    assert 0.0 < m["faults"]["stopped_after_failure"] <= 0.03
    assert m["contacts"] == 0


def test_the_surprise_limit_is_the_chi_square_quantile_of_the_false_alarm_rate():
    limit = kalman.surprise_limit(5, 1e-9)
    rng = np.random.default_rng(0)
    draws = (rng.standard_normal((200_000, 5)) ** 2).sum(axis=1)
    assert np.mean(draws > limit) == 0.0
    assert np.mean(draws > kalman.surprise_limit(5, 0.01)) == pytest.approx(0.01, rel=0.1)


def test_a_repeated_measurement_at_the_same_time_changes_nothing():
    m, d, cmd = held(Scenario.load("default"))
    f = kalman.HingeFilter(m, Scenario.load("default").robot, RATE, SIGMA, SHARE)
    f.update(0.0, d.qpos.copy(), cmd.interleaved())
    first = f.update(0.01, d.qpos + 0.001, cmd.interleaved())
    again = f.update(0.01, d.qpos + 0.05, cmd.interleaved())
    np.testing.assert_array_equal(first[0], again[0])
    np.testing.assert_array_equal(first[1], again[1])


@pytest.mark.parametrize("value", [-0.1, 1.0, 1.5])
def test_a_bad_stiffness_uncertainty_names_the_field_and_its_range(value):
    with pytest.raises(ScenarioError, match=r"tracking\.stiffness_uncertainty.*\[0, 1\)"):
        TrackingSettings(stiffness_uncertainty=value)
