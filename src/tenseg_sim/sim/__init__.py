"""The closed loop in MuJoCo: the MJCF model, the contact monitor and the run loop.

Main types: :func:`.model.build` (MJCF via ``MjSpec``), :class:`~.monitor.ContactMonitor`,
:func:`.simulation.run` and its :class:`~.simulation.RunResult`.

Documentation: *The closed loop* (``docs/closed-loop.md``).
"""
