"""MJCF generator of the spatial chain and its scene (:class:`mujoco.MjSpec`, the planar model's conventions).

Main functions: :func:`build`, :func:`compile_model`, :func:`scene_xml`, :func:`write` and
:func:`robot_filename`, as in :mod:`tenseg_sim.sim.model`. Bodies ``link_k`` on ``hinge_k`` (about
``z`` for odd ``k``, ``y`` for even ``k``: ``docs/spatial.md``), each carrying the distal triangle of
module ``k`` (geom ``link_k_upper``) and the proximal one of module ``k + 1`` (``link_k_lower``),
each in its module's plane; sites ``link_k_upper_left``/``right`` and ``link_k_lower_left``/``right``
at their base vertices; tendons and actuators ``spring_k_left``/``right`` from
``link_{k-1}_lower_<side>`` to ``link_k_upper_<side>``; site ``end_effector``; keyframe ``home``
(the start pose and :func:`tenseg_sim.robot.spatial_statics.commands`). Non-adjacent links collide;
obstacles are static spheres and capsules (``contype 0, conaffinity 1``). Gravity ``-9.81 z`` when
the robot's ``gravity`` is on, else none. Cameras ``oblique`` (three-quarter view) and ``top``
frame the base, the start pose, the goal and the obstacles; the floor lies below them.

Documentation: *The spatial manipulator* (``docs/spatial.md``).
"""

from __future__ import annotations

import mujoco
import numpy as np

from tenseg_sim.config.spatial_scenario import Capsule, SpatialRobot, SpatialScenario
from tenseg_sim.robot import spatial_kinematics, spatial_statics
from tenseg_sim.robot.segment import THICKNESS
from tenseg_sim.sim import model as planar
from tenseg_sim.sim.model import OFFSCREEN, TIMESTEP, Generator

#: Direction from the scene's centre to the ``oblique`` camera (front left, above).
OBLIQUE = (-0.55, -0.65, 0.55)
#: Vertical field of view of both cameras [deg].
FOVY = 45.0
#: Padding of the framed points, as a fraction of the reach.
PAD = 0.1

_H = np.sqrt(0.5)
#: Orientations of the triangle mesh: (plane, flipped) -> quaternion. A yaw module's triangles lie in
#: the xy-plane, a pitch module's in the xz-plane (rotated by 90 deg about x); a flipped triangle
#: (apex towards -x: the proximal one of the next module) is turned by pi about its plane's normal.
_QUATS = {("yaw", False): [1.0, 0.0, 0.0, 0.0], ("yaw", True): [0.0, 0.0, 0.0, 1.0],
          ("pitch", False): [_H, _H, 0.0, 0.0], ("pitch", True): [0.0, 0.0, _H, _H]}


def robot_filename(robot: SpatialRobot) -> str:
    """File name of a spatial robot model, ``tenseg_spatial_<n>.xml``."""
    return f"tenseg_spatial_{robot.segments}.xml"


def _plane(k: int) -> str:
    """Module ``k``'s kind: ``yaw`` (odd ``k``, hinge about local ``z``) or ``pitch`` (even ``k``, local ``y``)."""
    return "yaw" if k % 2 else "pitch"


def _left(k: int, a: float) -> np.ndarray:
    """``a w_k``: the left base vertex of module ``k``'s triangles from their base centre (link frame) [m]."""
    return np.array([0.0, a, 0.0]) if k % 2 else np.array([0.0, 0.0, -a])


def _add_triangle(body: mujoco.MjsBody, spec: mujoco.MjSpec, name: str, module: int, apex: float,
                  robot: SpatialRobot, flip: bool) -> None:
    """Visual and collision geoms of a triangle of ``module`` with its apex at ``x = apex``, and its base-vertex sites.

    The triangle points along ``+x`` from its apex (the distal one of its module) or, ``flip``, along
    ``-x`` (the proximal one).
    """
    quat = _QUATS[(_plane(module), flip)]
    for cls in ("visual", "collision"):
        body.add_geom(name=f"{name}{'_visual' if cls == 'visual' else ''}", default=spec.find_default(cls),
                      pos=[apex, 0.0, 0.0], quat=quat)
    base = np.array([apex - robot.b if flip else apex + robot.b, 0.0, 0.0])
    for side, sign in (("left", 1.0), ("right", -1.0)):
        body.add_site(name=f"{name}_{side}", pos=(base + sign * _left(module, robot.a)).tolist(),
                      default=spec.find_default("tenseg"))


