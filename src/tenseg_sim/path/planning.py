"""Collision-free end-effector path planning (paper Section 3).

:func:`plan` lays a :class:`~tenseg_sim.path.grid.Grid` from the start end effector to the goal,
solves the shortest-path problem (7) by dynamic programming (8) and returns a :class:`PlannedPath`.
Methods: ``exact`` (default; the optimum, the search pruned to the ellipse that a coarse-to-fine
incumbent bounds), ``naive`` (the plain recursion, the reference), ``coarse-to-fine`` (the
paper's speed-up, Fig. 4; never shorter than ``exact``) and ``visibility`` (the exact shortest path
in any direction, :mod:`tenseg_sim.path.visibility`; no grid). The grid methods' paths are
monotone along the start-goal direction, like the paper's; where no monotone path exists they
fall back to ``visibility`` unless ``planner.fallback`` is false, and
:attr:`PlannedPath.fallback` says why. :func:`resample` resamples a path at a fixed arc length.

More: the documentation's *End-effector path* page (``docs/path-planning.md``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.config.settings import PLANNER_METHODS, PlannerSettings
from tenseg_sim.errors import PlanningError
from tenseg_sim.path import dynamic_programming, visibility
from tenseg_sim.path.grid import (
    Circles,
    Grid,
    blocked,
    blocked_by_obstacle,
    inflated_circles,
    make_grid,
    why_blocked,
    workspace_radius,
)


@dataclass(frozen=True)
class PlannedPath:
    """A planned end-effector path.

    Attributes:
        waypoints: One node per grid column, shape (cols, 2) [m]; for
            ``visibility``, the tangent segments with each arc replaced by a
            polygon outside its circle, within 0.1 mm of it, shape (k, 2) [m].
        rows: Row index of each waypoint (empty for ``visibility``).
        length: Length of the polyline, the cost (7) [m]; for ``visibility``
            the exact length of its segments and arcs (the polyline is a little
            longer).
        method: Method that produced it.
        grid: The fine grid (for ``visibility`` only the plot's frame).
        circles: The inflated circles it clears.
        time_s: Wall time of the search [s], excluding the one-off kernel
            loading of :func:`warm_up`; after a fallback, of both searches.
        coarse: For coarse-to-fine, the coarse path (else ``None``).
        fallback: Why ``visibility`` replaced the requested grid method (the
            grid search's no-path message), or ``None`` if it did not.
    """

    waypoints: NDArray
    rows: NDArray
    length: float
    method: str
    grid: Grid
    circles: Circles
    time_s: float
    coarse: PlannedPath | None = None
    fallback: str | None = None

    def to_json(self) -> dict:
        """The ``path.json`` document (metres, seconds).

        ``grid`` is ``null`` for ``visibility``; ``fallback`` is there only after a fallback.
        """
        grid = None if self.method == "visibility" else [self.grid.rows, self.grid.cols]
        doc = {"waypoints": self.waypoints.tolist(), "length": self.length, "method": self.method, "grid": grid,
               "time_s": self.time_s}
        return doc if self.fallback is None else {**doc, "fallback": self.fallback}


def _geometry(grid: Grid, circles: Circles, max_radius: float) -> tuple[NDArray, NDArray]:
    uh, vh = grid.axes
    geo = np.array([*grid.start, *uh, *vh, grid.du, grid.dv, grid.start_row, max_radius])
    cu = (circles.centers - grid.start) @ uh
    circ = np.column_stack((circles.centers, cu, circles.radii))
    return geo, circ


def _search(grid: Grid, circles: Circles, max_radius: float, kernel, lo: NDArray, hi: NDArray):
    geo, circ = _geometry(grid, circles, max_radius)
    d, back = kernel(geo, circ, grid.rows, grid.cols, lo, hi)
    i0 = grid.start_row
    if not np.isfinite(d[i0]):
        return None
    return float(d[i0]), dynamic_programming.backtrack(back, lo, i0)


def _check_ends(grid: Grid, circles: Circles, max_radius: float) -> None:
    for name, point, is_blocked in (
        ("start", grid.start, blocked_by_obstacle(grid.start, circles)),
        ("goal", grid.goal, blocked_by_obstacle(grid.goal, circles) or np.linalg.norm(grid.goal) > max_radius),
    ):
        if is_blocked:
            raise PlanningError(f"{name} end effector {np.round(point, 4).tolist()} is blocked: "
                                f"{why_blocked(point, circles, max_radius)}")


def _no_path(grid: Grid, circles: Circles, max_radius: float) -> PlanningError:
    for j in range(1, grid.cols - 1):
        if blocked(grid.points(np.arange(grid.rows), np.full(grid.rows, j)), circles, max_radius).all():
            return PlanningError(f"no path: column {j} of {grid.cols} (u = {j * grid.du:.4g} m from the start "
                                 f"towards the goal) is fully blocked; widen planner.width, move obstacles or "
                                 f"use planner.method = \"visibility\"")
    return PlanningError(f"no collision-free path on the {grid.rows}x{grid.cols} grid "
                         "(obstacles close every monotone route); try a finer grid, a wider planner.width or "
                         "planner.method = \"visibility\"")


def _band(grid: Grid, coarse: PlannedPath, band: float) -> tuple[NDArray, NDArray]:
    cg = coarse.grid
    v_coarse = (coarse.rows - cg.start_row) * cg.dv
    u_fine = np.arange(grid.cols) * grid.du
    v = np.interp(u_fine, np.arange(cg.cols) * cg.du, v_coarse)
    half = band * cg.dv
    lo = np.floor((v - half) / grid.dv) + grid.start_row
    hi = np.ceil((v + half) / grid.dv) + grid.start_row
    return (np.clip(lo, 0, grid.rows - 1).astype(np.int64), np.clip(hi, 0, grid.rows - 1).astype(np.int64))


def _coarse_shape(settings: PlannerSettings) -> tuple[int, int]:
    if settings.coarse != (0, 0):
        return settings.coarse
    rows, cols = settings.grid
    return max(9, rows // 10) | 1, max(5, cols // 10)


_WARM = False


def warm_up() -> None:
    """Load (or compile) the numba kernels, so that timings exclude it (~0.2 s from cache)."""
    global _WARM
    if not _WARM:
        geo = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.5, 0.5, 1.0, 10.0])
        circ = np.array([[0.5, 5.0, 0.5, 0.1]])
        bounds = np.zeros(3, np.int64), np.full(3, 2, np.int64)
        for kernel in (dynamic_programming.exact, dynamic_programming.naive):
            _, back = kernel(geo, circ, 3, 3, *bounds)
            dynamic_programming.backtrack(back, bounds[0], 1)
        _WARM = True


def plan(scenario: Scenario, settings: PlannerSettings | None = None) -> PlannedPath:
    """Plan the shortest collision-free end-effector path.

    Args:
        scenario: Start pose (its end effector is ``p0``), goal and obstacles.
        settings: Grid, method, margin, width, fallback; default the scenario's ``[planner]`` keys over the defaults.

    Returns:
        The optimal :class:`PlannedPath` for ``exact``/``naive`` (among monotone
        grid paths) and ``visibility`` (among all paths); a valid one for
        ``coarse-to-fine``. A grid method that finds no monotone path returns
        the ``visibility`` path, with the reason in ``fallback``.

    Raises:
        PlanningError: Grid too small, goal outside the workspace, or no path
            (the visibility planner says which obstacles enclose the goal; with
            ``fallback = false``, which grid column is fully blocked, if one is).
    """
    s = settings or scenario.planner.settings()
    if s.method not in PLANNER_METHODS:
        raise PlanningError(f"unknown planner method {s.method!r}; available: {', '.join(PLANNER_METHODS)}")
    grid = make_grid(scenario, *s.grid, width=s.width)
    circles = inflated_circles(scenario, s.margin)
    rmax = workspace_radius(scenario)
    _check_ends(grid, circles, rmax)
    if s.method == "visibility":
        return _visibility(grid, circles, rmax, time.perf_counter())
    warm_up()
    t0 = time.perf_counter()
    if s.method == "naive":
        result, coarse = _search(grid, circles, rmax, dynamic_programming.naive, *_full(grid)), None
    else:
        coarse_grid = make_grid(scenario, *_coarse_shape(s), width=s.width)
        result, coarse = _coarse_to_fine(grid, coarse_grid, circles, rmax, s.band)
        if s.method == "exact" and result is not None:
            result = _search(grid, circles, rmax, dynamic_programming.exact, *_ellipse(grid, result[0]))
    if result is not None:
        return _path(grid, circles, result, s.method, time.perf_counter() - t0, coarse)
    no_path = _no_path(grid, circles, rmax)
    if not s.fallback:
        raise no_path
    return _visibility(grid, circles, rmax, t0, fallback=f"{s.method}: {no_path}")


def _visibility(grid: Grid, circles: Circles, rmax: float, t0: float, fallback: str | None = None) -> PlannedPath:
    route = visibility.shortest_path(grid.start, grid.goal, circles, rmax)
    return PlannedPath(route.waypoints, np.empty(0, np.int64), route.length, "visibility", grid, circles,
                       time.perf_counter() - t0, fallback=fallback)


def _path(grid: Grid, circles: Circles, result: tuple[float, NDArray], method: str, elapsed: float,
          coarse: PlannedPath | None = None) -> PlannedPath:
    length, rows = result
    return PlannedPath(grid.points(rows, np.arange(grid.cols)), rows, length, method, grid, circles, elapsed, coarse)


def _full(grid: Grid) -> tuple[NDArray, NDArray]:
    return np.zeros(grid.cols, np.int64), np.full(grid.cols, grid.rows - 1, np.int64)


def _coarse_to_fine(grid: Grid, coarse_grid: Grid, circles: Circles, rmax: float, band: float):
    """Coarse exact DP, then the fine DP within ``band`` coarse cells, widened until it succeeds."""
    t0 = time.perf_counter()
    found = _search(coarse_grid, circles, rmax, dynamic_programming.exact, *_full(coarse_grid))
    if found is None:  # a passage too narrow for the coarse grid: search the whole fine grid
        return _search(grid, circles, rmax, dynamic_programming.exact, *_full(grid)), None
    coarse = _path(coarse_grid, circles, found, "exact", time.perf_counter() - t0)
    while True:
        lo, hi = _band(grid, coarse, band)
        result = _search(grid, circles, rmax, dynamic_programming.exact, lo, hi)
        if result is not None or ((lo == 0).all() and (hi == grid.rows - 1).all()):
            return result, coarse
        band *= 2


def _ellipse(grid: Grid, bound: float) -> tuple[NDArray, NDArray]:
    """Per-column row bounds of the nodes with ``|x - p0| + |x - pg| <= bound`` (one row of slack)."""
    big, d = 0.5 * bound * (1 + 1e-9) + 1e-12, 0.5 * grid.length
    small = np.sqrt(max(big**2 - d**2, 0.0))
    u = np.arange(grid.cols) * grid.du - d
    half = small * np.sqrt(np.clip(1.0 - (u / big) ** 2, 0.0, None))
    lo = np.floor(-half / grid.dv) - 1 + grid.start_row
    hi = np.ceil(half / grid.dv) + 1 + grid.start_row
    return np.clip(lo, 0, grid.rows - 1).astype(np.int64), np.clip(hi, 0, grid.rows - 1).astype(np.int64)


def resample(waypoints: NDArray, step: float) -> NDArray:
    """Points along a polyline at a fixed arc-length step.

    Args:
        waypoints: Polyline vertices, shape (k, 2) [m].
        step: Arc-length spacing [m] (> 0).

    Returns:
        Shape (p, 2): the first vertex, then every ``step`` metres, and the last
        vertex (the final spacing may be shorter).
    """
    if not step > 0:
        raise PlanningError(f"resample step must be > 0 m, got {step!r}")
    seg = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(seg)))
    targets = np.append(np.arange(0.0, s[-1], step), s[-1])
    return np.column_stack([np.interp(targets, s, waypoints[:, k]) for k in range(2)])


__all__ = ["PlannedPath", "plan", "resample"]
