"""Sweep throughput: episodes per second with 1 and 2 local workers, measured in the same run.

    python scripts/bench_sweep.py [--segments 5:8] [--seeds 0:3] [--json FILE]

The same sweep (random scenarios, controller daqp, no video) runs into a fresh
folder once per worker count; the ratio is against 1 worker.
"""

import argparse
import json
import tempfile
import time

from tenseg_sim.studies.sweep import SweepSpec, parse_range, sweep


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", default="5:8")
    ap.add_argument("--seeds", default="0:3")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--json")
    args = ap.parse_args()
    spec = SweepSpec("random", 3, tuple(parse_range(args.seeds, "seeds", integer=True)),
                     (("segments", tuple(parse_range(args.segments, "segments", integer=True))),
                      ("controller", ("daqp",))))
    episodes = len(spec.episodes())
    rows, base = [], None
    print(f"{episodes} episodes per run")
    print(f"{'workers':>7} {'wall [s]':>9} {'episodes/s':>11} {'speed-up':>9}")
    for w in args.workers:
        with tempfile.TemporaryDirectory() as out:
            t = time.perf_counter()
            sweep(spec, out, workers=w, progress=False)
            wall = time.perf_counter() - t
        rate = episodes / wall
        base = base or rate
        print(f"{w:>7} {wall:9.2f} {rate:11.3f} {rate / base:9.2f}")
        rows.append({"workers": w, "wall_s": wall, "episodes_per_s": rate, "speedup": rate / base})
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
