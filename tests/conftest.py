"""Shared fixtures: headless rendering backend and common scenarios."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

from tenseg_sim.config.scenario import Robot, Scenario  # noqa: E402
from tenseg_sim.sim import simulation  # noqa: E402

# hypothesis (tests/test_assembly, geometry, planning, redundancy, reference, simulation, statics): the "ci"
# profile is derandomised (examples fixed by each test's source, the same on every run, no example database),
# loaded when CI is set (.ci/run sets CI=true); "dev" draws afresh. HYPOTHESIS_PROFILE picks either explicitly.
# Tests keep their own max_examples and deadline; a profile only sets what they leave open.
# Both derive from hypothesis's own "default" profile (hypothesis itself loads a "ci" profile, replaced here, when CI
# is in the environment at all, and a profile registered without a parent derives from the loaded one).
settings.register_profile("ci", settings.get_profile("default"), derandomize=True, database=None, print_blob=True)
settings.register_profile("dev", settings.get_profile("default"))
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))


@pytest.fixture
def robot() -> Robot:
    return Robot(segments=10, a=0.03, b=0.05)


@pytest.fixture
def default_scenario() -> Scenario:
    return Scenario.load("default")


# Closed-loop runs that several tests read (never modify a result: it is shared). Session-scoped: one run per
# xdist worker; files that share one are put in the same xdist_group (`make test` runs --dist loadgroup).
@pytest.fixture(scope="session")
def shipped_run():
    """``shipped_run(name, controller)``: the run of a shipped scenario under a preset, made once per session."""
    cache = {}

    def get(name: str, controller: str):
        if (name, controller) not in cache:
            cache[name, controller] = simulation.run(Scenario.load(name), controller)
        return cache[name, controller]

    return get


@pytest.fixture(scope="session")
def narrow_gap_daqp_run(shipped_run):
    """``narrow-gap`` under ``daqp``: tests/test_render.py and tests/test_testing.py (group ``narrow_gap_daqp``)."""
    return shipped_run("narrow-gap", "daqp")


def pytest_collection_modifyitems(items):
    """Keep a module's tests on one xdist worker where they share a module-scoped fixture (made once, not per worker).

    ``--dist loadgroup`` spreads the other tests one by one; an explicit ``xdist_group`` mark wins.
    """
    for item in items:
        if item.get_closest_marker("xdist_group") is not None:
            continue
        defs = getattr(item, "_fixtureinfo", None)
        if defs is not None and any(d.scope == "module" for ds in defs.name2fixturedefs.values() for d in ds):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
