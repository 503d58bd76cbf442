"""The paper's dynamic-programming end-effector path in 3D: a lattice between start and goal (issue 27).

:func:`plan_path` lays the lattice ``L(l, i, j)``: column ``l`` along the main direction ``u = (goal - start) /
|goal - start|``, ``(i, j)`` across it along ``v, w`` (:func:`axes`), spanning ``+-extent``; the start is
``L(0, i0, j0)``, the goal ``L(cols - 1, i0, j0)``. The path is monotone along ``u`` as in the paper: one node per
column, from any node of column ``l`` to a node of column ``l + 1`` at most :func:`transverse_reach` cells away on
each transverse axis, cost the Euclidean length (eq. 6), every edge checked exactly against the inflated capsules
and spheres (:mod:`.lattice_kernels`). Nodes beyond ``(1 - REACH_MARGIN) reach`` from the base or inside the base
sphere are excluded. ``dp-coarse-to-fine`` solves a coarser lattice first and the fine one only in a band about
its path (the paper's speed-up); ``dp`` returns the exact optimum, searching only the ellipsoid
``|x - start| + |x - goal| <= U`` that the coarse-to-fine length ``U`` bounds. Where no monotone path exists, the
shortest path on the full lattice (26-neighbourhood, A*) replaces it, and :attr:`LatticePath.fallback` says why.

More: the documentation's *End-effector path* page (``docs/path-planning.md``, *In 3D*).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tenseg_sim.config.scenario import REACH_MARGIN
from tenseg_sim.config.validation import check_number
from tenseg_sim.errors import PlanningError, ScenarioError
from tenseg_sim.path import lattice_kernels as kernels
from tenseg_sim.path.lattice_input import distances, obstacle_arrays, positive, vector

#: The monotone methods of :class:`LatticeSettings` (``shortest`` is the fallback's).
METHODS = ("dp", "dp-coarse-to-fine")
#: A start or goal inside an obstacle's margin shrinks that obstacle to this fraction of its distance (as planar).
SHRINK = 0.999


@dataclass(frozen=True)
class LatticeSettings:
    """The 3D lattice planner's settings.

    Attributes:
        shape: ``(cols, rows_v, rows_w)``: columns from start to goal (>= 2), nodes across on each transverse axis
            (>= 3).
        margin: Clearance added to every obstacle's radius [m].
        extent: Half-width of the transverse box [m]; ``0`` means the reach.
        method: ``dp`` (the exact monotone optimum) or ``dp-coarse-to-fine`` (the paper's speed-up: a valid path,
            never shorter).
        coarse_factor: The coarse lattice has ``1/f`` of the fine intervals on each axis; ``1``: no coarse lattice
            (``dp`` then searches the whole lattice, ``dp-coarse-to-fine`` is ``dp``).
        max_slope: Steepest transverse slope a monotone step must be able to take, per transverse axis (the
            transverse reach is ``ceil(max_slope du / dv)`` cells per column, at least 1).
        band: Half-width of coarse-to-fine's band about the coarse path, in coarse cells (doubled until a path
            is found).
        refine_nodes: Node budget of each finer lattice tried where the full lattice has no path
            (:func:`refinements`); ``0``: none.
        refine_spacing: Finest transverse spacing the refinement tries [m].
    """

    shape: tuple[int, int, int] = (101, 41, 41)
    margin: float = 0.01
    extent: float = 0.0
    method: str = "dp"
    coarse_factor: int = 4
    max_slope: float = 2.0
    band: float = 1.0
    refine_nodes: int = 1_000_000
    refine_spacing: float = 0.002

    def __post_init__(self) -> None:
        if not isinstance(self.shape, tuple) or len(self.shape) != 3:
            raise ScenarioError("planner.shape", f"must be [cols, rows, rows], got {self.shape!r}")
        for v, lo in zip(self.shape, (2, 3, 3), strict=True):
            check_number(v, "planner.shape", integer=True, minimum=lo, strict=False)
        check_number(self.margin, "planner.margin", minimum=0.0, strict=False)
        check_number(self.extent, "planner.extent", minimum=0.0, strict=False)
        if self.method not in METHODS:
            raise ScenarioError("planner.method", f"unknown {self.method!r}; allowed: {', '.join(METHODS)}")
        check_number(self.coarse_factor, "planner.coarse_factor", integer=True, minimum=1, strict=False)
        check_number(self.max_slope, "planner.max_slope", minimum=0.0)
        check_number(self.band, "planner.band", minimum=0.0)
        check_number(self.refine_nodes, "planner.refine_nodes", integer=True, minimum=0, strict=False)
        check_number(self.refine_spacing, "planner.refine_spacing", minimum=0.0)


@dataclass(frozen=True)
class LatticePath:
    """A planned 3D end-effector path.

    Attributes:
        points: Lattice nodes from start to goal, shape (k, 3) [m] (``k = cols`` for a monotone path).
        length: Length of the polyline [m].
        method: ``dp`` (the exact monotone optimum), ``dp-coarse-to-fine`` or ``shortest`` (full lattice).
        fallback: Why ``shortest`` replaced the monotone DP, or ``None``.
    """

    points: NDArray
    length: float
    method: str
    fallback: str | None = None


@dataclass(frozen=True)
class Lattice:
    """Nodes ``L(l, i, j) = start + l du u + (i - i0) dv v + (j - j0) dw w``.

    Attributes:
        start: The start, node ``L(0, i0, j0)`` [m].
        frame: Rows ``u, v, w``, shape (3, 3).
        shape: ``(cols, rows_v, rows_w)``.
        spacing: ``(du, dv, dw)`` [m].
        rmax: Nodes farther from the origin are excluded [m].
    """

    start: NDArray
    frame: NDArray
    shape: tuple[int, int, int]
    spacing: tuple[float, float, float]
    rmax: float

    @property
    def centre(self) -> tuple[int, int]:
        """``(i0, j0)``, the transverse indices of start and goal."""
        return (self.shape[1] - 1) // 2, (self.shape[2] - 1) // 2

    def geo(self) -> NDArray:
        """The kernels' packed frame (:mod:`.lattice_kernels`)."""
        return np.array([*self.start, *self.frame.ravel(), *self.spacing, *self.centre, self.rmax])

    def points(self, col: ArrayLike, i: ArrayLike, j: ArrayLike) -> NDArray:
        """World positions of nodes ``(col[k], i[k], j[k])``, shape (..., 3) [m]."""
        a, b, c = (np.asarray(x, dtype=float) for x in (col, i, j))
        i0, j0 = self.centre
        du, dv, dw = self.spacing
        return (self.start + (a * du)[..., None] * self.frame[0] + ((b - i0) * dv)[..., None] * self.frame[1]
                + ((c - j0) * dw)[..., None] * self.frame[2])


