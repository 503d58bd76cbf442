"""Faults and model mismatch: success and contacts against each fault's magnitude.

    python scripts/bench_faults.py [--out docs/faults] [--controllers global,paper] [--seeds 0:29]
                                   [--workers 2] [--json FILE]

Scenarios: the shipped ones (default, narrow-gap, free, curl) and the ``random`` generator's
seeds (n = 10, 5 obstacles). Each fault is swept alone, the others off, and all four together at
the same fraction of their targets (0.5, 1 and 2 times: +-20 % stiffness spread, 1 mm rest-length
error, 2 mrad noise, 20 ms delay):

* ``none``: no ``[faults]`` table (the ideal robot; the controller reads MuJoCo's exact state);
* ``zero``: ``sensor_noise = 1e-9`` rad, i.e. the controller for an uncertain robot (estimator,
  integral action, start-up settle, failure detection) on the ideal robot;
* ``stiffness_spread``, ``rest_length_error`` [m], ``sensor_noise`` [rad], ``delay`` [s], ``combined``;
* ``broken``: the left spring of segment 1, n/2 or n breaks at t = 2 s; ``stuck``: that of
  segment n/2 sticks at t = 2 s.

Every episode runs through the sweep machinery (:func:`tenseg_sim.sweep.run_episode`) on a pool of
``--workers`` processes; rows are appended to ``OUT/results.jsonl`` as they finish, so a killed run
resumes where it stopped. Prints the tables and writes ``OUT/faults.png`` (success with Wilson 95 %
bands and episodes with contacts, against each magnitude).
"""

import argparse
import collections
import json
import re
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from tenseg_sim.stats import rate, wilson  # noqa: E402
from tenseg_sim.sweep import Episode, parse_range, run_episode  # noqa: E402

SHIPPED = ("default", "narrow-gap", "free", "curl")
#: Each swept fault: the key and its magnitudes (the target magnitude second).
AXES = {
    "stiffness_spread": (0.1, 0.2, 0.4),
    "rest_length_error": (0.0005, 0.001, 0.002),
    "sensor_noise": (0.001, 0.002, 0.004),
    "delay": (0.01, 0.02, 0.04),
}
#: Fractions of the targets of the combined sweep.
COMBINED = (0.5, 1.0, 2.0)
TARGETS = {key: values[1] for key, values in AXES.items()}
UNITS = {"stiffness_spread": ("", 1.0), "rest_length_error": ("mm", 1e3), "sensor_noise": ("mrad", 1e3),
         "delay": ("ms", 1e3), "combined": ("x targets", 1.0)}
FAILURE_TIME = 2.0


def cases():
    """``(axis, magnitude, overrides)`` of every fault setting."""
    yield "none", 0.0, ()
    yield "zero", 0.0, (("faults.sensor_noise", 1e-9),)
    for key, values in AXES.items():
        for value in values:
            yield key, value, ((f"faults.{key}", value),)
    for frac in COMBINED:
        yield "combined", frac, tuple((f"faults.{k}", v * frac) for k, v in TARGETS.items())


def failures(n):
    """``(axis, segment, overrides)`` of the tendon failures of an n-segment robot."""
    for segment in sorted({1, (n + 1) // 2, n}):
        yield "broken", segment, (("faults.tendon_failure", {"segment": segment, "side": "left",
                                                             "time": FAILURE_TIME, "mode": "broken"}),)
    yield "stuck", (n + 1) // 2, (("faults.tendon_failure", {"segment": (n + 1) // 2, "side": "left",
                                                             "time": FAILURE_TIME, "mode": "stuck"}),)


def episodes(controllers, seeds):
    """Every episode, with its axis and magnitude."""
    bases = [(name, ()) for name in SHIPPED] + [("random", (("seed", s),)) for s in seeds]
    for scenario, seed in bases:
        n = 10 if scenario == "random" else _segments(scenario)
        settings = list(cases()) + list(failures(n))
        for c in controllers:
            for axis, magnitude, sets in settings:
                yield axis, magnitude, Episode(scenario, (("controller", c), *sets, *seed))


def _segments(name):
    from tenseg_sim.scenario import Scenario

    return Scenario.load(name).robot.segments