def add_robot(spec: mujoco.MjSpec, robot: SpatialRobot, home: np.ndarray | None = None) -> None:
    """Add the robot (options, defaults, bodies, tendons, actuators, keyframe).

    Args:
        spec: Spec to add to.
        robot: The manipulator.
        home: Joint angles of the ``home`` keyframe [rad] (default straight).

    Raises:
        StaticsError: The springs cannot hold ``home`` (with gravity on).
    """
    a, b, n = robot.a, robot.b, robot.segments
    spec.modelname = f"tenseg_spatial_{n}"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.timestep = TIMESTEP
    spec.option.gravity = [0.0, 0.0, -spatial_statics.GRAVITY if robot.gravity else 0.0]
    planar.add_defaults(spec, robot)
    h = 0.5 * THICKNESS
    spec.add_mesh(name="triangle", uservert=[0, 0, -h, b, a, -h, b, -a, -h, 0, 0, h, b, a, h, b, -a, h])
    main = spec.find_default("tenseg")
    body = spec.worldbody.add_body(name="link_0", childclass="tenseg")
    _add_triangle(body, spec, "link_0_lower", 1, b, robot, flip=True)
    axes = spatial_kinematics.hinge_axes(n)
    for k in range(1, n + 1):
        body = body.add_body(name=f"link_{k}", pos=[b if k == 1 else 2 * b, 0, 0])
        body.add_joint(name=f"hinge_{k}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=axes[k - 1].tolist(),
                       damping=[robot.damping, 0.0, 0.0], default=main)
        _add_triangle(body, spec, f"link_{k}_upper", k, 0.0, robot, flip=False)
        if k < n:
            _add_triangle(body, spec, f"link_{k}_lower", k + 1, 2 * b, robot, flip=True)
    body.add_site(name="end_effector", pos=[b, 0, 0], size=[0.008] * 3, rgba=[0.9, 0.1, 0.1, 1.0])
    for k in range(n):
        spec.add_exclude(name=f"hinge_{k + 1}_links", bodyname1=f"link_{k}", bodyname2=f"link_{k + 1}")
    for k in range(1, n + 1):
        for side in ("left", "right"):
            name = f"spring_{k}_{side}"
            tendon = spec.add_tendon(name=name, default=main)
            tendon.wrap_site(f"link_{k - 1}_lower_{side}")
            tendon.wrap_site(f"link_{k}_upper_{side}")
            spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_TENDON, default=main)
    q0 = np.zeros(n) if home is None else np.asarray(home, dtype=float)
    spec.add_key(name="home", qpos=q0.tolist(), ctrl=spatial_statics.commands(q0, robot).interleaved().tolist())


def framed_points(scenario: SpatialScenario) -> np.ndarray:
    """Points the cameras keep in view: base, start pose (joints, end effector), goal, obstacles' boxes, (m, 3) [m]."""
    joints, ee = spatial_kinematics.forward(np.asarray(scenario.start, dtype=float), scenario.robot.b)
    pts = [np.zeros((1, 3)), joints, ee[None], np.asarray(scenario.goal, dtype=float)[None]]
    box = np.array([[1, 1, 1], [-1, -1, -1]], dtype=float)
    for ob in scenario.obstacles:
        for end in ob.ends():
            pts.append(np.asarray(end) + ob.radius * box)
    return np.vstack(pts)


