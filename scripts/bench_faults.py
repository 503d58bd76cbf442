"""Faults and model mismatch: success and contacts against each fault's magnitude.

    python scripts/bench_faults.py [--out docs/faults] [--controllers global] [--seeds 0:29]
                                   [--levels all|targets|past] [--only AXIS[:MAGNITUDE],...] [--workers 1]

Scenarios: the shipped ones (default, narrow-gap, free, curl: every one is a task) and the
``random`` generator's seeds (n = 10, 5 obstacles). Each fault is swept alone, the others off
(``--levels targets``: at its target magnitude only), and all four together at a fraction of
their targets (+-20 % per-spring stiffness spread, 1 mm rest-length error, 2 mrad noise, 20 ms
delay):

* ``none``: no ``[faults]`` table (the ideal robot; the controller reads MuJoCo's exact state);
* ``zero``: ``sensor_noise = 1e-9`` rad, i.e. the controller for an uncertain robot (estimator,
  integral action, derated bandwidth, start-up settle, failure detection) on the ideal robot;
* ``stiffness_spread``, ``rest_length_error`` [m], ``sensor_noise`` [rad], ``delay`` [s], ``combined``
  (the fraction of the targets);
* ``broken``: the left spring of segment 1, n/2 or n breaks at t = 2 s; ``stuck``: that of
  segment n/2 keeps its rest length from t = 2 s (``--levels all`` only).

``--levels past``: past the targets, where the loop may stop but must never touch: each fault at
twice its target (+-40 %, 2 mm, 4 mrad, 40 ms) and 4 mm, all four at twice their targets, and
the broken springs (no stuck one). ``--only sensor_noise:0.004,delay:0.04``: of those, only the
settings named (an axis, or an axis at one magnitude; ``broken:1`` a failure by segment), with the
``none`` case they are paired against.

Episodes run through the sweep machinery (:func:`tenseg_sim.studies.sweep.run_episode`); rows are appended
to ``OUT/results.jsonl`` as they finish (every metric; not committed), so a killed run resumes
where it stopped. Prints the tables and writes ``OUT/episodes.csv`` (one flat row per episode),
``OUT/summary.csv``, ``OUT/failures.csv``, ``OUT/summary.json``, ``OUT/tables.md``,
``OUT/faults.png`` (success with Wilson 95 % bands, and episodes with contacts, against each
magnitude) and ``OUT/failures.png`` (time to the stop and contacts after each broken spring).
"""

import argparse
import collections
import csv
import json
import re
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from scipy.stats import binomtest  # noqa: E402

from tenseg_sim.studies.stats import rate, wilson  # noqa: E402
from tenseg_sim.studies.sweep import Episode, parse_range, run_episode  # noqa: E402

SHIPPED = ("default", "narrow-gap", "free", "curl")
#: Each swept fault: its magnitudes (besides 0, the ``none`` case) and its target.
AXES = {
    "stiffness_spread": (0.1, 0.2, 0.3, 0.5),
    "rest_length_error": (0.0005, 0.001, 0.002, 0.004),
    "sensor_noise": (0.001, 0.002, 0.003, 0.004),
    "delay": (0.01, 0.02, 0.04, 0.08),
}
TARGETS = {"stiffness_spread": 0.2, "rest_length_error": 0.001, "sensor_noise": 0.002, "delay": 0.02}
#: Fractions of the targets of the combined sweep.
COMBINED = (0.5, 1.0, 1.5)
#: ``--levels past``: each fault's magnitudes past its target, and the combined fraction.
PAST = {"stiffness_spread": (0.4,), "rest_length_error": (0.002, 0.004), "sensor_noise": (0.004,), "delay": (0.04,)}
COMBINED_PAST = (2.0,)
UNITS = {"stiffness_spread": ("", 1.0), "rest_length_error": ("mm", 1e3), "sensor_noise": ("mrad", 1e3),
         "delay": ("ms", 1e3), "combined": ("x targets", 1.0)}
FAILURE_TIME = 2.0
ORDER = ["none", "zero", *AXES, "combined"]


def cases(levels):
    """``(axis, magnitude, overrides)`` of every fault setting."""
    yield "none", 0.0, ()
    yield "zero", 0.0, (("faults.sensor_noise", 1e-9),)
    chosen = {"all": AXES, "past": PAST}.get(levels, {key: (value,) for key, value in TARGETS.items()})
    for key, values in chosen.items():
        for value in values:
            yield key, value, ((f"faults.{key}", value),)
    for frac in {"all": COMBINED, "past": COMBINED_PAST}.get(levels, (1.0,)):
        yield "combined", frac, tuple((f"faults.{k}", v * frac) for k, v in TARGETS.items())


