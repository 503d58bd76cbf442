"""The stop after a segment stopped following its command: hold what can be held, never push it further off.

When a hinge ``j`` leaves its reference by more than the follow limit
(:meth:`tenseg_sim.control.supervisor.Supervisor.fault`), one of its springs may be broken or the
pair may lack the authority to hold it (a large rest-length error at the working limit). The
controller cannot tell which, so the stop rests on what holds in both cases:

* **Never push the hinge further off.** Of segment ``j``'s two springs, the one whose torque
  points along the deviation ``e = y_j - q_j`` is slackened (:func:`pushing_spring`); the other
  keeps the tracker's command. With a broken spring that leaves the hinge nearly free (what
  pulled it back is gone); with two working springs it is held as before. Making the whole
  segment limp (the earlier rule) also threw away the spring that still pulls it back, and
  a hinge near its working limit then drifted into an obstacle.
* **Its swing is carried by the body beyond it, as a translation.** Freed, hinge ``j`` coasts on
  by about ``p_j / c_j`` (:func:`coast`): ``p_j = (M v)_j`` is its generalized momentum, ``c_j``
  its damping. For the base hinge that is exact whatever the other hinges do: only its damping
  and its spring change the chain's angular momentum about the base, ``p_1``, so it turns by
  ``integral of v_1 dt = p_1 / c_1`` before the chain is at rest. Held stiff at their references,
  the hinges beyond it would turn the whole distal body with it, its tip sweeping ``L |p_j / c_j|``
  into what lies beside it (20 cm of a 1 m chain at 0.2 rad). Instead the next hinge's hold
  reference takes up the predicted coast (:func:`compensated`): the distal body keeps its
  orientation and is only carried by the short link ``j``. The prediction is made once, at the
  stop: a reference that followed the measured angle instead closed a loop through the light
  link (the next hinge's torque turns it back the other way) and swung it past the tension limit.
  A hinge that is held (two working springs) is barely moving at the stop: where its coast would
  sweep the distal body less than the margin, the hold stays stiff.

Documentation: *Faults and model mismatch* (``docs/faults.md``).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.robot import body
from tenseg_sim.robot.segment import moment_arms


def pushing_spring(y: NDArray, q_hold: NDArray, segment: int, a: float, b: float) -> int | None:
    """The actuator index of ``segment``'s spring whose torque drives it further off its reference, or ``None``.

    The springs' torque is ``-(T_left dL_left/dq + T_right dL_right/dq)``
    (:func:`tenseg_sim.robot.statics.torque`): spring ``i`` pushes the hinge along the deviation
    ``e`` when ``-e dL_i/dq > 0``.

    Args:
        y: The measured angles [rad].
        q_hold: The reference [rad].
        segment: The segment (index).
        a: Half base width of a triangle [m].
        b: Triangle height [m].
    """
    e = float(y[segment] - q_hold[segment])
    if e == 0.0:
        return None
    arms = moment_arms(y[segment], a, b)
    pushing = [side for side in (0, 1) if -e * float(arms[side]) > 0.0]
    return 2 * segment + pushing[0] if pushing else None


def coast(model: mujoco.MjModel, q: NDArray, v: NDArray, segment: int) -> float:
    """How far hinge ``segment`` (index) coasts on when freed, ``p_j / c_j`` [rad] (module docstring).

    Args:
        model: The controller's model of the robot (inertia and hinge damping).
        q: Joint angles [rad].
        v: Joint velocities [rad/s].
        segment: The hinge (index).
    """
    d = mujoco.MjData(model)
    d.qpos[:], d.qvel[:] = q, v
    mujoco.mj_forward(model, d)
    momentum = np.empty(model.nv)
    mujoco.mj_mulM(model, d, momentum, np.asarray(v, dtype=float))
    return float(momentum[segment] / model.dof_damping[segment])


def compensated(q_hold: NDArray, segment: int, swing: float, lever: float, margin: float, limit: float) -> NDArray:
    """The hold reference [rad] whose hinge after ``segment`` (index) takes up its ``swing`` [rad].

    Only where the swing would sweep the distal body farther than the margin it keeps,
    ``|swing| lever > margin``; a smaller one the clearance already covers, and near the working
    limit, where a hinge has little authority, the stiff hold is the safer one (moving the next
    hinge there made the hinges around it run off: ``curl`` with 4 mm of rest-length error).

    Args:
        q_hold: The reference the body is held at [rad].
        segment: The segment not following its command (index).
        swing: How far that hinge will turn beyond where it is (:func:`coast`) [rad].
        lever: The largest distance of a body point beyond the hinge from it [m]
            (:func:`tenseg_sim.robot.body.levers`).
        margin: The clearance the body keeps [m].
        limit: The working limit the next hinge stays within [rad].
    """
    q = q_hold.copy()
    if segment + 1 < q.size and abs(swing) * lever > margin:
        q[segment + 1] = float(np.clip(q[segment + 1] - swing, -limit, limit))
    return q


def hold_pose(model: mujoco.MjModel, q_hold: NDArray, y: NDArray, v: NDArray, segment: int, robot,
              margin: float) -> NDArray:
    """The hold reference once ``segment`` stopped following: :func:`compensated` by its predicted :func:`coast`.

    Args:
        model: The controller's model of the robot (its masses and dampers).
        q_hold: The held reference [rad].
        y: The measured angles [rad].
        v: The estimated joint velocities [rad/s].
        segment: The segment not following (0-based).
        robot: The robot (``segments``, ``a``, ``b``, ``working_limit``).
        margin: The clearance the sweep of the distal body may use [m].
    """
    lever = body.levers(robot.segments, robot.a, robot.b)[segment]
    return compensated(q_hold, segment, coast(model, y, v, segment), lever, margin, robot.working_limit)
