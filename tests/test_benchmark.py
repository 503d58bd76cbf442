"""Success-benchmark cases: witnesses pass an independent exact check, the check fires, categories keep their word."""

import numpy as np
import pytest

from tenseg_sim.config.scenario import Obstacle, Scenario
from tenseg_sim.errors import UnknownNameError
from tenseg_sim.robot import body, geometry, kinematics
from tenseg_sim.studies import benchmark
from tenseg_sim.studies.benchmark import WITNESS_CLEARANCE, WITNESS_SELF, witness_ok

#: Seeds generated per category (few: corridors and long chains take seconds each). Corridor seed 6 is wide, 8
#: narrow (seeds 3k + 2): one of each kind, the quickest to generate of seeds 1-8 (2 s and 3 s; seeds 1 and 2: 5 s
#: and 10 s; seed 0, the slowest, adds no kind).
SEEDS = {"clutter": range(3), "blocking": range(2), "corridor": (6, 8), "curled": range(2), "far-goal": range(2),
         "long": range(1)}


@pytest.fixture(scope="module")
def cases():
    return {name: [benchmark.CATEGORIES[name].make(s) for s in seeds] for name, seeds in SEEDS.items()}


def _triangle_gaps(P, Q):
    """Independent reference: distances between filled triangles ``P[k]`` and ``Q[k]``, shape (k,) [m] (numpy)."""
    d = np.minimum(geometry.triangle_distance(P, Q[:, None]).min(axis=1),
                   geometry.triangle_distance(Q, P[:, None]).min(axis=1))  # vertex to triangle, both ways

    def side(o, e, p):
        return (e[..., 0] - o[..., 0]) * (p[..., 1] - o[..., 1]) - (e[..., 1] - o[..., 1]) * (p[..., 0] - o[..., 0])

    A0, A1 = P[:, :, None], np.roll(P, -1, axis=1)[:, :, None]  # edges of P against edges of Q
    B0, B1 = Q[:, None], np.roll(Q, -1, axis=1)[:, None]
    cross = (side(A0, A1, B0) * side(A0, A1, B1) < 0) & (side(B0, B1, A0) * side(B0, B1, A1) < 0)
    return np.where(cross.any(axis=(1, 2)), 0.0, d)