def _run(job):
    axis, magnitude, ep = job
    return {"axis": axis, "magnitude": magnitude, "scenario_id": _label(ep), **run_episode(ep)}


def _label(ep):
    params = dict(ep.params)
    return f"{ep.scenario}-s{params['seed']}" if "seed" in params else ep.scenario


def run_all(jobs, out, workers):
    """Run the episodes not yet in ``out``; returns every row."""
    done = {}
    if out.exists():
        for line in out.read_text().splitlines():
            row = json.loads(line)
            done[row["episode"]] = row
    todo = [job for job in jobs if job[2].id not in done]
    print(f"{len(jobs)} episodes, {len(todo)} to run", flush=True)
    with out.open("a") as f, ProcessPoolExecutor(max_workers=workers) as pool:
        for k, fut in enumerate(as_completed([pool.submit(_run, job) for job in todo])):
            row = fut.result()
            done[row["episode"]] = row
            f.write(json.dumps(row) + "\n")
            f.flush()
            if k % 20 == 0:
                print(f"  {k + 1}/{len(todo)}: {row['scenario_id']} {row['controller']} {row['axis']} "
                      f"{row['magnitude']:g}: {row['success']} {str(row['reason'])[:80]}", flush=True)
    return list(done.values())


def reason_class(reason):
    reason = str(reason)
    if reason.startswith("fault: segment"):
        return "segment not following"
    if "did not settle" in reason:
        return "did not settle"
    if "looks" in reason and "sensor error" in reason:
        return "off the goal (sensor)"
    return re.sub(r"[\d.]+", "#", reason.split(" (")[0].split(":")[0].split(";")[0])


def _mag(axis, magnitude):
    unit, scale = UNITS.get(axis, ("", 1.0))
    return f"{magnitude * scale:g} {unit}".strip()


