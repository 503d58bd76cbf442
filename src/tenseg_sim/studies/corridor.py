"""Success-benchmark corridor category: curved corridors, their centreline and the tip-following witness.

See :mod:`tenseg_sim.studies.benchmark`. The tip following here is the benchmark's own (along the true
centreline, fixed weights); :mod:`tenseg_sim.motion.tip_following` is the planner's, which differs.

Documentation: *Benchmarks* (``docs/benchmarks.md``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from tenseg_sim.config.scenario import Obstacle, Robot, Scenario
from tenseg_sim.robot import body, kinematics
from tenseg_sim.studies.categories import Category, _robot
from tenseg_sim.studies.witness import WITNESS_CLEARANCE, Retry, _densify, _finish, _pose, _Sweep

#: Tip following holds the joints on the corridor's centreline back to this many ``b`` before its entrance.
_HELD = 6


class Corridor(Category):
    """Curved corridors the distal body must pass through to reach the goal near their closed end, n 10-18.

    The centreline has linearly varying curvature (radius >= 0.3 m, >= 0.5 m for the narrow ones; a
    turn of 0.7 rad where the draw would turn less than 0.35 rad) and a straight lead-in; the goal lies
    3-5 link lengths (``2b``) in, the walls go on for 1-1.5 more and a larger disk caps the end. The
    entrance is placed so that, with the tip at the goal, the links not held on the centreline span
    60-95 % of their length to the lead-in (the corridor must lie 25-95 % of the reach from the base).
    The witness is tip-following: from a configuration with the tip just before the entrance and the
    last joints on the lead-in, bounded least squares (warm-started along the curve, 5 mm steps) keeps
    the end effector on the centreline and the joints behind it on it at chord distances ``b, 2b, ...``,
    so the distal body slides along the centreline; the start is that first configuration bent by a
    random smooth pose. Walls are overlapping disks (spacing 1.1 radii) on both sides at half the width
    from the centreline; disks that the swept body would come closer to than the witness needs are
    dropped (only near the entrance, where the proximal body swings; a draw that would drop one further
    in is drawn again). Seeds ``3k`` and ``3k + 1`` are wide (1.1-1.6 x the disk-cover width
    ``2 (sqrt(a^2+b^2) + 0.01)``), seeds ``3k + 2`` narrow (between ``2a + 2 WITNESS_CLEARANCE`` and
    that width): only exact link geometry passes those. ``facts["width"]`` is the narrowest gap between
    the walls' inner surfaces (disks on opposite sides) [m], ``facts["width_ratio"]`` that over the
    disk-cover width, ``facts["narrow"]`` which kind.
    """

    name = "corridor"

    def build(self, rng: np.random.Generator, seed: int) -> tuple[Scenario, NDArray, dict]:
        """See the class docstring."""
        name = f"{self.name}-{seed:03d}"
        robot = _robot(rng, 10, 18)
        a, b, lim, reach = robot.a, robot.b, robot.working_limit, robot.reach
        cover = 2.0 * (robot.body_radius + 0.01)
        narrow = seed % 3 == 2
        rho = rng.uniform(0.5, 1.0) if narrow else rng.uniform(0.3, 0.8)
        if narrow:
            lo = 2 * a + 2 * (WITNESS_CLEARANCE + 0.0045) + b * b / rho
            width = rng.uniform(lo, 0.99 * cover)
        else:
            width = cover * rng.uniform(1.12, 1.58)
        length = rng.uniform(3.0, 5.0) * 2 * b
        tail = rng.uniform(1.0, 1.5) * 2 * b
        spare = reach - b - length - _HELD * b  # the proximal chain's length at the goal [m]
        if spare < 2 * b:
            raise Retry("the chain is too short for the corridor")
        curve = _Centreline(rng, reach, length + tail, rho, b + rng.uniform(0.6, 0.95) * spare + 0.8 * _HELD * b)
        if not curve.ok:
            raise Retry("the corridor leaves the workspace")
        states = _tip_follow(rng, robot, curve, length)
        q_entry = states[0]
        bend = _pose(rng, robot, rng.uniform(-1.0, 1.0), rng.uniform(0.05, 0.25), rng.uniform(-0.3, 0.3))
        q0 = np.clip(q_entry + rng.uniform(0.3, 1.0) * bend, -0.95 * lim, 0.95 * lim)
        sweep = _Sweep(np.vstack((_densify(np.array([q0, q_entry]), a, b, 0.002)[:-1],
                                  _densify(states, a, b, 0.002))), robot)
        if not sweep.self_clear():
            raise Retry("the witness touches itself")
        r_wall = rng.uniform(0.025, 0.045)
        s = np.arange(0.0, length + tail, 1.1 * r_wall)
        p, nrm = curve.at(s)
        off = 0.5 * width + r_wall
        left, right = p + off * nrm, p - off * nrm
        end, tangent = curve.end()
        cap = end + tangent * (0.5 * width + r_wall) * 0.6
        room = sweep.room(np.vstack((left, right, cap[None])))
        keep = room - sweep.need >= np.append(np.full(2 * len(s), r_wall), 0.5 * width + r_wall)
        base_ok = np.linalg.norm(np.vstack((left, right, cap[None])) - (b, 0.0), axis=1) > (
            r_wall + robot.body_radius + 0.005)
        keep &= base_ok
        where = np.concatenate((s, s, [length + tail]))
        if (~keep & (where > 0.3 * length)).any():
            raise Retry("a wall disk deep in the corridor is in the witness's way")
        radii = np.append(np.full(2 * len(s), r_wall), 0.5 * width + r_wall)
        centres = np.vstack((left, right, cap[None]))
        placed = [Obstacle((float(c[0]), float(c[1])), float(r)) for c, r, k in zip(centres, radii, keep, strict=True)
                  if k]
        kl, kr = keep[:len(s)], keep[len(s):2 * len(s)]
        gaps = np.linalg.norm(left[kl][:, None] - right[kr][None], axis=2) - 2 * r_wall
        measured = float(gaps.min())
        ratio = measured / cover
        if not (((2 * a + 2 * WITNESS_CLEARANCE) / cover <= ratio < 1.0) if narrow else 1.1 <= ratio <= 1.6):
            raise Retry("the walls' gap is outside the category's range")
        return _finish(name, robot, sweep, placed,
                       {"narrow": narrow, "width": measured, "width_ratio": ratio, "cover_width": cover,
                        "min_radius_of_curvature": curve.min_radius, "length": length,
                        "dropped_disks": int((~keep).sum())})


class _Centreline:
    """A curve of linearly varying curvature, sampled every 0.5 mm, with a straight lead-in before ``s = 0``."""

    def __init__(self, rng: np.random.Generator, reach: float, total: float, rho: float, distance: float,
                 lead: float = 1.0) -> None:
        ds = 5e-4
        self.ds, self.lead = ds, lead
        k0, k1 = rng.uniform(-1.0, 1.0, 2) / rho
        if abs(k0 + k1) * 0.5 * total < 0.35:  # make it curve
            k1 = np.sign(k0 + k1 + 1e-12) * 0.7 / total * 2 - k0
        s = np.arange(-lead, total + ds, ds)
        kappa = np.where(s < 0, 0.0, k0 + (k1 - k0) * np.clip(s, 0, None) / total)
        kappa = np.clip(kappa, -1 / rho, 1 / rho)
        phi = rng.uniform(-0.7, 0.7)
        start = distance * np.array([np.cos(phi), np.sin(phi)])
        i0 = int(round(lead / ds))
        turned = np.concatenate(([0.0], np.cumsum(kappa[:-1] * ds)))
        heading = phi + rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 0.9) + turned - turned[i0]
        steps = ds * np.stack((np.cos(heading), np.sin(heading)), axis=1)
        pts = np.concatenate(([[0.0, 0.0]], np.cumsum(steps[:-1], axis=0)))
        self.p = pts - pts[i0] + start
        self.u = np.stack((np.cos(heading), np.sin(heading)), axis=1)
        self.s = s
        self.min_radius = float(1.0 / max(np.abs(kappa).max(), 1e-9))
        dist = np.linalg.norm(self.p[i0:], axis=1)
        self.ok = bool(dist.max() <= 0.95 * reach and dist.min() >= 0.25 * reach)

    def index(self, s: float) -> int:
        """The sample at arc length ``s`` [m]."""
        return int(round((s + self.lead) / self.ds))

    def at(self, s: NDArray) -> tuple[NDArray, NDArray]:
        """Points and left normals at arc lengths ``s`` [m]."""
        i = np.clip(np.round((np.asarray(s) + self.lead) / self.ds).astype(int), 0, len(self.s) - 1)
        u = self.u[i]
        return self.p[i], np.stack((-u[:, 1], u[:, 0]), axis=1)

    def end(self) -> tuple[NDArray, NDArray]:
        """The last point and its unit tangent."""
        return self.p[-1], self.u[-1]

    def behind(self, point: NDArray, i: int, d: float) -> tuple[NDArray, float, int]:
        """The point of the curve at chord distance ``d`` before ``point`` (at or after sample ``i``).

        Returns:
            ``(point, arc length, sample index before it)``; index -1 if the curve is too short.
        """
        lo = max(0, i - int(1.5 * d / self.ds) - 2)
        dist = np.linalg.norm(self.p[lo:i + 1] - point, axis=1)
        far = np.nonzero(dist >= d)[0]
        if not len(far):
            return point, -np.inf, -1
        k = lo + int(far[-1])
        d0, d1 = np.linalg.norm(self.p[k] - point), np.linalg.norm(self.p[k + 1] - point)
        t = (d0 - d) / (d0 - d1) if d0 > d1 else 0.0
        return self.p[k] + t * (self.p[k + 1] - self.p[k]), float(self.s[k] + t * self.ds), k


def _tip_follow(rng: np.random.Generator, robot: Robot, curve: _Centreline, length: float) -> NDArray:
    """Configurations sliding the distal body along ``curve``, the tip from before the entrance to ``length``."""
    n, a, b, lim = robot.segments, robot.a, robot.b, 0.95 * robot.working_limit
    lead = _HELD * b  # joints are held on the curve back to this arc length before the entrance

    def targets(sigma: float) -> list[tuple[int, NDArray, float]]:
        """(point index, target, weight): index n the end effector, j < n the joint centre p_{j+1}."""
        i = curve.index(sigma)
        point = curve.p[i]
        out = [(n, point, 1.0)]
        d = b
        for j in range(n - 1, 2, -1):
            point, s, i = curve.behind(point, i, d)
            if i < 0 or s < -lead:
                break
            out.append((j, point, min(1.0, (s + lead) / (2 * b))))  # joints enter the set gently
            d = 2 * b
        return out

    def solve(q: NDArray, sigma: float, reg: float) -> NDArray:
        tg = targets(sigma)
        idx = np.array([j for j, _, _ in tg])
        goal = np.array([t for _, t, _ in tg])
        w = 1e3 * np.array([wt for _, _, wt in tg])[:, None]  # residuals in mm at full weight
        ref, eye = q.copy(), reg * np.eye(n)

        def res(x: NDArray) -> NDArray:
            joints, ee, _, _ = kinematics.kernel(x, b)
            return np.concatenate(((w * (np.vstack((joints, ee[None]))[idx] - goal)).ravel(), reg * (x - ref)))

        def jac(x: NDArray) -> NDArray:
            _, _, jj, je = kinematics.kernel(x, b)
            return np.vstack(((w[:, :, None] * np.concatenate((jj, je[None]))[idx]).reshape(-1, n), eye))

        sol = least_squares(res, q, jac=jac, bounds=(-lim, lim), xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=60)
        full = np.repeat(w[:, 0] >= 1e3, 2)
        if np.abs(sol.fun[:2 * len(tg)][full]).max() > 0.5:  # [mm]
            raise Retry("the chain cannot follow the corridor")
        return sol.x

    sigma0 = -rng.uniform(0.3, 1.0) * 2 * b
    best = None
    for c in rng.permutation(np.linspace(-0.6, 0.6, 7)):
        try:
            q = solve(np.full(n, c * lim / 2), sigma0, 1e-3)
        except Retry:
            continue
        if body.self_clearance(q, a, b) > 0.05:
            best = q
            break
    if best is None:
        raise Retry("no configuration enters the corridor")
    states = [best]
    for sigma in np.arange(sigma0 + 0.005, length + 1e-9, 0.005):
        states.append(solve(states[-1], sigma, 0.05))
    return np.array(states)
