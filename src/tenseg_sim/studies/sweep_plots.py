"""Summary figures of a sweep against the number of segments, one line per controller.

Documentation: *Sweeps and studies* (``docs/sweeps.md``).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from tenseg_sim.outputs.plots import save
from tenseg_sim.studies.stats import wilson

#: Panels of the sweep summary: file stem, axis label, statistic of a group of rows.
SWEEP_PANELS = {
    "success_rate": ("success rate (95 % Wilson interval)", lambda rs: np.mean([_true(r["success"]) for r in rs])),
    "speed": ("end-effector speed to the goal [m/s] (mean)", lambda rs: _mean(rs, "speed")),
    "min_clearance": ("min clearance [mm] (median)", lambda rs: _median(rs, "min_clearance", 1e3)),
    "control_step_time": ("control step [us] (median)", lambda rs: _median(rs, "control_step_us", 1.0)),
    "joint_motion": ("joint motion [rad^2] (median)", lambda rs: _median(rs, "joint_motion", 1.0)),
}
#: Fewest episodes of one controller in a bin of n: narrower bins make every point 0, 1/2 or 1.
SWEEP_BIN_EPISODES = 20
#: Fewest points a line keeps when binning (as many as there are values of n, if fewer).
SWEEP_MIN_POINTS = 4
#: Most values of n that each get a tick of their own.
SWEEP_MAX_TICKS = 12
_STYLES = (("o", "-"), ("s", "--"), ("^", ":"), ("D", "-."), ("v", (0, (5, 1))))


def _true(value) -> bool:
    return value is True or str(value).lower() == "true"


def sweep_bins(ns: list[int], per_n: int) -> list[tuple[int, int]]:
    """Consecutive bins ``(lo, hi)`` of the values of n, wide enough to hold :data:`SWEEP_BIN_EPISODES` episodes.

    A bin never takes so many values that fewer than :data:`SWEEP_MIN_POINTS` bins remain (a sweep
    of two values of n keeps both; their intervals then say how little each rests on).

    Args:
        ns: The distinct values of n, sorted.
        per_n: Episodes of one controller per value of n.
    """
    width = max(1, min(-(-SWEEP_BIN_EPISODES // max(1, per_n)), len(ns) // SWEEP_MIN_POINTS))
    return [(ns[k], ns[min(k + width, len(ns)) - 1]) for k in range(0, len(ns), width)]


def sweep_figure(rows: list[dict], panel: str) -> plt.Figure:
    """One summary panel of a sweep (:data:`SWEEP_PANELS`) against n, a line per controller.

    Values of n are binned (:func:`sweep_bins`) so that each point rests on enough episodes; a
    point sits at the mean n of its bin. Each controller has its own marker and dash pattern,
    offset slightly along n so that equal lines stay visible; success has its Wilson interval, a
    band along a line of three points or more, error bars on fewer. The axis spans at least one
    unit of n about the values swept, with a tick at each value (integer ticks beyond
    :data:`SWEEP_MAX_TICKS` values).
    """
    label, stat = SWEEP_PANELS[panel]
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=110, layout="constrained")
    controllers = sorted({str(r.get("controller", "global")) for r in rows})
    binned = False
    for k, c in enumerate(controllers):
        mine = [r for r in rows if str(r.get("controller", "global")) == c and r.get("segments") is not None]
        ns = sorted({int(r["segments"]) for r in mine})
        if not ns:
            continue
        bins = sweep_bins(ns, max(1, len(mine) // len(ns)))
        binned |= any(hi > lo for lo, hi in bins)
        groups = [[r for r in mine if lo <= int(r["segments"]) <= hi] for lo, hi in bins]
        x = np.array([np.mean([int(r["segments"]) for r in g]) for g in groups])
        x = x + (k - (len(controllers) - 1) / 2) * 0.12 * max(1.0, float(bins[0][1] - bins[0][0] + 1))
        marker, dash = _STYLES[k % len(_STYLES)]
        ax.plot(x, [stat(g) for g in groups], marker=marker, ls=dash, ms=4, color=f"C{k}", label=c)
        if panel == "success_rate":
            _interval(ax, x, [stat(g) for g in groups], groups, f"C{k}")
    ax.set_xlabel(f"segments n (bins of >= {SWEEP_BIN_EPISODES} episodes)" if binned else "segments n")
    _n_axis(ax, sorted({int(r["segments"]) for r in rows if r.get("segments") is not None}))
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _interval(ax: plt.Axes, x: np.ndarray, rate: list[float], groups: list[list[dict]], color: str) -> None:
    """The 95 % Wilson interval of each point: a band along three points or more, else error bars."""
    band = np.array([wilson(sum(_true(r["success"]) for r in g), len(g)) for g in groups])
    if len(x) >= 3:
        ax.fill_between(x, band[:, 0], band[:, 1], color=color, alpha=0.15, lw=0)
    else:
        ax.errorbar(x, rate, yerr=np.abs(band.T - rate), fmt="none", ecolor=color, capsize=4, lw=1.2)


def _n_axis(ax: plt.Axes, ns: list[int]) -> None:
    """At least one unit of n about ``ns``; a tick at each value, or integer ticks where there are many."""
    if not ns:
        return
    ax.set_xlim(ns[0] - 0.5, ns[-1] + 0.5)
    if len(ns) <= SWEEP_MAX_TICKS:
        ax.set_xticks(ns)
    else:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def plot_sweep(rows: list[dict], out: str | Path) -> list[Path]:
    """Summary plots of a sweep against the number of segments, one line per controller.

    Writes ``<panel>.png`` for every panel of :data:`SWEEP_PANELS` (success rate, speed, min
    clearance, control step time, joint motion) in ``out``; returns their paths.
    """
    written = []
    for panel in SWEEP_PANELS:
        written.append(Path(out) / f"{panel}.png")
        save(sweep_figure(rows, panel), written[-1])
    return written


def _mean(rows: list[dict], key: str) -> float:
    values = [float(r[key]) for r in rows if _number(r.get(key))]
    return float(np.mean(values)) if values else float("nan")


def _number(value) -> bool:
    if isinstance(value, bool) or value is None or value == "":
        return False
    try:
        return bool(np.isfinite(float(value)))
    except (TypeError, ValueError):
        return False


def _median(rows: list[dict], key: str, scale: float) -> float:
    values = [float(r[key]) * scale for r in rows if _number(r.get(key))]
    return float(np.median(values)) if values else float("nan")