def axes(start: NDArray, goal: NDArray) -> NDArray:
    """The lattice frame, rows ``u, v, w`` (right-handed, orthonormal).

    ``u`` points to the goal, ``v = u x z`` normalised (``u x x`` when ``u`` is vertical), ``w = u x v``.
    """
    u = (goal - start) / np.linalg.norm(goal - start)
    v = np.cross(u, [0.0, 0.0, 1.0])
    if np.linalg.norm(v) < 1e-6:
        v = np.cross(u, [1.0, 0.0, 0.0])
    v /= np.linalg.norm(v)
    return np.array([u, v, np.cross(u, v)])


def transverse_reach(lattice: Lattice, max_slope: float) -> int:
    """Cells a monotone step may move on each transverse axis: ``ceil(max_slope du / min(dv, dw))``, at least 1."""
    du, dv, dw = lattice.spacing
    cells = math.ceil(max_slope * du / min(dv, dw) * (1 - 1e-12))
    return int(min(max(cells, 1), max(lattice.shape[1:]) - 1))


def plan_path(start: ArrayLike, goal: ArrayLike, starts: ArrayLike, ends: ArrayLike, radii: ArrayLike, reach: float,
              settings: LatticeSettings | None = None, *, base_center: ArrayLike = (0.0, 0.0, 0.0),
              base_radius: float = 0.0) -> LatticePath:
    """Plan the shortest collision-free end-effector path on the 3D lattice.

    Args:
        start: Start end effector, shape (3,) [m].
        goal: Goal, shape (3,) [m].
        starts: Capsule axis starts, shape (m, 3) [m].
        ends: Capsule axis ends, shape (m, 3) [m]; a sphere has ``end == start``.
        radii: Capsule radii, shape (m,) [m]; inflated by ``settings.margin``.
        reach: The robot's reach ``2bn`` about the origin [m].
        settings: Lattice and method; default :class:`LatticeSettings`.
        base_center: Centre of the base sphere [m].
        base_radius: Its radius [m] (inflated by the margin like the obstacles); ``0``: no base.

    Returns:
        The monotone optimum (``dp``) or coarse-to-fine's path, or where no monotone path exists the full
        lattice's shortest path (``shortest``, with the reason in ``fallback``).

    Raises:
        PlanningError: Bad input (not finite, wrong shape, start equal to goal), a start or goal inside an obstacle
            or beyond the reach, or no path on the full lattice either.
    """
    s = settings or LatticeSettings()
    lattice, caps = prepare(start, goal, starts, ends, radii, reach, s, base_center=base_center,
                            base_radius=base_radius)
    found = _dp(lattice, caps, s.max_slope) if s.coarse_factor == 1 else _coarse_to_fine(lattice, caps, s)
    if s.method == "dp" and found is not None and s.coarse_factor > 1:
        found = _dp(lattice, caps, s.max_slope, _ellipsoid(lattice, found[0]))
    if found is not None:
        return LatticePath(lattice.points(np.arange(lattice.shape[0]), found[1][:, 0], found[1][:, 1]),
                           found[0], s.method)
    return _shortest(lattice, caps, transverse_reach(lattice, s.max_slope), s)