def failures(n):
    """``(axis, segment, overrides)`` of the tendon failures of an n-segment robot."""
    for segment in sorted({1, (n + 1) // 2, n}):
        yield "broken", segment, (("faults.tendon_failure", {"segment": segment, "side": "left",
                                                             "time": FAILURE_TIME, "mode": "broken"}),)
    yield "stuck", (n + 1) // 2, (("faults.tendon_failure", {"segment": (n + 1) // 2, "side": "left",
                                                             "time": FAILURE_TIME, "mode": "stuck"}),)


def chosen(setting, only):
    """Whether ``(axis, magnitude, overrides)`` is among ``only`` (``AXIS`` or ``AXIS:MAGNITUDE`` names; none: all)."""
    axis, magnitude = setting[0], setting[1]
    return not only or axis == "none" or any(
        name == axis and (value is None or abs(float(value) - magnitude) < 1e-12) for name, value in only)


def episodes(controllers, seeds, levels, only=()):
    """Every ``(axis, magnitude, episode)`` (of the settings ``only`` names, :func:`chosen`)."""
    from tenseg_sim.config.scenario import Scenario

    bases = [(name, (), Scenario.load(name).robot.segments) for name in SHIPPED]
    bases += [("random", (("seed", s),), 10) for s in seeds]
    for scenario, seed, n in bases:
        broken = [f for f in failures(n) if levels == "all" or f[0] == "broken"]
        settings = [c for c in list(cases(levels)) + (broken if levels != "targets" else []) if chosen(c, only)]
        for c in controllers:
            for axis, magnitude, sets in settings:
                yield axis, magnitude, Episode(scenario, (("controller", c), *sets, *seed))


def _run(job):
    axis, magnitude, ep = job
    params = dict(ep.params)
    label = f"{ep.scenario}-s{params['seed']}" if "seed" in params else ep.scenario
    return {"axis": axis, "magnitude": magnitude, "scenario_id": label, **run_episode(ep)}


def run_all(jobs, out, workers):
    """Run the episodes not yet in ``out``; returns the rows of ``jobs``."""
    done = {}
    if out.exists():
        for line in out.read_text().splitlines():
            row = json.loads(line)
            done[row["episode"]] = row
    todo = [job for job in jobs if job[2].id not in done]
    print(f"{len(jobs)} episodes, {len(todo)} to run", flush=True)
    with out.open("a") as f:
        for k, row in enumerate(_results(todo, workers)):
            done[row["episode"]] = row
            f.write(json.dumps(row) + "\n")
            f.flush()
            if k % 25 == 0:
                print(f"  {k + 1}/{len(todo)}: {row['scenario_id']} {row['controller']} {row['axis']} "
                      f"{row['magnitude']:g}: {row['success']} {str(row['reason'])[:80]}", flush=True)
    return [done[job[2].id] for job in jobs]


def _results(todo, workers):
    if workers <= 1:
        yield from map(_run, todo)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for fut in as_completed([pool.submit(_run, job) for job in todo]):
            yield fut.result()


def reason_class(reason):
    """A short class of a stop reason, for the tables."""
    reason = str(reason)
    if reason.startswith("fault: segment"):
        return "segment not following"
    if "did not settle" in reason:
        return "did not settle"
    if "sensor error" in reason:
        return "off the goal (sensor)"
    if reason.startswith("fault at"):
        return "tracking fault"
    if reason.startswith("no progress"):
        return "stall"
    if "snap-through" in reason:
        return "snap-through"
    return re.sub(r"[\d.]+", "#", reason.split(" (")[0].split(":")[0].split(";")[0])


def _mag(axis, magnitude):
    unit, scale = UNITS.get(axis, ("", 1.0))
    return f"{magnitude * scale:g} {unit}".strip()


def _group(rows, **keys):
    return [r for r in rows if all(r[k] == v for k, v in keys.items())]


