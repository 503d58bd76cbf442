"""The robot's geometry, kinematics and statics: pure functions of joint angles and segment sizes.

Modules: :mod:`.segment` (one dual-triangle segment: limits, spring lengths, mass), :mod:`.kinematics`
(forward kinematics and Jacobians), :mod:`.body` (exact link shapes, distances and clearances),
:mod:`.geometry` (disk covers and triangle primitives), :mod:`.statics` (joint angle <-> rest lengths),
:mod:`.inverse_kinematics` (clear configurations on a goal). The spatial chain (``docs/spatial.md``):
:mod:`.spatial_kinematics` (yaw-pitch forward kinematics and Jacobians), :mod:`.spatial_body` (its
triangles, distances to capsules and between links) on :mod:`.gjk` (hull distances). Imports nothing
of the package but :mod:`tenseg_sim.errors`.

Documentation: *Conventions* (``docs/conventions.md``).
"""