def prepare(start: ArrayLike, goal: ArrayLike, starts: ArrayLike, ends: ArrayLike, radii: ArrayLike, reach: float,
            settings: LatticeSettings, *, base_center: ArrayLike = (0.0, 0.0, 0.0),
            base_radius: float = 0.0) -> tuple[Lattice, NDArray]:
    """Validate :func:`plan_path`'s input; return the lattice and the kernels' capsule rows (inflated).

    Raises:
        PlanningError: As :func:`plan_path`, except for a missing path.
    """
    p0, pg = vector("start", start), vector("goal", goal)
    check = obstacle_arrays(starts, ends, radii, base_center, base_radius)
    reach = positive("reach", reach)
    for name, p in (("start", p0), ("goal", pg)):
        if np.linalg.norm(p) > reach:
            raise PlanningError(f"{name} {np.round(p, 4).tolist()} is beyond the reach {reach:.4g} m "
                                f"(|{name}| = {np.linalg.norm(p):.4g} m)")
    if np.linalg.norm(pg - p0) < 1e-9:
        raise PlanningError("the goal is the start end-effector position; nothing to plan")
    lattice = make_lattice(p0, pg, settings, reach)
    return lattice, _capsules(lattice, pg, *check, settings.margin)


def make_lattice(start: NDArray, goal: NDArray, settings: LatticeSettings, reach: float) -> Lattice:
    """The lattice of ``settings.shape`` from ``start`` to ``goal`` [m].

    Nodes beyond ``max((1 - REACH_MARGIN) reach, |start|, |goal|)`` (plus 1 nm of rounding) are excluded.
    """
    cols, nv, nw = settings.shape
    extent = settings.extent or reach
    rmax = max((1.0 - REACH_MARGIN) * reach, float(np.linalg.norm(start)), float(np.linalg.norm(goal))) + 1e-9
    spacing = (float(np.linalg.norm(goal - start)) / (cols - 1), 2.0 * extent / (nv - 1), 2.0 * extent / (nw - 1))
    return Lattice(start, axes(start, goal), settings.shape, spacing, rmax)


def _capsules(lattice: Lattice, goal: NDArray, a: NDArray, b: NDArray, r: NDArray, labels: list[str],
              margin: float) -> NDArray:
    """The kernels' capsule rows ``[a, b, r_inflated, u_min, u_max]``.

    A start or goal inside an obstacle raises; one inside only its margin shrinks that obstacle's inflation to
    :data:`SHRINK` of its distance, so that the path can leave the start and reach the goal.
    """
    grown = r + margin
    for name, p in (("start", lattice.start), ("goal", goal)):
        dist = distances(p, a, b)
        inside = dist <= r
        if inside.any():
            k = int(np.argmax(inside))
            raise PlanningError(f"{name} {np.round(p, 4).tolist()} is inside {labels[k]} (distance {dist[k]:.4g} m "
                                f"from its axis, radius {r[k]:.4g} m)")
        grown = np.minimum(grown, SHRINK * dist)
    ua, ub = (a - lattice.start) @ lattice.frame[0], (b - lattice.start) @ lattice.frame[0]
    return np.column_stack((a, b, grown, np.minimum(ua, ub) - grown, np.maximum(ua, ub) + grown))