def sweep_table(rows, controllers):
    """Success, scenarios lost against no faults, contacts, the largest hinge error and the stop reasons.

    ``lost`` (``gained``): scenarios reached without faults that this setting does not reach (and
    the reverse; the joint-space planner's budgets count work, so only its wall-time cap, when it ends a
    search, makes an outcome depend on the machine);
    ``p``: one-sided exact McNemar test of the paired outcomes, the chance of losing at least
    ``lost`` of the ``lost + gained`` discordant scenarios if the fault made no difference.
    """
    print(f"\n{'fault':18} {'magnitude':>11} {'preset':7} {'success (95 % CI)':>34} {'lost':>4} {'gain':>4} "
          f"{'p':>6} {'contacts':>8} {'with':>4} {'hinge err max [mrad]':>20}  stops")
    reached = {(r["controller"], r["scenario_id"]) for r in rows if r["axis"] == "none" and r["success"]}
    missed = {(r["controller"], r["scenario_id"]) for r in rows if r["axis"] == "none" and not r["success"]}
    table = []
    for axis in ORDER:
        for magnitude in sorted({r["magnitude"] for r in rows if r["axis"] == axis}):
            for c in controllers:
                mine = _group(rows, axis=axis, magnitude=magnitude, controller=c)
                if not mine:
                    continue
                ok = sum(bool(r["success"]) for r in mine)
                lost = sum(1 for r in mine if not r["success"] and (c, r["scenario_id"]) in reached)
                gained = sum(1 for r in mine if r["success"] and (c, r["scenario_id"]) in missed)
                p = binomtest(lost, lost + gained, 0.5, alternative="greater").pvalue if lost + gained else 1.0
                contacts = sum(int(r.get("contacts") or 0) for r in mine)
                touched = sum(1 for r in mine if r.get("contacts"))
                hinge = max((r["faults"]["max_hinge_error"] for r in mine if isinstance(r.get("faults"), dict)),
                            default=None)
                stops = collections.Counter(reason_class(r["reason"]) for r in mine if not r["success"])
                lo, hi = wilson(ok, len(mine))
                table.append({"fault": axis, "magnitude": magnitude, "controller": c, "episodes": len(mine),
                              "successes": ok, "success_low": lo, "success_high": hi, "lost": lost,
                              "gained": gained, "p": p, "contacts": contacts,
                              "episodes_with_contacts": touched, "max_hinge_error_rad": hinge,
                              "stops": json.dumps(dict(stops.most_common()))})
                hinge_text = "" if hinge is None else f"{1e3 * hinge:.1f}"
                print(f"{axis:18} {_mag(axis, magnitude):>11} {c:7} {rate(ok, len(mine)):>34} {lost:>4} {gained:>4} "
                      f"{p:>6.3f} {contacts:>8} "
                      f"{touched:>4} {hinge_text:>20}  {dict(stops.most_common(3))}")
    return table


def drops(table, controllers):
    """Per fault and preset: the first magnitude that loses a scenario reached without faults, and the
    first whose loss is significant (McNemar p < 0.05, :func:`sweep_table`)."""
    print("\nwhere success begins to drop (against no faults):")
    found = []
    for c in controllers:
        for axis in [*AXES, "combined"]:
            pts = sorted(_group(table, fault=axis, controller=c), key=lambda r: r["magnitude"])
            first = next((r["magnitude"] for r in pts if r["lost"] > r["gained"]), None)
            below = next((r["magnitude"] for r in pts if r["p"] < 0.05), None)
            found.append({"fault": axis, "controller": c, "first_net_loss": first, "first_significant": below})
            print(f"  {c:7} {axis:18} more scenarios lost than gained from {_from(axis, first):>22}; "
                  f"significantly (p < 0.05) from {_from(axis, below)}")
    return found


def _from(axis, magnitude):
    return "none up to the largest" if magnitude is None else _mag(axis, magnitude)


