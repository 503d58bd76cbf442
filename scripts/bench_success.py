"""Success study: 30 random scenarios run with every controller.

    python scripts/bench_success.py [--json FILE]

Scenarios come from `tenseg-sim scenario random` (random_scenario) with
n in {5, 10, 20}, 2-6 obstacles and fixed seeds 0..9 per n. Prints, per
controller, the success rate, total contacts, the smallest clearance, and
the stop reasons of the failures; every failure of a safe controller must be
a safe stop (zero contacts).
"""

import argparse
import collections
import json
import re

from tenseg_sim import simulation
from tenseg_sim.errors import TensegSimError
from tenseg_sim.random_scenario import random_scenario

CONTROLLERS = ("paper", "osqp", "daqp", "pinv")


def scenarios():
    for n in (5, 10, 20):
        for seed in range(10):
            yield random_scenario(n, 2 + (seed % 5), 1000 * n + seed)


def reason_class(reason):
    return re.sub(r"[\d.]+", "#", reason.split(" (")[0].split(":")[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json")
    args = ap.parse_args()
    rows = []
    for sc in scenarios():
        for c in CONTROLLERS:
            try:
                m = simulation.run(sc, c).metrics
                rows.append({"scenario": sc.name, "controller": c, "success": m["success"], "reason": m["reason"],
                             "contacts": m["contacts"], "self_contacts": m["self_contacts"],
                             "min_clearance": m["min_clearance"],
                             "sim_time": m["sim_time"], "segments": sc.robot.segments})
            except TensegSimError as exc:  # e.g. no end-effector path
                rows.append({"scenario": sc.name, "controller": c, "success": False, "reason": f"error: {exc}",
                             "contacts": 0, "self_contacts": 0, "min_clearance": None, "sim_time": 0.0,
                             "segments": sc.robot.segments})
            print(f"{sc.name:24s} {c:6s} {rows[-1]['success']!s:5} contacts={rows[-1]['contacts']:6d} "
                  f"{rows[-1]['reason'][:70]}", flush=True)
    print(f"\n{'controller':10} {'success':>8} {'contacts':>9} {'self':>6} {'min clearance [mm]':>19}  "
          "failures by reason")
    for c in CONTROLLERS:
        mine = [r for r in rows if r["controller"] == c]
        ok = sum(r["success"] for r in mine)
        clear = [r["min_clearance"] for r in mine if r["min_clearance"] is not None]
        reasons = collections.Counter(reason_class(r["reason"]) for r in mine if not r["success"])
        print(f"{c:10} {ok:>4}/{len(mine):<3} {sum(r['contacts'] for r in mine):>9} "
              f"{sum(r['self_contacts'] for r in mine):>6} "
              f"{1e3 * min(clear) if clear else float('nan'):>19.2f}  {dict(reasons)}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
