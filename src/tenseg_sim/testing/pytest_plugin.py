"""Pytest fixtures for testing controllers on the shipped scenarios and presets (the ``tenseg_sim`` plugin).

Registered as a ``pytest11`` entry point, so every test suite of an environment where tenseg-sim is
installed has them: ``tenseg_scenario`` (each shipped planar scenario), ``tenseg_controller`` (each
shipped preset), ``tenseg_safe_controller`` (each preset with obstacle rows: all but ``pinv``) and
``tenseg_run(scenario, controller)`` (the closed loop once per session for each pair). Pick some
with indirect parametrisation (``@pytest.mark.parametrize("tenseg_scenario", ["free"],
indirect=True)``). Nothing is imported until a test asks for a fixture. Usage: the documentation's
*Testing* page (``docs/testing.md``).
"""

from __future__ import annotations

import pytest

#: Fixtures with one test per shipped scenario or preset.
PARAMETRISED = ("tenseg_scenario", "tenseg_controller", "tenseg_safe_controller")


def _names(fixture: str) -> list[str]:
    if fixture == "tenseg_scenario":
        from tenseg_sim.config.loading import shipped_of

        return shipped_of("planar")
    from tenseg_sim.control.controller import Controller, available
    from tenseg_sim.redundancy import SOLVERS

    names = available()
    if fixture == "tenseg_safe_controller":
        names = [n for n in names if SOLVERS[Controller.load(n).solver].safe]
    return names


def _parametrised_by_test(metafunc: pytest.Metafunc, fixture: str) -> bool:
    for marker in metafunc.definition.iter_markers("parametrize"):
        names = marker.args[0]
        if fixture in ([n.strip() for n in names.split(",")] if isinstance(names, str) else names):
            return True
    return False


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """One test per shipped scenario or preset, unless the test parametrises the fixture itself."""
    for fixture in PARAMETRISED:
        if fixture in metafunc.fixturenames and not _parametrised_by_test(metafunc, fixture):
            names = _names(fixture)
            metafunc.parametrize(fixture, names, indirect=True, ids=names)


@pytest.fixture
def tenseg_scenario(request: pytest.FixtureRequest):
    """A shipped planar :class:`~tenseg_sim.config.scenario.Scenario` (or the one the test names)."""
    from tenseg_sim.config.scenario import Scenario

    return Scenario.load(request.param)


@pytest.fixture
def tenseg_controller(request: pytest.FixtureRequest):
    """A shipped :class:`~tenseg_sim.control.controller.Controller` preset (or the one the test names)."""
    from tenseg_sim.control.controller import Controller

    return Controller.load(request.param)


@pytest.fixture
def tenseg_safe_controller(request: pytest.FixtureRequest):
    """A shipped preset whose solver keeps obstacle rows (or the one the test names)."""
    from tenseg_sim.control.controller import Controller

    return Controller.load(request.param)


@pytest.fixture(scope="session")
def _tenseg_runs() -> dict:
    return {}


@pytest.fixture
def tenseg_run(_tenseg_runs: dict):
    """``run(scenario, controller)``: :func:`tenseg_sim.sim.simulation.run`, once per pair in a session.

    ``scenario`` is a :class:`~tenseg_sim.config.scenario.Scenario` or a name or path; ``controller``
    a :class:`~tenseg_sim.control.controller.Controller` or a preset name or path.
    """
    from tenseg_sim.sim import simulation
    from tenseg_sim.sim.resolve import resolve

    def run(scenario, controller="global"):
        sc, ctl = resolve(scenario, controller)
        key = (sc.to_toml(), repr(ctl))
        if key not in _tenseg_runs:
            _tenseg_runs[key] = simulation.run(sc, ctl)
        return _tenseg_runs[key]

    return run
