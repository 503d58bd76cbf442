"""The controller: a preset, its kinematic reference, the drivers it follows and the joint tracker.

Main types: :class:`~.controller.Controller` (a preset), :class:`~.reference.Reference`,
:class:`~.drivers.Driver` and its subclasses, :class:`~.governor.Governor`, :class:`~.tracking.Tracker`,
:class:`~.kalman.HingeFilter` (the state estimate with faults); :func:`.diagnosis.diagnose` says what
held a stopped run back; :mod:`.braking` holds a segment that stopped following its command.

Documentation: *The closed loop* (``docs/closed-loop.md``).
"""
