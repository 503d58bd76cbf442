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


# Closed-loop runs that several test files read (never modify a result: it is shared). Session-scoped: one run
# per xdist worker; the files that share one are put in the same xdist_group (`make test` runs --dist loadgroup).
@pytest.fixture(scope="session")
def narrow_gap_daqp_run():
    """``narrow-gap`` under ``daqp``: tests/test_render.py and tests/test_testing.py (group ``narrow_gap_daqp``)."""
    return simulation.run(Scenario.load("narrow-gap"), "daqp")
