"""The per-step state of the spatial step QP: kinematics, link triangles and exact obstacle distances.

The spatial counterpart of :class:`~tenseg_sim.redundancy.StepState`, evaluated once per step
(:meth:`SpatialStepState.evaluate`): forward kinematics and the end-effector Jacobian
(:func:`tenseg_sim.robot.spatial_kinematics.kernel`), every link triangle
(:func:`tenseg_sim.robot.spatial_body.triangles`), their bounding spheres and from them a lower
bound of every triangle-obstacle gap; the step computes the exact distances
(:mod:`tenseg_sim.redundancy.spatial_rows`) only where that bound leaves a row possible.
Obstacles are capsules given as plain arrays (a sphere is a capsule whose start equals its end).

Documentation: *The step QP* (``docs/step-qp.md``), *The spatial manipulator* (``docs/spatial.md``).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from tenseg_sim.errors import ScenarioError
from tenseg_sim.redundancy.spatial_rows import obstacle_bounds, spheres
from tenseg_sim.robot import segment, spatial_body, spatial_kinematics


class SpatialStepState(NamedTuple):
    """Configuration, its kinematics, the link triangles, the scene, its distances and the step's targets.

    Attributes:
        q: Joint angles, shape (n,) [rad].
        joints: Joint centres ``p_1 .. p_n``, shape (n, 3) [m].
        axes: World hinge axes ``a_k``, shape (n, 3).
        ee: End-effector position, shape (3,) [m].
        ee_jacobian: ``J_e``, shape (3, n) [m/rad].
        triangles: Vertices of every link triangle, shape (2n, 3, 3) [m].
        links: The link of each triangle, shape (2n,) (0 the base).
        centres: Centres of the triangles' bounding spheres, shape (2n, 3) [m].
        spread: Radii of those spheres, the half thickness included, shape (2n,) [m].
        bounds: A lower bound of each triangle's gap to each obstacle, shape (2n, m) [m].
        a: Half base width of the triangles [m].
        b: Height of the triangles [m].
        working_limit: The joint working limit of every hinge [rad].
        starts: Capsule axis starts, shape (m, 3) [m].
        ends: Capsule axis ends, shape (m, 3) [m].
        radii: Capsule radii, shape (m,) [m].
        dp: Desired end-effector displacement of this step, shape (3,) [m].
        q_target: Joint configuration a joint-space task tracks, shape (n,) [rad], or ``None``.
    """

    q: NDArray
    joints: NDArray
    axes: NDArray
    ee: NDArray
    ee_jacobian: NDArray
    triangles: NDArray
    links: NDArray
    centres: NDArray
    spread: NDArray
    bounds: NDArray
    a: float
    b: float
    working_limit: float
    starts: NDArray
    ends: NDArray
    radii: NDArray
    dp: NDArray
    q_target: NDArray | None = None

    @classmethod
    def evaluate(cls, q: ArrayLike, a: float, b: float, starts: ArrayLike, ends: ArrayLike, radii: ArrayLike,
                 dp: ArrayLike = (0.0, 0.0, 0.0), q_target: ArrayLike | None = None) -> SpatialStepState:
        """Kinematics, triangles and the bounds of their obstacle gaps at ``q``.

        Args:
            q: Joint angles, shape (n,) [rad].
            a: Half base width of the triangles [m].
            b: Height of the triangles [m].
            starts: Capsule axis starts, shape (m, 3) [m].
            ends: Capsule axis ends, shape (m, 3) [m] (equal to the start: a sphere).
            radii: Capsule radii, shape (m,) [m].
            dp: Desired end-effector displacement [m].
            q_target: Joint target of a joint-space task [rad].

        Raises:
            ScenarioError: Arrays of the wrong shape.
        """
        q = _floats(q, "q", (-1,))
        starts, ends = _floats(starts, "starts", (-1, 3)), _floats(ends, "ends", (-1, 3))
        radii, dp = _floats(radii, "radii", (-1,)), _floats(dp, "dp", (3,))
        if not starts.shape[0] == ends.shape[0] == radii.size:
            raise ScenarioError("obstacles", f"starts, ends and radii must have one entry per obstacle, got "
                                f"{starts.shape[0]}, {ends.shape[0]} and {radii.size}")
        target = None if q_target is None else _floats(q_target, "q_target", (q.size,))
        joints, axes, ee, ee_jac, tris, centres, spread, bounds = _kernel(q, float(a), float(b), starts, ends, radii)
        return cls(q, joints, axes, ee, ee_jac, tris, _links(q.size), centres, spread, bounds, float(a), float(b),
                   _working_limit(float(a), float(b)), starts, ends, radii, dp, target)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q.size

    @property
    def m(self) -> int:
        """Number of obstacles."""
        return self.radii.size

    def obstacle_gaps(self) -> NDArray:
        """The exact gap of every triangle to every obstacle, shape (2n, m) [m]."""
        return spatial_body.obstacle_distances(self.triangles, self.starts, self.ends, self.radii)[0]


@functools.lru_cache(maxsize=16)
def _working_limit(a: float, b: float) -> float:
    """The planar segment's working limit, every hinge's [rad]."""
    return segment.working_limit(a, b)


@numba.njit(cache=True, nogil=True)
def _kernel(q, a, b, starts, ends, radii):
    """Kinematics, triangles, their bounding spheres and gap bounds, in one compiled call."""
    joints, _, ee, axes, ee_jac = spatial_kinematics.kernel(q, b)
    tris = spatial_body.triangles(q, a, b)
    centres, spread = spheres(tris)
    return joints, axes, ee, ee_jac, tris, centres, spread, obstacle_bounds(centres, spread, starts, ends, radii)


_LINKS: dict[int, NDArray] = {}


def _links(n: int) -> NDArray:
    """:func:`tenseg_sim.robot.spatial_body.triangle_links`, computed once per chain length."""
    if n not in _LINKS:
        _LINKS[n] = np.ascontiguousarray(spatial_body.triangle_links(n), dtype=np.int64)
    return _LINKS[n]


def _floats(x: ArrayLike, key: str, shape: tuple[int, ...]) -> NDArray:
    """``x`` as a contiguous float64 array of ``shape`` (its last entry ``-1``: any length; itself when it is one)."""
    if not (type(x) is np.ndarray and x.dtype == np.float64 and x.flags.c_contiguous):
        x = np.ascontiguousarray(x, dtype=float)
    if x.ndim != len(shape) or 0 <= shape[-1] != x.shape[-1]:
        if x.size == 0 and len(shape) == 2:
            return x.reshape(0, shape[1])
        raise ScenarioError(key, f"must have shape {tuple('any' if s < 0 else s for s in shape)}, got {x.shape}")
    return x
