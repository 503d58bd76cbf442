"""Success benchmark: seeded, witnessed scenarios in six categories, every preset on the same cases.

    python scripts/bench_success.py [--kind planar] [--presets global,paper] [--per-category 25]
                                    [--categories clutter,...] [--seed 0] [--jobs 1] [--json FILE]

``--kind spatial`` runs the spatial categories instead (:mod:`tenseg_sim.studies.spatial_benchmark`:
``clutter``, ``blocking``, ``tube``, ``curled``, ``long``, each case a ``SpatialScenario`` whose witness is
checked with exact 3D geometry, :func:`~tenseg_sim.studies.spatial_witness.spatial_witness_ok`); the
planning-time target is then the spatial issue's 2 s.

Cases come from :mod:`tenseg_sim.studies.benchmark` (``clutter``, ``blocking``, ``corridor``, ``curled``,
``far-goal``, ``long``; case ``i`` of a category has seed ``1000 * seed + i``); each carries a
feasibility witness, a joint path checked with exact link shapes, or is marked refusal-only when none
could be built. Every preset runs every case (:func:`tenseg_sim.sim.simulation.run`); a run that raises
with a :class:`~tenseg_sim.errors.TensegSimError` (e.g. the paper's planner finds no end-effector
path) is a refusal. A run's outcome is ``success``, ``safe stop`` (stopped short, nothing touched),
``refused``, ``unsafe`` (any obstacle contact or self-contact) or ``error`` (any other exception).
Success is counted over the witnessed cases; on a refusal-only case success, a safe stop and a
refusal are right.

Prints, per preset and category: success ``k/N`` with its 95 % Wilson interval, obstacle contacts and
self-contacts (summed over the runs), the median planning time (end-effector path, the global
strategy's rollout and joint-space plans, replans included; a refusal's whole time) and the median
wall time of a run [s], with an overall row; then the median planning time for n <= 24, every
failure with its reason, and for the first preset the issue's targets (>= 95 % overall, >= 90 % in
every category, no contact in any run of a safe preset, every failure safe, median planning time
<= 1 s for n <= 24; 2 s for ``--kind spatial``). ``--jobs`` runs cases in a process pool (generation too).
"""

import argparse
import json
import math
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

from tenseg_sim.control.controller import Controller
from tenseg_sim.errors import TensegSimError
from tenseg_sim.redundancy import make_solver
from tenseg_sim.sim import simulation
from tenseg_sim.studies import benchmark, spatial_benchmark
from tenseg_sim.studies.stats import rate, wilson

#: Categories by ``--kind``, and the target of the median planning time for n <= 24 [s].
KINDS = {"planar": (benchmark.CATEGORIES, 1.0), "spatial": (spatial_benchmark.SPATIAL_CATEGORIES, 2.0)}


def make_case(kind, category, seed):
    return KINDS[kind][0][category].make(seed)


def planning_time(m):
    """End-effector planning, the rollout and every joint-space plan of a run [s]."""
    strategy = m["strategy"] or {}
    rollout = strategy.get("rollout", {}).get("time_s", 0.0)
    return m["plan_time"] + rollout + sum(p.get("time_s", 0.0) for p in strategy.get("plans", []))


def run_case(case, preset):
    """One run, as a flat record."""
    sc = case.scenario
    row = {"case": sc.name, "category": case.category, "seed": case.seed, "preset": preset,
           "segments": sc.robot.segments, "obstacles": len(sc.obstacles), "witnessed": case.witness is not None}
    t = time.perf_counter()
    try:
        m = simulation.run(sc, preset).metrics
    except Exception as exc:  # noqa: BLE001 - a crash is recorded as one, not taken for a refusal
        wall = time.perf_counter() - t
        return {**row, "outcome": "refused" if isinstance(exc, TensegSimError) else "error", "success": False,
                "reason": f"{type(exc).__name__}: {exc}", "contacts": 0, "self_contacts": 0, "snap_throughs": 0,
                "planning_time": wall,
                "wall_time": wall}
    wall = time.perf_counter() - t
    touched = m["contacts"] > 0 or m["self_contacts"] > 0 or m["snap_throughs"] > 0
    outcome = "unsafe" if touched else "success" if m["success"] else "safe stop"
    strategy = m["strategy"] or {}
    return {**row, "outcome": outcome, "success": m["success"], "reason": m["reason"], "contacts": m["contacts"],
            "self_contacts": m["self_contacts"], "snap_throughs": m["snap_throughs"],
            "min_clearance": m["min_clearance"], "min_self_clearance": m["min_self_clearance"],
            "planning_time": planning_time(m), "wall_time": wall,
            "sim_time": m["sim_time"], "drivers": strategy.get("drivers"),
            "rollout": strategy.get("rollout", {}).get("outcome"), "plans": len(strategy.get("plans", [])),
            "planner": m["planner"]}


def median(values):
    return statistics.median(values) if values else float("nan")


def summarise(rows):
    """Success over the witnessed runs, contacts, medians, and the refusal-only runs judged."""
    witnessed = [r for r in rows if r["witnessed"]]
    only = [r for r in rows if not r["witnessed"]]
    ok = sum(r["success"] for r in witnessed)
    lo, hi = wilson(ok, len(witnessed))
    return {"runs": len(rows), "witnessed": len(witnessed), "success": ok, "ci": [lo, hi],
            "rate": rate(ok, len(witnessed)), "contacts": sum(r["contacts"] for r in rows),
            "self_contacts": sum(r["self_contacts"] for r in rows),
            "snap_throughs": sum(r["snap_throughs"] for r in rows),
            "median_planning_time": median([r["planning_time"] for r in rows]),
            "median_wall_time": median([r["wall_time"] for r in rows]),
            "refusal_only": len(only),
            "refusal_only_right": sum(r["outcome"] in ("success", "safe stop", "refused") for r in only)}


