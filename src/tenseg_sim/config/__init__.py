"""Configuration: scenario files and settings tables as frozen, validated values.

Main types: :class:`~.scenario.Scenario`, :class:`~.scenario.Robot`, :class:`~.scenario.Obstacle`
(:mod:`.scenario`), the settings tables of :mod:`.settings`, :class:`~.faults.FaultSettings`, and the
dotted overrides of :mod:`.overrides`. Imports only :mod:`tenseg_sim.robot` and :mod:`tenseg_sim.errors`.

Documentation: *Scenarios* (``docs/scenarios.md``).
"""
