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
* **A broken base spring still sweeps the body.** With the base hinge free, only its damping
  ``c_1`` and its spring change the chain's angular momentum about the base, so whatever the
  other hinges do it turns on by about ``p_1 / c_1`` (``p_1 = (M v)_1``, the momentum gained
  before the detection). Taking that turn up at the next hinge (tried) pumps the distal body's momentum
  into the light base link and swings it past the tension limit; see *Faults* for what is left.

Documentation: *Faults and model mismatch* (``docs/faults.md``).
"""

from __future__ import annotations

from numpy.typing import NDArray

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
