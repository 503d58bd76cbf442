"""docs/narrow-gap.png: the paper's Fig. 6 situation from a real run (run by `make figures`).

    python scripts/fig_narrow_gap.py [--controller paper] [--out docs/narrow-gap.png]

Runs the shipped `narrow-gap` scenario: the end effector passes between two
obstacles and the body follows it through. Left: the whole motion (planned
path, executed path, the body at eight instants coloured by time). Right: the
gap close up, with the body at sixteen instants.
"""

import argparse

import matplotlib.pyplot as plt
import numpy as np

from tenseg_sim.config.scenario import Scenario
from tenseg_sim.outputs import plots
from tenseg_sim.sim import simulation


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="paper")
    ap.add_argument("--out", default="docs/narrow-gap.png")
    args = ap.parse_args()
    result = simulation.run(Scenario.load("narrow-gap"), args.controller)
    sc, tr, m = result.scenario, result.trajectory.arrays(), result.metrics
    fig, (ax, zoom) = plt.subplots(1, 2, figsize=(13, 6), dpi=110, layout="constrained",
                                   gridspec_kw={"width_ratios": [1.25, 1]})
    frame = plots.content_frame([result])
    for a in (ax, zoom):
        plots.draw_scene(a, sc, result.path, plots.inset(frame))
        plots.draw_paths(a, result)
    plots.draw_snapshots(ax, result, 8)
    plots.set_extent(ax, *frame)
    cmap = plt.get_cmap("viridis")
    for i in np.linspace(0, len(tr["t"]) - 1, 16).astype(int):
        plots.draw_body(zoom, sc, tr["q"][i], color=cmap(tr["t"][i] / tr["t"][-1]), alpha=0.35)
    lo, hi = sc.centers.min(axis=0) - 0.12, sc.centers.max(axis=0) + 0.12
    plots.set_extent(zoom, lo, hi)
    fig.suptitle(f"narrow-gap / {m['controller']}: {'success' if m['success'] else 'stopped'}, "
                 f"{m['contacts']} contacts, min clearance {1e3 * m['min_clearance']:.1f} mm", fontsize=10)
    zoom.set_title("the gap close up: the body at 16 instants (colour: time)", fontsize=10)
    plots.legend_below(ax)
    plots.save(fig, args.out)
    print(f"wrote {args.out}: {m['reason']}, {m['contacts']} contacts, min clearance {m['min_clearance']:.4f} m")


if __name__ == "__main__":
    main()
