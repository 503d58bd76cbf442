"""Success benchmark: seeded scenarios in named categories, each carrying a feasibility witness.

A :class:`Case` is a scenario and a witness: a joint path from the start to a configuration on the
goal whose straight motions pass :func:`tenseg_sim.robot.body.motion_clear` with
``WITNESS_CLEARANCE`` from the obstacles and ``WITNESS_SELF`` between non-adjacent links
(:func:`witness_ok`); witnesses come first and the obstacles are placed around them. Categories
(:data:`CATEGORIES`, one class each): ``clutter``, ``blocking``, ``corridor``, ``curled``,
``far-goal``, ``long``; :func:`cases` draws a set. This module holds the registry and re-exports the
public names of :mod:`~tenseg_sim.studies.witness`, :mod:`~tenseg_sim.studies.categories` and
:mod:`~tenseg_sim.studies.corridor`. How the cases are built and the measured tables: the
documentation's *Benchmarks* page (``docs/benchmarks.md``).
"""


from tenseg_sim.errors import ScenarioError, UnknownNameError
from tenseg_sim.studies.categories import ATTEMPTS, SHAPES, Blocking, Case, Category, Clutter, Curled, FarGoal, Long
from tenseg_sim.studies.corridor import Corridor
from tenseg_sim.studies.witness import MIN_RADIUS, STEP, WITNESS_CLEARANCE, WITNESS_SELF, witness_ok

__all__ = ["ATTEMPTS", "CATEGORIES", "MIN_RADIUS", "SHAPES", "STEP", "WITNESS_CLEARANCE", "WITNESS_SELF", "Blocking",
           "Case", "Category", "Clutter", "Corridor", "Curled", "FarGoal", "Long", "ScenarioError", "cases",
           "witness_ok"]


#: Registered categories by name, in table order.
CATEGORIES: dict[str, Category] = {c.name: c for c in (Clutter(), Blocking(), Corridor(), Curled(), FarGoal(),
                                                       Long())}


def cases(count_per_category: int, seed: int = 0, categories: list[str] | None = None) -> list[Case]:
    """``count_per_category`` cases of each category (all by default), deterministic in ``seed``.

    Case ``i`` of a category has seed ``1000 * seed + i``.

    Raises:
        UnknownNameError: A category is not registered.
    """
    names = list(CATEGORIES) if categories is None else list(categories)
    for name in names:
        if name not in CATEGORIES:
            raise UnknownNameError("benchmark category", name, list(CATEGORIES))
    return [CATEGORIES[name].make(1000 * seed + i) for name in names for i in range(count_per_category)]
