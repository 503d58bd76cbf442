"""Success benchmark: seeded scenarios in named categories, each carrying a feasibility witness.

A :class:`Case` is a scenario and a **witness**: a joint path (waypoints, straight joint-space
motions between) from the start pose to a configuration whose end effector is on the goal
(within 0.1 mm), every joint within the working limit, checked with the exact link shapes:
every motion between consecutive waypoints passes :func:`tenseg_sim.robot.body.motion_clear` with
``WITNESS_CLEARANCE`` from the obstacles and ``WITNESS_SELF`` between non-adjacent links
(:func:`witness_ok`). Conservative advancement checks its states with these full margins and
guarantees half of them in between, so along the whole witness every link keeps at least 12 mm
from every obstacle and non-adjacent links at least 10 mm apart: no less than the 10 mm margins of
the ``global`` preset's exact rows (``obstacle_clearance``, ``self_distance``); the sampled path the
witness was shortened from keeps at least 25 mm from the obstacles at every sample, more than the
joint-space planner's 15 mm ``motion.margin``. A witnessed case is feasible for the global preset
as configured, not merely in principle; the paper's disk rows may still rule it out (the narrow
corridors are built so). A case whose witness could not be built is still generated and run, but
only a refusal, a safe stop or success is its right answer.

Witnesses come first, the obstacles are put around them. A category draws the start, the goal
configuration and via configurations, samples the smooth joint path through them
(monotone cubic per joint, so within the working limit) so densely that no body point moves more
than a few millimetres between samples, and places every obstacle at least ``WITNESS_CLEARANCE``
plus that step plus a random extra from every sampled body state (``_Sweep.room``, exact link
shapes), aimed at the category's geometry: on the body of the straight joint motion start -> goal
(the obvious motion), on the straight end-effector segment, or just beside the swept body. The
corridor category slides the distal body along a curved centreline instead (tip following, below).
The dense path is shortened greedily (a straight motion replaces a run of samples where
:func:`~tenseg_sim.robot.body.motion_clear` accepts it) and the result checked by :func:`witness_ok`;
the scenario must pass :class:`~tenseg_sim.config.scenario.Scenario` validation. Any failure draws again
(up to ``ATTEMPTS`` times, deterministically in the seed). Validation refuses some witnessed draws
(its goal check's inverse kinematics misses clear goal configurations deep in corridors); they are
drawn again too and counted in ``facts["refused_by_validation"]``.

Categories (:data:`CATEGORIES`, one class each, registered once): ``clutter``, ``blocking``,
``corridor``, ``curled``, ``far-goal``, ``long``; see each class. :func:`cases` draws a set.

Modules: this one holds the registry and re-exports the public names; :mod:`~tenseg_sim.studies.witness`
the witness check, the swept body and obstacle placement; :mod:`~tenseg_sim.studies.categories`
:class:`Case`, :class:`Category` and the categories but the corridor, which is in
:mod:`~tenseg_sim.studies.corridor` with its centreline and tip following (the benchmark's own, along the
true centreline with fixed weights; :mod:`tenseg_sim.motion.tip_following`, the planner's, differs in its
targets, weights and clearance rows, so it is not reused: the cases would change).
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