def failure_table(rows, controllers):
    """Detection, naming, time to stop and contacts after the failure, per mode and segment position."""
    print(f"\n{'failure':8} {'segment':>7} {'preset':7} {'episodes':>8} {'failed':>6} {'named':>5} {'other':>5} "
          f"{'stop max [s]':>12} {'stop median [s]':>15} {'contacts after':>14} {'with':>4} {'success':>7}")
    table = []
    for mode in ("broken", "stuck"):
        for where in ("1", "n/2", "n"):
            for c in controllers:
                mine = [r for r in _group(rows, axis=mode, controller=c) if _where(r) == where]
                if not mine:
                    continue
                hit = [r for r in mine if _during(r["faults"])]
                named = sum(1 for r in hit if str(r["reason"]).startswith(f"fault: segment {int(r['magnitude'])} "))
                other = sum(1 for r in hit if reason_class(r["reason"]) == "segment not following") - named
                stops = sorted(r["faults"]["stopped_after_failure"] for r in hit)
                after = sum(int(r["faults"]["contacts_after_failure"] or 0) for r in hit)
                touched = sum(1 for r in hit if r["faults"]["contacts_after_failure"])
                ok = sum(bool(r["success"]) for r in mine)
                row = {"mode": mode, "segment": where, "controller": c, "episodes": len(mine), "failed": len(hit),
                       "named": named, "named_other": other, "stop_max_s": max(stops, default=None),
                       "stop_median_s": stops[len(stops) // 2] if stops else None,
                       "contacts_after_failure": after, "episodes_with_contacts_after": touched, "successes": ok}
                table.append(row)
                print(f"{mode:8} {where:>7} {c:7} {len(mine):>8} {len(hit):>6} {named:>5} {other:>5} "
                      f"{_num(row['stop_max_s']):>12} {_num(row['stop_median_s']):>15} {after:>14} {touched:>4} "
                      f"{ok:>7}")
    return table


def _during(faults):
    """Whether the tendon failed while the loop ran (not before the run's end, nor during the final hold)."""
    stop = faults["stopped_after_failure"]
    return faults["failed_at"] is not None and stop is not None and stop >= 0.0


def _num(value):
    return "n/a" if value is None else f"{value:.3f}"


def _where(row):
    n, segment = int(row["segments"]), int(row["magnitude"])
    return "1" if segment == 1 else ("n" if segment == n else "n/2")


def figure(table, controllers, out):
    """Success (Wilson 95 % bands) and episodes with contacts against each magnitude, a column per fault."""
    names = [*AXES, "combined"]
    fig, ax = plt.subplots(2, len(names), figsize=(3.2 * len(names), 6), dpi=110, sharey="row")
    for col, axis in enumerate(names):
        unit, scale = UNITS[axis]
        for c in controllers:
            pts = sorted((r for r in table if r["controller"] == c and r["fault"] in (axis, "none")),
                         key=lambda r: r["magnitude"])
            x = [r["magnitude"] * scale for r in pts]
            line, = ax[0, col].plot(x, [r["successes"] / r["episodes"] for r in pts], "o-", ms=3, label=c)
            ax[0, col].fill_between(x, [r["success_low"] for r in pts], [r["success_high"] for r in pts],
                                    color=line.get_color(), alpha=0.15)
            ax[1, col].plot(x, [r["episodes_with_contacts"] for r in pts], "o-", ms=3, color=line.get_color())
        target = 1.0 if axis == "combined" else TARGETS[axis] * scale
        for row in (0, 1):
            ax[row, col].axvline(target, color="0.5", ls=":", lw=0.8)
            ax[row, col].grid(alpha=0.3)
        ax[1, col].set_xlabel(axis.replace("_", " ") + (f" [{unit}]" if unit else ""))
    ax[0, 0].set_ylabel("success rate (95 % Wilson band)")
    ax[1, 0].set_ylabel("episodes with contacts")
    ax[0, 0].set_ylim(-0.02, 1.02)
    ax[1, 0].set_ylim(-0.5, max(3, max(r["episodes_with_contacts"] for r in table) + 1))
    ax[0, 0].legend(fontsize=8)
    fig.suptitle(f"{table[0]['episodes']} scenarios per point (4 shipped, the rest random); dotted: the target "
                 "magnitude; 0: no faults", fontsize=9)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def failure_figure(rows, controllers, out):
    """Time from each broken spring to the stop, and the contacts after it, by the segment's position."""
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4), dpi=110)
    places = ("1", "n/2", "n")
    for offset, c in enumerate(controllers):
        hit = [r for r in _group(rows, axis="broken", controller=c) if _during(r["faults"])]
        x = [places.index(_where(r)) + 0.15 * offset for r in hit]
        ax[0].plot(x, [1e3 * r["faults"]["stopped_after_failure"] for r in hit], "o", ms=4, alpha=0.5, label=c)
        ax[1].plot(x, [r["faults"]["contacts_after_failure"] for r in hit], "o", ms=4, alpha=0.5, label=c)
    ax[0].axhline(200, color="C3", ls="--", lw=0.8, label="0.2 s")
    ax[0].set_ylabel("failure to stop [ms]")
    ax[1].set_ylabel("contacts after the failure [physics steps]")
    for a in ax:
        a.set_xticks(range(3), [f"segment {p}" for p in places])
        a.grid(alpha=0.3)
    ax[0].set_ylim(0, 220)
    ax[1].set_ylim(bottom=-0.5)
    ax[0].legend(fontsize=8)
    fig.suptitle(f"the left spring breaks at t = {FAILURE_TIME:g} s", fontsize=9)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def markdown(table, fails):
    """The two tables as Markdown (for docs/faults/README.md)."""
    lines = ["| fault | magnitude | preset | success (95 % CI) | lost / gained | p | contacts | episodes with "
             "contacts | largest hinge error [mrad] | stops |", "| --- " * 10 + "|"]
    for r in table:
        hinge = "" if r["max_hinge_error_rad"] is None else f"{1e3 * r['max_hinge_error_rad']:.1f}"
        stops = ", ".join(f"{k} {v}" for k, v in json.loads(r["stops"]).items())
        lines.append(f"| {r['fault']} | {_mag(r['fault'], r['magnitude'])} | {r['controller']} | "
                     f"{rate(r['successes'], r['episodes'])} | {r['lost']} / {r['gained']} | {r['p']:.3f} | "
                     f"{r['contacts']} | "
                     f"{r['episodes_with_contacts']} | "
                     f"{hinge} | {stops} |")
    if fails:
        lines += ["", "| failure | segment | preset | episodes | failed during the run | stopped naming it | "
                      "naming another | stop after failure, max / median [s] | contacts after failure | "
                      "episodes with contacts after | successes |", "| --- " * 11 + "|"]
        for r in fails:
            lines.append(f"| {r['mode']} | {r['segment']} | {r['controller']} | {r['episodes']} | {r['failed']} | "
                         f"{r['named']} | {r['named_other']} | {_num(r['stop_max_s'])} / {_num(r['stop_median_s'])} | "
                         f"{r['contacts_after_failure']} | {r['episodes_with_contacts_after']} | {r['successes']} |")
    return "\n".join(lines) + "\n"