def table(rows, presets, categories):
    head = (f"{'preset':8} {'category':9} {'success (95 % CI)':36} {'contacts':>8} {'self':>5} {'snaps':>6} "
            f"{'plan [s]':>8} {'wall [s]':>8}  refusal-only")
    print("\n" + head + "\n" + "-" * len(head))
    out = {}
    for p in presets:
        for cat in [*categories, "overall"]:
            mine = [r for r in rows if r["preset"] == p and cat in (r["category"], "overall")]
            s = out.setdefault(p, {})[cat] = summarise(mine)
            only = f"{s['refusal_only_right']}/{s['refusal_only']} right" if s["refusal_only"] else "-"
            print(f"{p:8} {cat:9} {s['rate']:36} {s['contacts']:>8} {s['self_contacts']:>5} {s['snap_throughs']:>6} "
                  f"{s['median_planning_time']:>8.2f} {s['median_wall_time']:>8.1f}  {only}")
        small = [r["planning_time"] for r in rows if r["preset"] == p and r["segments"] <= 24]
        out[p]["median_planning_time_n_le_24"] = median(small)
    print()
    for p in presets:
        small = out[p]["median_planning_time_n_le_24"]
        print(f"median planning time of {p} for n <= 24: "
              f"{'no case with n <= 24' if math.isnan(small) else f'{small:.2f} s'}")
    return out


def failures(rows, presets):
    for p in presets:
        bad = [r for r in rows if r["preset"] == p and (not r["success"] if r["witnessed"] else
                                                          r["outcome"] in ("unsafe", "error"))]
        print(f"\n{p}: {len(bad)} failure(s)")
        for r in bad:
            mark = "" if r["witnessed"] else " (refusal-only)"
            print(f"  {r['case']}{mark} n={r['segments']} m={r['obstacles']} [{r['outcome']}]: {r['reason']}")


def targets(summary, rows, preset, categories, plan_target=1.0):
    s = summary[preset]
    mine = [r for r in rows if r["preset"] == preset]
    checks = [
        (f"{preset}: >= 95 % overall", s["overall"]["success"] >= 0.95 * s["overall"]["witnessed"]),
        (f"{preset}: >= 90 % in every category", all(s[c]["success"] >= 0.9 * s[c]["witnessed"] for c in categories)),
        (f"{preset}: every failure a safe stop or refusal with a reason",
         all(r["outcome"] in ("safe stop", "refused") and r["reason"] for r in mine if not r["success"])),
        (f"{preset}: median planning time <= {plan_target:g} s for n <= 24",
         None if math.isnan(s["median_planning_time_n_le_24"]) else s["median_planning_time_n_le_24"] <= plan_target),
    ]
    for p, sp in summary.items():
        if make_solver(Controller.load(p).solver).safe:
            o = sp["overall"]
            checks.append((f"{p} (safe): 0 contacts, 0 self-contacts and 0 snap-throughs in every run",
                           o["contacts"] == 0 and o["self_contacts"] == 0 and o["snap_throughs"] == 0))
    print("\ntargets")
    for what, met in checks:  # None: nothing to judge (no case with n <= 24)
        print(f"  {'n/a   ' if met is None else 'met   ' if met else 'MISSED'} {what}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kind", choices=list(KINDS), default="planar")
    ap.add_argument("--presets", default="global,paper")
    ap.add_argument("--per-category", type=int, default=25)
    ap.add_argument("--categories")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json")
    args = ap.parse_args()
    registry, plan_target = KINDS[args.kind]
    presets = args.presets.split(",")
    categories = args.categories.split(",") if args.categories else list(registry)
    for c in categories:
        if c not in registry:
            ap.error(f"unknown category {c!r}; known: {', '.join(registry)}")
    jobs = [(args.kind, c, 1000 * args.seed + i) for c in categories for i in range(args.per_category)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.jobs) if args.jobs > 1 else _Serial() as pool:
        cases = list(pool.map(make_case, *zip(*jobs, strict=True)))
        t_gen = time.perf_counter() - t0
        print(f"{len(cases)} cases ({sum(c.witness is not None for c in cases)} witnessed) generated in "
              f"{t_gen:.0f} s", flush=True)
        runs = [(c, p) for c in cases for p in presets]
        rows = []
        for row in pool.map(run_case, *zip(*runs, strict=True)):
            rows.append(row)
            print(f"{row['case']:14} {row['preset']:7} {row['outcome']:9} plan {row['planning_time']:6.2f} s "
                  f"wall {row['wall_time']:6.1f} s  {row['reason'][:90]}", flush=True)
    summary = table(rows, presets, categories)
    failures(rows, presets)
    targets(summary, rows, presets[0], categories, plan_target)
    print(f"\n{len(rows)} runs; generation {t_gen:.0f} s, total {time.perf_counter() - t0:.0f} s")
    if args.json:
        doc = {"kind": args.kind, "presets": presets, "categories": categories, "per_category": args.per_category,
               "seed": args.seed, "generation_time": t_gen, "summary": summary, "runs": rows,
               "cases": [{"case": c.scenario.name, "category": c.category, "seed": c.seed,
                          "witnessed": c.witness is not None, "facts": c.facts} for c in cases]}
        with open(args.json, "w") as f:
            json.dump(doc, f, indent=1, default=lambda o: o.item() if hasattr(o, "item") else str(o))


class _Serial:
    """In-process stand-in for a pool (``--jobs 1``)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def map(self, fn, *iterables):
        return map(fn, *iterables)


if __name__ == "__main__":
    main()
