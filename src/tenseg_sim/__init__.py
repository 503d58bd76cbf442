"""tenseg-sim: obstacle-free kinematic control of tensegrity manipulators in MuJoCo."""

__version__ = "0.1.0"
