"""tenseg-sim: obstacle-free kinematic control of tensegrity manipulators in MuJoCo."""

from tenseg_sim.outputs.render import select_backend

select_backend()  # before anything imports mujoco: MUJOCO_GL is read at import

__version__ = "0.1.0"
