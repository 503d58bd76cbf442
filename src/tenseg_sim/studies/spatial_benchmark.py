"""Spatial success benchmark: the registry of the spatial categories and :func:`spatial_cases`.

Categories (:data:`SPATIAL_CATEGORIES`, one class each): ``clutter``, ``blocking``, ``tube``,
``curled``, ``long`` (:mod:`~tenseg_sim.studies.spatial_categories`, :mod:`~tenseg_sim.studies.spatial_tube`);
every case carries a witness checked with exact 3D geometry
(:func:`~tenseg_sim.studies.spatial_witness.spatial_witness_ok`) or is refusal-only.

Documentation: *Benchmarks* (``docs/benchmarks.md``, *Spatial*).
"""

from tenseg_sim.errors import UnknownNameError
from tenseg_sim.studies.spatial_categories import Blocking, Clutter, Curled, Long, SpatialCase, SpatialCategory
from tenseg_sim.studies.spatial_tube import Tube
from tenseg_sim.studies.spatial_witness import WITNESS_MARGIN, spatial_witness_ok

__all__ = ["SPATIAL_CATEGORIES", "WITNESS_MARGIN", "SpatialCase", "spatial_cases", "spatial_witness_ok"]

#: Registered spatial categories by name, in table order.
SPATIAL_CATEGORIES: dict[str, SpatialCategory] = {c.name: c for c in (Clutter(), Blocking(), Tube(), Curled(),
                                                                      Long())}


def spatial_cases(count_per_category: int, seed: int = 0, categories: list[str] | None = None) -> list[SpatialCase]:
    """``count_per_category`` cases of each spatial category (all by default), deterministic in ``seed``.

    Case ``i`` of a category has seed ``1000 * seed + i``.

    Raises:
        UnknownNameError: A category is not registered.
    """
    names = list(SPATIAL_CATEGORIES) if categories is None else list(categories)
    for name in names:
        if name not in SPATIAL_CATEGORIES:
            raise UnknownNameError("spatial benchmark category", name, list(SPATIAL_CATEGORIES))
    return [SPATIAL_CATEGORIES[name].make(1000 * seed + i) for name in names for i in range(count_per_category)]