def sweep_table(rows, controllers):
    """Success, contacts and stop reasons per axis, magnitude and preset."""
    print(f"\n{'fault':18} {'magnitude':>12} {'preset':7} {'success (95 % CI)':>34} {'contacts':>8} "
          f"{'with':>4} {'median final [mm]':>17}  stops")
    table = []
    for axis in ["none", "zero", *AXES, "combined"]:
        for magnitude in sorted({r["magnitude"] for r in rows if r["axis"] == axis}):
            for c in controllers:
                mine = [r for r in rows if r["axis"] == axis and r["magnitude"] == magnitude and r["controller"] == c]
                if not mine:
                    continue
                ok = sum(bool(r["success"]) for r in mine)
                contacts = sum(int(r.get("contacts") or 0) for r in mine)
                touched = sum(1 for r in mine if r.get("contacts"))
                finals = sorted(1e3 * r["final_error"] for r in mine if r.get("final_error") is not None)
                median = finals[len(finals) // 2] if finals else float("nan")
                stops = collections.Counter(reason_class(r["reason"]) for r in mine if not r["success"])
                table.append({"axis": axis, "magnitude": magnitude, "controller": c, "episodes": len(mine),
                              "successes": ok, "contacts": contacts, "episodes_with_contacts": touched,
                              "median_final_error_mm": median, "stops": dict(stops)})
                print(f"{axis:18} {_mag(axis, magnitude):>12} {c:7} {rate(ok, len(mine)):>34} {contacts:>8} "
                      f"{touched:>4} {median:>17.2f}  {dict(stops.most_common(3))}")
    return table


def failure_table(rows, controllers):
    """Detection, naming, time to stop and contacts after the failure, per mode and segment position."""
    print(f"\n{'failure':8} {'segment':>8} {'preset':7} {'episodes':>8} {'failed':>6} {'named':>6} "
          f"{'stop max [s]':>12} {'stop median [s]':>15} {'contacts after':>14} {'with':>4} {'success':>7}")
    table = []
    for mode in ("broken", "stuck"):
        for where in ("1", "n/2", "n"):
            for c in controllers:
                mine = [r for r in rows if r["axis"] == mode and r["controller"] == c and _where(r) == where]
                if not mine:
                    continue
                report = [r["faults"] for r in mine if isinstance(r.get("faults"), dict)]
                failed = [f for f in report if f.get("failed_at") is not None]
                named = sum(1 for r in mine if str(r["reason"]).startswith(f"fault: segment {int(r['magnitude'])} "))
                stops = sorted(f["stopped_after_failure"] for f in failed)
                after = sum(int(f["contacts_after_failure"] or 0) for f in failed)
                touched = sum(1 for f in failed if f["contacts_after_failure"])
                ok = sum(bool(r["success"]) for r in mine)
                row = {"mode": mode, "segment": where, "controller": c, "episodes": len(mine), "failed": len(failed),
                       "named": named, "stop_max_s": max(stops, default=None),
                       "stop_median_s": stops[len(stops) // 2] if stops else None,
                       "contacts_after_failure": after, "episodes_with_contacts_after": touched, "successes": ok}
                table.append(row)
                fmt = (lambda v: "n/a" if v is None else f"{v:.3f}")
                print(f"{mode:8} {where:>8} {c:7} {len(mine):>8} {len(failed):>6} {named:>6} "
                      f"{fmt(row['stop_max_s']):>12} {fmt(row['stop_median_s']):>15} {after:>14} {touched:>4} "
                      f"{ok:>7}")
    return table


def _where(row):
    n, segment = int(row["segments"]), int(row["magnitude"])
    return "1" if segment == 1 else ("n" if segment == n else "n/2")


def figure(table, controllers, out):
    """Success (Wilson 95 % bands) and episodes with contacts against each magnitude, a column per fault."""
    axes_names = [*AXES, "combined"]
    fig, ax = plt.subplots(2, len(axes_names), figsize=(3.2 * len(axes_names), 6), dpi=110, sharey="row")
    for col, axis in enumerate(axes_names):
        unit, scale = UNITS[axis]
        for c in controllers:
            pts = sorted([r for r in table if r["controller"] == c and r["axis"] in (axis, "none")
                          and (r["axis"] == axis or True)], key=lambda r: (r["magnitude"], r["axis"] != "none"))
            pts = [r for r in pts if r["axis"] == axis or r["axis"] == "none"]
            x = [r["magnitude"] * scale for r in pts]
            p = [r["successes"] / r["episodes"] for r in pts]
            lo, hi = zip(*(wilson(r["successes"], r["episodes"]) for r in pts), strict=True)
            line, = ax[0, col].plot(x, p, "o-", ms=3, label=c)
            ax[0, col].fill_between(x, lo, hi, color=line.get_color(), alpha=0.15)
            ax[1, col].plot(x, [r["episodes_with_contacts"] for r in pts], "o-", ms=3, color=line.get_color(),
                            label=c)
        target = 1.0 if axis == "combined" else TARGETS[axis] * scale
        for row in (0, 1):
            ax[row, col].axvline(target, color="0.5", ls=":", lw=0.8)
            ax[row, col].grid(alpha=0.3)
        ax[1, col].set_xlabel(f"{axis.replace('_', ' ')}" + (f" [{unit}]" if unit else ""))
    ax[0, 0].set_ylabel("success rate (95 % Wilson band)")
    ax[1, 0].set_ylabel("episodes with contacts")
    ax[0, 0].set_ylim(-0.02, 1.02)
    ax[0, 0].legend(fontsize=8)
    fig.suptitle(f"{table[0]['episodes']} scenarios per point; dotted: the target magnitude", fontsize=9)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/faults")
    ap.add_argument("--controllers", default="global,paper")
    ap.add_argument("--seeds", default="0:29")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    controllers = args.controllers.split(",")
    jobs = list(episodes(controllers, parse_range(args.seeds, "--seeds", integer=True)))
    rows = run_all(jobs, out / "results.jsonl", args.workers)
    wanted = {job[2].id for job in jobs}
    rows = [r for r in rows if r["episode"] in wanted]
    table = sweep_table(rows, controllers)
    fails = failure_table(rows, controllers)
    figure(table, controllers, out / "faults.png")
    print(f"\nwrote {out / 'results.jsonl'} and {out / 'faults.png'}")
    if args.json:
        Path(args.json).write_text(json.dumps({"sweep": table, "failures": fails}, indent=1) + "\n")


if __name__ == "__main__":
    main()