def _look_quat(position: np.ndarray, target: np.ndarray) -> list[float]:
    """Orientation of a camera at ``position`` looking at ``target``, image up towards ``+z``."""
    back = position - target
    back /= np.linalg.norm(back)
    right = np.cross([0.0, 0.0, 1.0], back)
    right = right / np.linalg.norm(right) if np.linalg.norm(right) > 1e-9 else np.array([1.0, 0.0, 0.0])
    up = np.cross(back, right)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.column_stack((right, up, back)).reshape(-1))
    return quat.tolist()


def camera_views(scenario: SpatialScenario, aspect: float = 4 / 3) -> dict[str, tuple[list[float], list[float]]]:
    """Positions and orientations of the ``oblique`` and ``top`` cameras.

    ``oblique`` looks from :data:`OBLIQUE` at the centre of the framed points' bounding box, far enough
    for their bounding sphere to fit the vertical field of view; ``top`` looks straight down on their
    box, from above its highest point.

    Returns:
        Name -> ``(pos [m], quat)``.
    """
    pts = framed_points(scenario)
    pad = PAD * scenario.robot.reach
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    centre = 0.5 * (lo + hi)
    half_fov = np.radians(FOVY) / 2
    direction = np.asarray(OBLIQUE) / np.linalg.norm(OBLIQUE)
    oblique = centre + np.linalg.norm(0.5 * (hi - lo)) / np.sin(half_fov) * direction
    half_w, half_h = 0.5 * (hi - lo)[:2]
    top = np.array([centre[0], centre[1], hi[2] + max(half_h, half_w / aspect) / np.tan(half_fov)])
    return {"oblique": (oblique.tolist(), _look_quat(oblique, centre)),
            "top": (top.tolist(), [1.0, 0.0, 0.0, 0.0])}


def _add_obstacles(spec: mujoco.MjSpec, scenario: SpatialScenario) -> None:
    obst = spec.add_default("obstacle", spec.default)
    obst.geom.contype, obst.geom.conaffinity = 0, 1
    obst.geom.rgba = [0.45, 0.45, 0.5, 1.0]
    for j, ob in enumerate(scenario.obstacles):
        holder = spec.worldbody.add_body(name=f"obstacle_{j}")
        if isinstance(ob, Capsule):
            holder.add_geom(name=f"obstacle_{j}", default=obst, type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                            size=[ob.radius, 0, 0], fromto=[*ob.start, *ob.end])
        else:
            holder.add_geom(name=f"obstacle_{j}", default=obst, type=mujoco.mjtGeom.mjGEOM_SPHERE,
                            size=[ob.radius, 0, 0], pos=list(ob.center))


def add_scene(spec: mujoco.MjSpec, scenario: SpatialScenario) -> None:
    """Add obstacles, floor, lights, cameras and visual settings.

    Args:
        spec: Spec to add to.
        scenario: Supplies the obstacles and the framing.
    """
    spec.visual.global_.offwidth, spec.visual.global_.offheight = OFFSCREEN
    spec.visual.headlight.ambient = [0.25, 0.25, 0.25]
    spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.93, 0.93, 0.93], rgb2=[0.86, 0.86, 0.86], width=512, height=512)
    spec.add_material(name="grid", textures=["", "grid"], texrepeat=[10, 10], texuniform=True)
    floor = framed_points(scenario)[:, 2].min() - PAD * scenario.robot.reach
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            pos=[0, 0, floor], material="grid", contype=0, conaffinity=0)
    spec.worldbody.add_light(name="sun", pos=[0, 0, 3], dir=[0, 0, -1], castshadow=False, diffuse=[0.5, 0.5, 0.5],
                             type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    for name, (pos, quat) in camera_views(scenario).items():
        spec.worldbody.add_camera(name=name, pos=pos, quat=quat, fovy=FOVY)
    _add_obstacles(spec, scenario)


#: The spatial generator; the module's :func:`build`, :func:`compile_model`, :func:`scene_xml` and :func:`write`
#: (:class:`tenseg_sim.sim.model.Generator`).
SPATIAL = Generator(add_robot, add_scene, robot_filename)
build, compile_model, scene_xml, write = SPATIAL.build, SPATIAL.compile_model, SPATIAL.scene_xml, SPATIAL.write
