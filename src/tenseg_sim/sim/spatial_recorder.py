"""What a spatial run records: the per-step trajectory and the metrics of what the body did.

The planar :mod:`tenseg_sim.sim.recorder`'s columns and metric names in 3D (``ee`` has three
coordinates), so that every output and study reads either kind.

Documentation: *The spatial manipulator* (``docs/spatial.md``, *The closed loop*).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.sim.recorder import body_metrics


@dataclass
class SpatialTrajectory:
    """Per-control-step records (the planar :class:`~tenseg_sim.sim.recorder.Trajectory`'s columns, ``ee`` in 3D)."""

    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    qdot: list = field(default_factory=list)
    q_ref: list = field(default_factory=list)
    ee: list = field(default_factory=list)
    ee_ref: list = field(default_factory=list)
    u: list = field(default_factory=list)
    tracking_error: list = field(default_factory=list)
    clearance: list = field(default_factory=list)
    self_clearance: list = field(default_factory=list)
    ref_clearance: list = field(default_factory=list)
    ee_error: list = field(default_factory=list)
    status: list = field(default_factory=list)
    phase: list = field(default_factory=list)

    def arrays(self) -> dict[str, NDArray]:
        """Every column as an array; the controller reads MuJoCo's state, so ``q_measured`` is ``q``."""
        out = {name: np.asarray(values) for name, values in vars(self).items()}
        out["q_measured"], out["qdot_estimated"] = out["q"], out["qdot"]
        return out


def motion_metrics(lp) -> dict:
    """The metrics of what the body did (the planar schema's; null where the spatial loop has no such part).

    Args:
        lp: The finished run's loop (``spatial_simulation._Loop``): its trajectory, plant and counters.
    """
    tr, p = lp.tr.arrays(), lp.plant
    return {
        **body_metrics(tr, p, lp.time_to_goal, lp.sc.goal),
        "joint_motion": float(np.sum(np.diff(tr["q"], axis=0) ** 2)), "max_tracking_error": lp.tracking,
        "max_ee_step_error": float(np.max(tr["ee_error"])), "step_status": lp.statuses,
        "steps": int(sum(lp.statuses.values())), "corrected_steps": 0, "shortened_steps": 0,
        "governed_steps": lp.governed, "forced_steps": lp.forced, "saturated_steps": lp.saturated,
        "sim_time": p.time, "control_time": lp.control_s, "physics_time": p.physics_s, "record_time": lp.record_s,
        "control_step_us": 1e6 * lp.control_s / max(1, int(np.count_nonzero(tr["phase"] == "loop")) - 1),
    }
