"""What a plan may spend: work budgets, its seed, and the wall-time cap that only guards against a stuck machine.

A joint-space plan's outcome is a function of its inputs: every budget counts work (tip-following's
advances, OMPL's motions checked), never seconds, and every random draw comes from :func:`plan_seed`
(the task, the preset, ``motion.seed`` and the plan's index). Wall time enters only as
:class:`WallCap`, an outer cap per plan (``motion.wall_cap``) far above what the budgets take; when
it ends a search, the error and ``stats["wall_capped"]`` say so, since that outcome depends on the
machine's speed.

More: the documentation's *The global layer* page, *Budgets and seeds* (``docs/global-layer.md``).
"""

from __future__ import annotations

import time
import zlib
from dataclasses import dataclass, field

import numpy as np

from tenseg_sim.config.scenario import Scenario


def plan_seed(scenario: Scenario, preset: str, seed: int, plan: int) -> int:
    """The seed of a plan, the same in any process and after any other run.

    Args:
        scenario: The task: its robot, start, goal and obstacles (not its name, video or faults, so
            that a faulty run plans as its fault-free pair does).
        preset: The preset's name.
        seed: ``motion.seed``.
        plan: The plan's index within the run (0 first, then each replan).

    Returns:
        A seed in ``[0, 2^32)``.
    """
    task = repr((scenario.robot, scenario.start, scenario.goal, scenario.obstacles))  # exact float reprs
    words = [zlib.crc32(task.encode()), zlib.crc32(preset.encode()), seed, plan]
    return int(np.random.SeedSequence(words).generate_state(1)[0])


@dataclass
class WallCap:
    """The outer wall-time cap of one plan (``motion.wall_cap``), started when it is made.

    Attributes:
        seconds: The cap [s].
        start: ``time.perf_counter()`` at the start of the plan [s].
        ended: What the cap ended (``"tip-following"``, ``"rrtconnect search"``, ``"shortcutting"``),
            ``""`` while it has ended nothing.
    """

    seconds: float
    start: float = field(default_factory=time.perf_counter)
    ended: str = ""

    def passed(self) -> bool:
        """Whether the cap has passed."""
        return time.perf_counter() - self.start > self.seconds

    def end(self, what: str) -> str:
        """Record that the cap ended ``what``; the phrase an error says it with."""
        self.ended = self.ended or what
        return (f"stopped by the wall-time cap of {self.seconds:g} s (motion.wall_cap), not by its work budget: "
                f"this outcome depends on the machine's speed")
