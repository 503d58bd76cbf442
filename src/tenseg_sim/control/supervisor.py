"""The closed loop's rules: when the reference may advance, and when the run must stop.

:class:`Supervisor` holds them for one run: the gate (the reference's speed factor from the
share of its clearance the tracking error takes), the settling on the start pose, the faults
(tracking error, a hinge not following), the stall (:class:`StallWatch`) and the time budget.
:class:`Seen` is one control step's state as the rules read it. The kinematic rollout
(:func:`tenseg_sim.motion.strategy.rollout`) uses the same :class:`StallWatch`, counted in steps.

Documentation: *The closed loop* (``docs/closed-loop.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.faults import FaultSettings
from tenseg_sim.config.settings import LoopSettings
from tenseg_sim.control.drivers import Driver
from tenseg_sim.control.estimation import K_SIGMA, SATURATED_LIMIT, follow_limit, noise_left
from tenseg_sim.control.kalman import WINDOW, surprise_limit


@numba.njit(cache=True, nogil=True)
def clearance_share(e: NDArray, clearances: NDArray, gaps: NDArray, margin: float, cost: float
                    ) -> tuple[float, float, int]:
    """The tracking error and the largest share of its clearance it takes, one link at a time.

    Args:
        e: Each link's largest distance from the reference body, shape (n + 1,) [m].
        clearances: Each link's clearance to each obstacle at the reference, shape (n + 1, m) [m] (m may be 0).
        gaps: Each link's distance to every other link at the reference, shape (n + 1, n + 1) or (n + 1, 0) [m].
        margin: The room a link has at most [m].
        cost: The clearance ``B`` the declared faults cost [m].

    Returns:
        ``(max e, share, link)``: ``share = e_k / (min(margin, c_k) - B)`` largest at ``link``, ``c_k`` link
        ``k``'s least clearance and distance (the denominator at least 1e-12; the first link on ties).
    """
    best, link = -np.inf, 0
    for k in range(e.size):
        room = margin
        for j in range(clearances.shape[1]):
            room = min(room, clearances[k, j])
        for j in range(gaps.shape[1]):
            room = min(room, gaps[k, j])
        share = e[k] / max(room - cost, 1e-12)
        if share > best:
            best, link = share, k
    return e.max(), best, link


class Seen(NamedTuple):
    """One control step's state: MuJoCo's, what the controller sees of it, and how far off the reference it is.

    ``q, v, ee, true_error, true_dist`` are MuJoCo's; ``y`` the measured angles, ``pose, v_seen``
    the angles and velocities the controller uses; ``error, share, link`` the deviation (tracking
    error, its share of the clearance, the link) and ``dist`` the distance to the goal of the pose
    it sees [s, rad, rad/s, m]; ``surprise`` each hinge's chi-square of its recent innovations
    (:meth:`tenseg_sim.control.kalman.HingeFilter.surprise`; zeros without faults) and
    ``saturated`` the hinges whose last command the springs could not exert (a mask).
    """

    t: float
    q: NDArray
    v: NDArray
    y: NDArray
    pose: NDArray
    v_seen: NDArray
    ee: NDArray
    error: float
    true_error: float
    share: float
    link: int
    dist: float
    true_dist: float
    surprise: NDArray
    saturated: NDArray


@dataclass
class StallWatch:
    """No progress for longer than ``limit``: neither the driver's progress nor the distance to the goal improved.

    Progress counts when the driver's progress exceeds the best by more than ``tolerance`` or the
    distance falls 0.1 mm below the best. Time is the caller's clock (seconds, or steps).

    Attributes:
        limit: Longest time without progress [s or steps].
        tolerance: Least increase of the driver's progress that counts [m].
        best: Smallest distance to the goal so far [m].
        last: When progress was last made [s or steps].
        progress: Largest driver progress so far [m].
    """

    limit: float
    tolerance: float = 0.0
    best: float = np.inf
    last: float = 0.0
    progress: float = 0.0

    def update(self, now: float, progress: float, dist: float, force: bool = False) -> None:
        """Note the driver's ``progress`` [m] and the distance to the goal ``dist`` [m] at ``now``.

        ``force`` counts it as progress whatever the values (the loop's body not yet settled).
        """
        if progress > self.progress + self.tolerance or dist < self.best - 1e-4 or force:
            self.best, self.last, self.progress = min(self.best, dist), now, max(self.progress, progress)

    def stalled(self, now: float) -> bool:
        """Whether no progress was made for longer than :attr:`limit` before ``now``."""
        return now - self.last > self.limit

    def reset(self, now: float) -> None:
        """Start afresh at ``now`` (a new driver)."""
        self.best, self.last, self.progress = np.inf, now, 0.0


class Supervisor:
    """The rules of one closed-loop run.

    Args:
        loop: The loop settings (gate, settling, faults, stall, budget).
        faults: The scenario's declared faults (the follow limit, the noise's speed floor).
        rate: Control rate [Hz].
        velocity_cutoff: Cutoff of the velocity estimate's filter [Hz].

    Attributes:
        faulty: Whether faults are declared (the settling and follow rules apply).
        follow_limit: Largest hinge error of a following segment [rad].
        saturated_limit: The same while its command is saturated [rad].
        surprise_limit: Largest surprise of a hinge that follows the model (:func:`~.kalman.surprise_limit`).
        following: Largest measured hinge error before a tendon failed [rad].
        limp: The segment found not following (index), made limp for the hold, or ``None``.
        speed_floor: Speed the velocity estimate's noise adds to ``settle_speed`` [rad/s].
        stall: The stall rule, in seconds of simulated time.
        deadline: When the current driver's time budget is spent [s].
    """

    def __init__(self, loop: LoopSettings, faults: FaultSettings, rate: float, velocity_cutoff: float) -> None:
        self.loop, self.faulty = loop, faults.active
        self.follow_limit = follow_limit(faults.sensor_noise, faults.sensor_bias)
        self.saturated_limit = follow_limit(faults.sensor_noise, faults.sensor_bias, SATURATED_LIMIT)
        self.surprise_limit = surprise_limit()
        self.following = 0.0
        self.limp: int | None = None
        self.speed_floor = K_SIGMA * noise_left(faults.sensor_noise, rate, velocity_cutoff)[1]
        self.stall = StallWatch(loop.stall_time, 1e-4)
        self.deadline = 0.0

    def gate(self, share: float) -> float:
        """Speed factor from the share ``rho`` of its clearance a link's tracking error takes (1 to 0)."""
        lp = self.loop
        return min(max((lp.stop_error - share) / (lp.stop_error - lp.slow_error), 0.0), 1.0)  # clipped to [0, 1]

    def at_rest(self, v: NDArray) -> bool:
        """Whether every joint seen is slower than ``settle_speed`` (plus the noise's floor)."""
        return float(np.max(np.abs(v))) < self.loop.settle_speed + self.speed_floor

    def settled(self, seen: Seen, measurements: int) -> bool:
        """Whether the body has come to rest on the start pose (from the second measurement on)."""
        return measurements > 1 and seen.share < self.loop.slow_error and self.at_rest(seen.v_seen)

    def budget(self, driver: Driver, t: float) -> None:
        """Give ``driver``, followed from ``t`` [s], its time budget (capped by ``timeout``)."""
        lp = self.loop
        self.deadline = t + lp.time_factor * (driver.remaining() / lp.speed + lp.speed / lp.accel) + lp.time_margin
        if lp.timeout > 0:
            self.deadline = min(self.deadline, lp.timeout)

    def fault(self, seen: Seen, settled: bool, q_ref: NDArray, failed: bool) -> str:
        """Why the run must stop now for a fault, or ``""``.

        Args:
            seen: The step's state.
            settled: Whether the body has settled on the start pose.
            q_ref: The reference's joint angles [rad].
            failed: Whether a tendon has failed (the largest hinge error is noted only before).
        """
        lp, t = self.loop, seen.t
        if self.faulty and settled:
            off = np.abs(seen.pose - q_ref)
            limit = np.where(seen.saturated, self.saturated_limit, self.follow_limit)
            j, k = int(np.argmax(off / limit)), int(np.argmax(seen.surprise))
            if not failed:
                self.following = max(self.following, float(off.max()))
            why = f"fault: segment {{}} is not following its command (tendon failure?) at t = {t:.3f} s: "
            if seen.surprise[k] > self.surprise_limit:
                self.limp = k
                return why.format(k + 1) + (f"hinge_{k + 1} left the model's prediction (chi-square "
                                            f"{seen.surprise[k]:.0f} over {WINDOW} periods, limit "
                                            f"{self.surprise_limit:.0f})")
            if off[j] > limit[j]:
                self.limp = j
                state = ", its command saturated" if seen.saturated[j] else ""
                return why.format(j + 1) + (f"hinge_{j + 1} is {off[j]:.3f} rad off the reference "
                                            f"(limit {limit[j]:.3f} rad{state})")
        if seen.share > lp.fault_error and settled:
            return (f"fault at t = {t:.3f} s: link_{seen.link} is off the reference by {seen.share:.0%} of the "
                    f"clearance it has (tracking error {1e3 * seen.error:.1f} mm)")
        if not settled and t > lp.stall_time:
            return (f"fault at t = {t:.3f} s: the body did not settle on the start pose within {lp.stall_time:g} s "
                    f"(link_{seen.link} is off it by {seen.share:.0%} of its clearance)")
        return ""

    def timeout(self, t: float, dist: float) -> str:
        """Why the run must stop at ``t`` [s] for its time budget (goal ``dist`` [m] away), or ``""``."""
        if t >= self.deadline:
            return f"timeout: the time budget of {self.deadline:.1f} s is spent (goal {dist:.4f} m away)"
        return ""