def _clearances(states, robot, centers, radii, far=0.05):
    """Smallest obstacle clearance and smallest distance between non-adjacent links over ``states`` [m].

    Independent of :mod:`tenseg_sim.robot.body`: the triangles of :func:`tenseg_sim.robot.geometry.triangles` (triangle
    ``t`` belongs to link ``(t + 1) // 2``); pairs whose centroids are ``far`` plus both circumradii apart
    are skipped, so the self distance is exact below ``far``.
    """
    tris = np.stack([geometry.triangles(q, robot.a, robot.b) for q in states])  # (S, T, 3, 2)
    obstacle = min(float((geometry.triangle_distance(centers[None, :, None], chunk[:, None]) - radii[None, :, None])
                         .min()) for chunk in np.array_split(tris, max(1, len(tris) // 64)))
    link = (np.arange(tris.shape[1]) + 1) // 2
    i, j = np.nonzero(link[:, None] + 2 <= link[None, :])
    centre = tris.mean(axis=2)
    size = np.linalg.norm(tris - centre[:, :, None], axis=3).max(axis=2)
    lower = np.linalg.norm(centre[:, i] - centre[:, j], axis=2) - size[:, i] - size[:, j]
    s, k = np.nonzero(lower < far)
    itself = float(_triangle_gaps(tris[s, i[k]], tris[s, j[k]]).min(initial=far))
    return obstacle, itself


def _dense(witness, robot, step=0.003):
    """States along the witness's straight motions, about ``step`` of vertex travel apart [m]."""
    out = [witness[:1]]
    for q1, q2 in zip(witness[:-1], witness[1:], strict=True):
        moved = np.linalg.norm(geometry.triangles(q2, robot.a, robot.b) - geometry.triangles(q1, robot.a, robot.b),
                               axis=-1).max()
        k = max(1, int(np.ceil(2 * moved / step)))  # twice the chord: point paths are arcs
        out.append(q1 + np.linspace(0, 1, k + 1)[1:, None] * (q2 - q1))
    return np.vstack(out)


def test_the_independent_reference_agrees_with_the_compiled_geometry(cases):
    for case in cases["curled"] + cases["corridor"]:  # close links and many obstacles
        sc = case.scenario
        r = sc.robot
        for q in (np.asarray(sc.start), case.witness[-1]):
            obstacle, itself = body.configuration_clearance(q, r.a, r.b, sc.centers, sc.radii)
            exact = _clearances(q[None], r, sc.centers, sc.radii, far=1.0)
            assert exact == pytest.approx((obstacle, itself), abs=1e-12)


def test_every_witness_passes_an_independent_dense_exact_check(cases):
    for group in cases.values():
        for case in group:
            sc, w = case.scenario, case.witness
            r = sc.robot
            assert w is not None, case.facts.get("why")
            assert witness_ok(sc, w)
            assert np.allclose(w[0], sc.start, atol=1e-12) and np.abs(w).max() <= r.working_limit
            assert np.linalg.norm(kinematics.forward(w[-1], r.b)[1] - np.asarray(sc.goal)) <= 1e-4
            obstacle, itself = _clearances(w, r, sc.centers, sc.radii)
            assert obstacle >= WITNESS_CLEARANCE and itself >= WITNESS_SELF  # the checked states: full margins
            obstacle, itself = _clearances(_dense(w, r), r, sc.centers, sc.radii)
            assert obstacle >= WITNESS_CLEARANCE / 2, (sc.name, obstacle)  # in between: half of them
            assert itself >= WITNESS_SELF / 2, (sc.name, itself)


def _through_an_obstacle(case):
    """The case with one more small obstacle on the body half-way along a witness motion, clear of every waypoint."""
    sc, w = case.scenario, case.witness
    r = sc.robot
    for k in np.argsort([-np.abs(q2 - q1).sum() for q1, q2 in zip(w[:-1], w[1:], strict=True)]):
        middle = geometry.triangles(0.5 * (w[k] + w[k + 1]), r.a, r.b).mean(axis=1)  # triangle centroids
        for c in middle[::-1]:
            ob = Obstacle((float(c[0]), float(c[1])), 0.005)
            if all(geometry.body_clearance(q, r.a, r.b, [c], [0.005])[0] > WITNESS_CLEARANCE for q in w):
                try:
                    moved = Scenario(sc.name, r, sc.goal, sc.start, (*sc.obstacles, ob))
                except benchmark.ScenarioError:
                    continue
                return moved, int(k)
    raise AssertionError("no place for the obstacle")


def test_witness_ok_fires_on_a_witness_through_an_obstacle_between_clear_waypoints(cases):
    for case in (cases["clutter"][0], cases["curled"][0], cases["corridor"][0]):
        moved, k = _through_an_obstacle(case)
        middle = 0.5 * (case.witness[k] + case.witness[k + 1])
        r = moved.robot
        assert geometry.body_clearance(middle, r.a, r.b, moved.centers, moved.radii).min() < 0  # it collides
        assert witness_ok(case.scenario, case.witness)
        assert not witness_ok(moved, case.witness)


def test_witness_ok_fires_on_a_wrong_start_goal_or_limit(cases):
    case = cases["curled"][0]
    sc, w = case.scenario, case.witness
    lim = sc.robot.working_limit
    shifted = w.copy()
    shifted[0, 0] += 1e-3
    short = w[:-1] if len(w) > 2 else w[:1]
    beyond = np.vstack((w[:1], np.clip(w[1:2] * 50, -2 * lim, 2 * lim), w[1:]))
    for bad in (None, shifted, short, beyond, w[:, :-1]):
        assert not witness_ok(sc, bad)


def test_categories_draw_in_their_ranges(cases):
    n = {name: [c.scenario.robot.segments for c in group] for name, group in cases.items()}
    m = {name: [len(c.scenario.obstacles) for c in group] for name, group in cases.items()}
    assert all(4 <= k <= 24 for k in n["clutter"]) and all(2 <= k <= 8 for k in m["clutter"])
    assert all(30 <= k <= 50 for k in n["long"]) and all(6 <= k <= 12 for k in m["long"])
    assert all(6 <= k <= 20 for k in n["blocking"] + n["far-goal"]) and all(6 <= k <= 16 for k in n["curled"])
    assert all(2 <= k <= 4 for k in m["curled"]) and all(2 <= k <= 6 for k in m["far-goal"])
    for case in cases["curled"]:
        r = case.scenario.robot
        assert np.abs(case.scenario.start).sum() >= 0.7 * r.segments * r.working_limit
    for case in cases["blocking"]:  # an obstacle sits on the straight end-effector segment
        sc = case.scenario
        p0 = kinematics.forward(np.asarray(sc.start), sc.robot.b)[1]
        assert not geometry.segment_circle_clear(p0, np.asarray(sc.goal), sc.centers, sc.radii)


def test_far_goals_lie_at_97_to_99_5_percent_of_the_reach(cases):
    for case in cases["far-goal"]:
        fraction = np.linalg.norm(case.scenario.goal) / case.scenario.robot.reach
        assert 0.97 <= fraction <= 0.995
        assert fraction == pytest.approx(case.facts["goal_fraction"])


def test_corridor_widths_lie_in_the_stated_range_of_the_disk_cover_width(cases):
    kinds = []
    for case in cases["corridor"]:
        sc, f = case.scenario, case.facts
        r = sc.robot
        cover = 2 * (np.hypot(r.a, r.b) + 0.01)
        c, rad = sc.centers, sc.radii
        gaps = np.linalg.norm(c[:, None] - c[None], axis=2) - rad[:, None] - rad[None]
        assert np.isclose(gaps, f["width"], atol=1e-9).any()  # the width is the gap of two wall disks
        ratio = f["width"] / cover
        assert ratio == pytest.approx(f["width_ratio"])
        if f["narrow"]:
            assert 2 * r.a + 2 * WITNESS_CLEARANCE <= f["width"] < cover  # only exact geometry passes
        else:
            assert 1.1 <= ratio <= 1.6
        kinds.append(f["narrow"])
    assert set(kinds) == {False, True}


def test_cases_are_deterministic_in_the_seed(cases):
    again = benchmark.CATEGORIES["curled"].make(0)
    first = cases["curled"][0]
    assert again.scenario == first.scenario and np.array_equal(again.witness, first.witness)
    assert benchmark.cases(1, categories=["curled"])[0].scenario == first.scenario
    assert cases["curled"][1].scenario != first.scenario


def test_an_unknown_category_is_an_error_naming_the_known_ones():
    with pytest.raises(UnknownNameError, match="corridor"):
        benchmark.cases(1, categories=["maze"])