def _dp(lattice: Lattice, caps: NDArray, max_slope: float, box: NDArray | None = None):
    """The monotone DP within ``box`` (default the whole lattice): ``(length, (cols, 2) indices)`` or ``None``."""
    cols, nv, nw = lattice.shape
    box = _full_box(lattice) if box is None else box
    d, back = kernels.monotone(lattice.geo(), caps, cols, nv, nw, transverse_reach(lattice, max_slope), box)
    i0, j0 = lattice.centre
    if not np.isfinite(d[i0, j0]):
        return None
    return float(d[i0, j0]), kernels.backtrack(back, i0, j0)


def _full_box(lattice: Lattice) -> NDArray:
    cols, nv, nw = lattice.shape
    return np.tile(np.array([0, nv - 1, 0, nw - 1], dtype=np.int64), (cols, 1))


def coarse_shape(settings: LatticeSettings) -> tuple[int, int, int]:
    """The coarse lattice: ``1 / coarse_factor`` of the fine intervals on each axis, at least 2 x 3 x 3 nodes."""
    f = settings.coarse_factor
    cols, nv, nw = settings.shape
    return max(2, (cols - 1) // f + 1), max(3, (nv - 1) // f + 1), max(3, (nw - 1) // f + 1)


def _coarse_to_fine(lattice: Lattice, caps: NDArray, s: LatticeSettings):
    """Exact DP on the coarse lattice, then the fine DP within ``band`` coarse cells of its path.

    The band doubles until a path is found; where the coarse lattice has none, the whole fine lattice is searched.
    """
    coarse = _resized(lattice, coarse_shape(s))
    found = _dp(coarse, caps, s.max_slope)
    if found is None:
        return _dp(lattice, caps, s.max_slope)
    band = s.band
    while True:
        box = _band(lattice, coarse, found[1], band)
        result = _dp(lattice, caps, s.max_slope, box)
        if result is not None or (box == _full_box(lattice)).all():
            return result
        band *= 2


def _ellipsoid(lattice: Lattice, bound: float) -> NDArray:
    """Per column, the index box about the ellipsoid ``|x - start| + |x - goal| <= bound`` (one cell of slack).

    No node outside it lies on a path of length ``<= bound``, so the optimum searched within it is the optimum.
    """
    cols, nv, nw = lattice.shape
    big, d = 0.5 * bound * (1 + 1e-9) + 1e-12, 0.5 * lattice.spacing[0] * (cols - 1)
    small = np.sqrt(max(big**2 - d**2, 0.0))
    u = np.arange(cols) * lattice.spacing[0] - d
    half = small * np.sqrt(np.clip(1.0 - (u / big) ** 2, 0.0, None))
    box = np.empty((cols, 4), dtype=np.int64)
    for axis, n, centre in ((1, nv, lattice.centre[0]), (2, nw, lattice.centre[1])):
        box[:, 2 * axis - 2] = np.clip(np.floor(-half / lattice.spacing[axis]) - 1 + centre, 0, n - 1)
        box[:, 2 * axis - 1] = np.clip(np.ceil(half / lattice.spacing[axis]) + 1 + centre, 0, n - 1)
    return box


def _resized(lattice: Lattice, shape: tuple[int, int, int]) -> Lattice:
    """The same box (start to goal, +-extent) with ``shape`` nodes."""
    sizes = np.array(lattice.spacing) * (np.array(lattice.shape) - 1)
    return Lattice(lattice.start, lattice.frame, shape, tuple(sizes / (np.array(shape) - 1)), lattice.rmax)


def _band(fine: Lattice, coarse: Lattice, path: NDArray, band: float) -> NDArray:
    """Per fine column, the transverse index box within ``band`` coarse cells of the coarse path (interpolated)."""
    u_fine = np.arange(fine.shape[0]) * fine.spacing[0]
    u_coarse = np.arange(coarse.shape[0]) * coarse.spacing[0]
    box = np.empty((fine.shape[0], 4), dtype=np.int64)
    for axis in (1, 2):
        offset = (path[:, axis - 1] - coarse.centre[axis - 1]) * coarse.spacing[axis]
        x = np.interp(u_fine, u_coarse, offset)
        half, step, centre = band * coarse.spacing[axis], fine.spacing[axis], fine.centre[axis - 1]
        lo = np.floor((x - half) / step + 1e-9) + centre
        hi = np.ceil((x + half) / step - 1e-9) + centre
        box[:, 2 * axis - 2] = np.clip(lo, 0, fine.shape[axis] - 1)
        box[:, 2 * axis - 1] = np.clip(hi, 0, fine.shape[axis] - 1)
    return box


def refinements(lattice: Lattice, settings: LatticeSettings) -> list[Lattice]:
    """Finer lattices to search where ``lattice`` has no path: a passage narrower than its cells is not refused.

    Level ``k`` halves the transverse spacing ``k`` times, down to ``settings.refine_spacing``, with columns
    no farther apart than that; its box about the start-goal line is as wide as ``settings.refine_nodes``
    nodes allow, at most ``lattice``'s. The ladder ends where a box would hold no node beside the line.
    """
    length, extent = lattice.spacing[0] * (lattice.shape[0] - 1), lattice.spacing[1] * (lattice.shape[1] - 1) / 2
    out, h = [], min(lattice.spacing[1:]) / 2
    while settings.refine_nodes and h >= settings.refine_spacing * (1 - 1e-9):
        cols = math.ceil(length / min(lattice.spacing[0], h) - 1e-9) + 1
        half = min(math.floor(extent / h + 1e-9), int((math.sqrt(settings.refine_nodes / cols) - 1) // 2))
        if half < 1:
            break
        shape = (cols, 2 * half + 1, 2 * half + 1)
        out.append(Lattice(lattice.start, lattice.frame, shape, (length / (cols - 1), h, h), lattice.rmax))
        h /= 2
    return out


def _describe(lattice: Lattice) -> str:
    """``101x41x41 (cells 3.0 x 45.0 mm, +-0.9 m)``."""
    cols, nv, nw = lattice.shape
    du, dv, _ = lattice.spacing
    return f"{cols}x{nv}x{nw} (cells {1e3 * du:.1f} x {1e3 * dv:.1f} mm, +-{dv * (nv - 1) / 2:.3g} m)"


def _shortest(lattice: Lattice, caps: NDArray, reach_cells: int, settings: LatticeSettings) -> LatticePath:
    """The full lattice's shortest path, else that of the first of its :func:`refinements` that has one."""
    cols, nv, nw = lattice.shape
    why = (f"no monotone path on the {cols}x{nv}x{nw} lattice (at most {reach_cells} transverse cells per "
           "column); planned on the full lattice (26-neighbourhood) instead")
    tried = []
    for k, grid in enumerate([lattice, *refinements(lattice, settings)]):
        length, chain = kernels.shortest(grid.geo(), caps, *grid.shape)
        if np.isfinite(length):
            if k:
                why = (f"no path on the full {tried[0]} lattice{''.join(f' nor on {t}' for t in tried[1:])}; "
                       f"planned on the refined {_describe(grid)} lattice (26-neighbourhood)")
            return LatticePath(grid.points(*np.unravel_index(chain, grid.shape)), float(length), "shortest", why)
        tried.append(_describe(grid))
    raise PlanningError(f"no path on the full {cols}x{nv}x{nw} lattice either, refinements included (tried "
                        f"{'; '.join(tried)}): the obstacles (inflated by the margin), the base and the reach "
                        "sphere cut the goal off from the start within +-extent; move the obstacles (or, in the "
                        "Python API, widen LatticeSettings.extent or raise its refine_nodes)")


_WARM = False


def warm_up() -> None:
    """Load (or compile) the numba kernels, so that timings exclude it."""
    global _WARM
    if not _WARM:
        caps = np.array([[0.5, 0.0, 0.0, 0.5, 0.0, 0.0, 0.1, 0.4, 0.6]])
        lattice = make_lattice(np.zeros(3), np.array([1.0, 0.0, 0.0]), LatticeSettings((3, 3, 3)), 10.0)
        _dp(lattice, caps, 1.0)
        kernels.shortest(lattice.geo(), caps, 3, 3, 3)
        _WARM = True


__all__ = ["LatticePath", "LatticeSettings", "plan_path"]