#: Columns of ``episodes.csv``: the row's own, then ``faults.<key>`` of its fault report.
EPISODE_COLUMNS = ("scenario_id", "axis", "magnitude", "controller", "segments", "success", "reason", "contacts",
                   "self_contacts", "min_clearance", "final_error", "max_tracking_error", "sim_time", "wall_time")
FAULT_COLUMNS = ("margin", "bandwidth", "follow_limit", "max_hinge_error", "limp_segment", "failed_at",
                 "stopped_after_failure", "contacts_after_failure")


def episode_rows(rows):
    """One flat row per episode (the committed record; ``results.jsonl`` holds everything)."""
    out = []
    for r in rows:
        faults = r["faults"] if isinstance(r.get("faults"), dict) else {}
        out.append({**{k: r.get(k) for k in EPISODE_COLUMNS}, **{f"faults.{k}": faults.get(k) for k in FAULT_COLUMNS}})
    return out


def write_csv(rows, path):
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/faults")
    ap.add_argument("--controllers", default="global")
    ap.add_argument("--seeds", default="0:29")
    ap.add_argument("--levels", choices=("all", "targets", "past"), default="all")
    ap.add_argument("--only", default="", help="AXIS[:MAGNITUDE],... (e.g. sensor_noise:0.004,delay:0.04)")
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    only = [(*item.split(":", 1), None)[:2] for item in args.only.split(",") if item]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    controllers = args.controllers.split(",")
    jobs = list(episodes(controllers, parse_range(args.seeds, "--seeds", integer=True), args.levels, only))
    rows = run_all(jobs, out / "results.jsonl", args.workers)
    table = sweep_table([r for r in rows if r["axis"] in ORDER], controllers)
    found = drops(table, controllers)
    fails = failure_table(rows, controllers)
    write_csv(table, out / "summary.csv")
    write_csv(episode_rows(rows), out / "episodes.csv")
    (out / "summary.json").write_text(json.dumps({"sweep": table, "drops": found, "failures": fails}, indent=1)
                                      + "\n")
    (out / "tables.md").write_text(markdown(table, fails))
    figure(table, controllers, out / "faults.png")
    written = ["results.jsonl", "episodes.csv", "summary.csv", "summary.json", "tables.md", "faults.png"]
    if fails:
        write_csv(fails, out / "failures.csv")
        failure_figure(rows, controllers, out / "failures.png")
        written += ["failures.csv", "failures.png"]
    print(f"\nwrote {out}: {', '.join(written)}")


if __name__ == "__main__":
    main()
