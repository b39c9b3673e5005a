"""Model building: a resolved configuration -> a compiled MuJoCo model (via ``mujoco.MjSpec``).

Conventions (also in the README):

* World frame z-up, x forward (direction of walking), y to the robot's left.
  The paper's y-up ground plane is MuJoCo's z = 0.
* Legs are numbered in left/right pairs from the front: leg 1 front left,
  leg 2 front right, leg 3 next left, ... For the quadruped: 1 FL, 2 FR, 3 RL,
  4 RR, so legs 1 and 4 (and 2 and 3) are diagonal: the trot pairs.
* Grid layout (the paper's body): four blocks in a 2 x 2 grid, block i carries
  leg i. Block 1 has the 6-DOF free joint; blocks 2 and 3 hang from block 1,
  block 4 from block 2. Each inter-block joint is a universal joint (two
  perpendicular hinges, each with a parallel spring and damper) at the middle of
  the shared face, with axes perpendicular to the line joining the two block
  centres.
* Hip and knee are hinges about -y: angle 0 is the segment pointing straight
  down (hip) or continuing the upper segment (knee); a positive angle swings the
  distal end forward. Three-joint legs (``robot.legs.dof = 3``) first turn the leg
  about +x at the hip (``abd_i``, in the same body: no mass is added), positive
  moving the foot to the left.
* A robot from a file (``robot.source = "mjcf"`` or ``"urdf"``) is the file's, made
  ready by :mod:`legsim.robots.imported`; its trunk is its free joint's body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from legsim.config import Config, TerrainConfig
from legsim.errors import ModelError
from legsim.robots.actuators import JointGains, resolve_gains
from legsim.robots.defaults import own_default
from legsim.robots.imported import ImportedRobot, load_robot
from legsim.robots.kinematics import LEG_ROLES, LegGeometry
from legsim.robots.terrain import FLAT, GRID, PLANE, STEPS, Terrain, build_terrain, frame_quat

__all__ = [
    "RobotModel",
    "build_model",
    "added_note",
    "model_key",
    "box_inertia",
    "cylinder_inertia",
    "model_summary",
    "leg_geometry",
]

# Collision filtering: the ground collides with the robot's collision geoms
# (blocks, knees), robot geoms never collide with each other.
_GROUND_TYPE, _GROUND_AFFINITY = 1, 1
_ROBOT_TYPE, _ROBOT_AFFINITY = 2, 1

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_JOINT_AXIS = (0.0, -1.0, 0.0)  # hip and knee: positive = distal end forward
_ABD_AXIS = (1.0, 0.0, 0.0)  # hip abduction: positive = foot to the left


def box_inertia(mass: float, size: tuple[float, float, float]) -> np.ndarray:
    """(3,) principal inertia in kg m^2 of a solid box of full edge lengths ``size`` (m)."""
    a, b, c = size
    return mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


def cylinder_inertia(mass: float, radius: float, length: float) -> np.ndarray:
    """(3,) principal inertia in kg m^2 of a solid cylinder along z: (transverse, transverse, axial)."""
    t = mass * (3 * radius**2 + length**2) / 12.0
    return np.array([t, t, 0.5 * mass * radius**2])


@dataclass(frozen=True)
class RobotModel:
    """A compiled robot and the indices the simulation needs (read-only).

    Attributes:
        model: the compiled ``mujoco.MjModel``.
        spec: the ``mujoco.MjSpec`` it was compiled from.
        n_legs: number of legs.
        joint_names: leg joint names in actuator order: hip_1, knee_1, hip_2, ...
        joint_qpos: (n_joints,) qpos addresses of the leg joints.
        joint_dof: (n_joints,) dof addresses of the leg joints.
        spine_names: inter-block hinge names.
        spine_qpos: (n_spine,) qpos addresses of the spine hinges.
        block_bodies: (n_blocks,) body ids of the trunk blocks (block 1 first).
        foot_sites: (n_legs,) site ids of the foot points.
        soil_spring: first actuator id of the soil position-force actuators, laid
            out (n_legs, 3); -1 when the model has no ground.
        soil_damper: first actuator id of the soil damping actuators, (n_legs, 3).
        gains: resolved joint gains.
        total_mass: kg.
        has_ground: whether the ground plane and soil exist.
        terrain: the ground's surface (:class:`legsim.robots.terrain.Terrain`).
        soil_frames: (n_legs,) mocap indices of the feet's soil frames (the soil actuators'
            reference sites, placed on the terrain under each free foot); empty on flat
            ground, where the soil acts along the world axes.
        geometry: the legs' closed-form kinematics (:class:`LegGeometry`: segment lengths,
            knee direction) when every leg has legsim's form, else None (an imported leg
            of another form: the CPG's foot output then solves it numerically).
        joint_map: legsim joint name -> the file's name (imported robots; empty otherwise).
        removed: what legsim took out of an imported robot's file (actuators, keyframes, ground).
        com_body: the body whose subtree is the robot (its centre of mass, ``com_pos``): 0, the
            world, unless the file has other free bodies (then the trunk's).
    """

    model: mujoco.MjModel
    spec: mujoco.MjSpec
    n_legs: int
    joint_names: tuple[str, ...]
    joint_qpos: np.ndarray
    joint_dof: np.ndarray
    spine_names: tuple[str, ...]
    spine_qpos: np.ndarray
    block_bodies: np.ndarray
    foot_sites: np.ndarray
    soil_spring: int
    soil_damper: int
    gains: JointGains
    total_mass: float
    has_ground: bool
    body_masses: dict[str, float] = field(default_factory=dict)
    config_key: str = ""
    terrain: Terrain = field(default_factory=lambda: Terrain(FLAT, np.zeros(1), np.zeros((1, 1))))
    soil_frames: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    geometry: LegGeometry | None = None
    joint_map: dict[str, str] = field(default_factory=dict)
    removed: dict[str, list[str]] = field(default_factory=dict)
    com_body: int = 0

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def dof(self) -> int:
        """Joints per leg (2 or 3)."""
        return self.n_joints // self.n_legs


def model_key(cfg: Config) -> str:
    """A fingerprint of the configuration fields the compiled model depends on.

    The robot (a file's content), MuJoCo's contact parameters (friction, time constant,
    damping ratio), the joint gains, the terrain (a height field's content) and the
    simulation's step, integrator, gravity and ground flag; not the soil constants, the gait
    or the recording (the simulation applies those itself).
    """
    import hashlib
    import json

    sim = cfg.simulation
    robot = cfg.robot.model_dump(mode="json")
    if cfg.robot.file is not None:  # the file's content, not only its name
        path = cfg.resolve_path(cfg.robot.file)
        robot["file"] = hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else str(path)
    terrain = cfg.ground.terrain.model_dump(mode="json")
    if cfg.ground.terrain.file is not None:  # a height field's content, not only its name
        path = cfg.resolve_path(cfg.ground.terrain.file)
        terrain["file"] = hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else str(path)
    parts = {
        "robot": robot,
        "contact": [cfg.ground.friction, cfg.ground.contact_timeconst, cfg.ground.contact_dampratio],
        "control": cfg.control.model_dump(mode="json"),
        "simulation": [sim.timestep, sim.integrator, sim.gravity, sim.ground],
        "terrain": terrain,
    }
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _block_layout(cfg: Config):
    """Block centres (in block 1's frame), parents, joint anchors and axes, leg hosts."""
    body = cfg.robot.body
    d, w, _ = body.block_size
    n_legs = cfg.robot.legs.n_legs
    if body.layout in ("grid", "rigid"):
        centres = np.array([[0, 0, 0], [0, -w, 0], [-d, 0, 0], [-d, -w, 0]], dtype=float)
        parents = [-1, 0, 0, 1]
        # leg i on block i; left legs (odd) on the +y side
        hosts = [0, 1, 2, 3]
        sides = [1, -1, 1, -1]
        leg_x = [0.0, 0.0, 0.0, 0.0]
    else:
        n = body.n_blocks
        centres = np.array([[-i * d, 0, 0] for i in range(n)], dtype=float)
        parents = [-1] + list(range(n - 1))
        pairs = n_legs // 2
        span = centres[-1, 0]
        hosts, sides, leg_x = [], [], []
        for p in range(pairs):
            x = 0.0 if pairs == 1 else span * p / (pairs - 1)
            host = int(np.argmin(np.abs(centres[:, 0] - x)))
            for side in (1, -1):
                hosts.append(host)
                sides.append(side)
                leg_x.append(x - centres[host, 0])
    joints: list[tuple[Any, list[str]] | None] = []
    for i, parent in enumerate(parents):
        if parent < 0:
            joints.append(None)
            continue
        delta = centres[i] - centres[parent]
        direction = int(np.argmax(np.abs(delta)))
        anchor = -0.5 * delta  # middle of the shared face, in the child's frame
        axes = [a for k, a in enumerate("xyz") if k != direction]
        joints.append((anchor, axes))
    return centres, parents, joints, hosts, sides, leg_x


def _add_segment(parent, name: str, pos, joint: str, length: float, limits, legs, rgba, abduction: str | None = None):
    """A leg segment: a body with a hinge about -y at its top (after one about +x if
    ``abduction`` names it) and a solid cylinder hanging below."""
    body = parent.add_body(name=name, pos=list(pos))
    if abduction is not None:
        a = body.add_joint(
            name=abduction, type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(_ABD_AXIS), armature=legs.armature
        )
        if legs.abduction_range is not None:
            a.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.range = list(legs.abduction_range)
    j = body.add_joint(name=joint, type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(_JOINT_AXIS), armature=legs.armature)
    if limits is not None:
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.range = list(limits)
    body.add_geom(
        name=f"{name}_geom",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[0, 0, 0, 0, 0, -length],
        size=[legs.radius, 0, 0],
        density=legs.density,
        contype=0,  # the soil model acts on the feet, not MuJoCo's contacts
        conaffinity=0,
        rgba=rgba,
    )
    return body


def _new_spec(cfg: Config) -> mujoco.MjSpec:
    """The built-in robot's spec: the simulation options, visuals, light and the world-origin site."""
    spec = mujoco.MjSpec()
    spec.modelname = "legsim_robot"
    spec.compiler.degree = False
    _set_options(spec, cfg)
    _add_scene(spec)
    return spec


def _set_options(spec: mujoco.MjSpec, cfg: Config) -> None:
    """The simulation's step, integrator, gravity and solver settings (over a file's own)."""
    sim = cfg.simulation
    spec.option.timestep = sim.timestep
    spec.option.gravity = [0.0, 0.0, -sim.gravity]
    spec.option.integrator = {
        "euler": mujoco.mjtIntegrator.mjINT_EULER,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
        "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE,
        "auto": mujoco.mjtIntegrator.mjINT_DISCRETE,  # (its implicitfast twin: legsim.physics.auto_integrator)
    }[sim.integrator]
    # The discrete integrator solves each step iteratively: at MuJoCo's default tolerance
    # (1e-8) the acted torques miss Newton's law by up to 1e-2 N m; at 1e-11 by 4e-6 N m,
    # at no extra cost here (tests/test_tune_inverse.py closes the equations of motion).
    spec.option.tolerance = 1e-11
    # Its effective-metric solve (M + h D + h^2 K, with the soil dampers' couplings applied
    # matrix-free) shares the solver's iteration budget: at MuJoCo's default 100 it runs
    # out from 12 legs on (mjWARN_INERTIA at every step, "the M+K solve ran out of
    # iterations"); 1000 converges at 16 legs, and a converged step stops far earlier.
    spec.option.iterations = 1000
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720


def _add_scene(spec: mujoco.MjSpec) -> None:
    """Visuals only (renderer and viewer): a sky, a checkered ground, a light; and the world-origin site."""
    if not any(t.type == mujoco.mjtTexture.mjTEXTURE_SKYBOX for t in spec.textures):
        spec.add_texture(
            name="sky",
            type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
            rgb1=[0.62, 0.76, 0.9],
            rgb2=[0.97, 0.97, 1.0],
            width=128,
            height=128,
        )
    spec.add_texture(
        name="legsim_soil",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.58, 0.47, 0.34],
        rgb2=[0.5, 0.4, 0.29],
        width=256,
        height=256,
    )
    spec.add_material(name="legsim_soil", textures=["", "legsim_soil"], texrepeat=[4, 4], texuniform=True)
    world, own = spec.worldbody, own_default(spec)
    world.add_light(default=own, pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    world.add_site(default=own, name="world_origin", pos=[0, 0, 0], size=[0.005, 0, 0], group=5)


def _contact(cfg: Config) -> dict:
    """MuJoCo contact parameters of the geoms that meet the ground (the blocks, the knees, the plane)."""
    g = cfg.ground
    return {"friction": [g.friction, 0.005, 0.0001], "solref": [g.contact_timeconst, g.contact_dampratio]}


def _add_ground(spec: mujoco.MjSpec, cfg: Config, terrain: Terrain, heights: np.ndarray | None) -> None:
    """The ground's geoms: a plane (flat, steps: with a box per step; slope: tilted) or a height field."""
    ground = {
        "contype": _GROUND_TYPE,
        "conaffinity": _GROUND_AFFINITY,
        "material": "legsim_soil",
        **_contact(cfg),
        "default": own_default(spec),
    }
    world = spec.worldbody
    t = cfg.ground.terrain
    if terrain.kind == PLANE:
        q = np.zeros(4)
        n = terrain.normal(0.0, 0.0)
        frame_quat(float(n[0]), float(n[1]), float(n[2]), q)
        world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], quat=q, **ground)
    elif terrain.kind == GRID:
        assert heights is not None  # (a grid terrain has its heights)
        lo, hi = float(heights.min()), float(heights.max())
        rise = max(hi - lo, 1e-6)
        spec.add_hfield(
            name="terrain",
            size=[t.size[0] / 2, t.size[1] / 2, rise, 0.1],
            nrow=heights.shape[0],
            ncol=heights.shape[1],
            userdata=((heights - lo) / rise).ravel().tolist(),
        )
        world.add_geom(
            name="ground",
            type=mujoco.mjtGeom.mjGEOM_HFIELD,
            hfieldname="terrain",
            pos=[t.center[0], t.center[1], lo],
            **ground,
        )
    else:
        world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], **ground)
    if terrain.kind == STEPS:
        k = int(terrain.prm[0])
        xs, zs = terrain.prm[1 : 1 + k], terrain.prm[1 + k :]
        for i in range(k // 2):  # step i+1: a box from its riser up to its riser down, stacked
            x0, x1, top = xs[i], xs[k - 1 - i], zs[i + 1]
            below = zs[i]
            world.add_geom(
                name=f"step_{i + 1}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[(x1 - x0) / 2, t.size[1] / 2, (top - below) / 2],
                pos=[(x0 + x1) / 2, 0.0, (top + below) / 2],
                **ground,
            )
    if terrain.kind != FLAT:  # the feet's soil frames (mocap: placed on the surface while a foot is free)
        for leg in range(1, cfg.robot.legs.n_legs + 1):
            frame = world.add_body(name=f"soil_frame_{leg}", mocap=True)
            frame.add_site(default=ground["default"], name=f"soil_frame_{leg}", size=[0.005, 0, 0], group=5)


def _add_trunk(spec: mujoco.MjSpec, cfg: Config, centres, parents, joints) -> tuple[list, list[str]]:
    """The body blocks (block 1 free, the others hinged to their parent by the spine): (bodies, spine joint names)."""
    body_cfg = cfg.robot.body
    d, w, h = body_cfg.block_size
    blocks: list[Any] = []
    spine_names: list[str] = []
    for i, parent in enumerate(parents):
        name = f"block_{i + 1}"
        if parent < 0:
            b = spec.worldbody.add_body(name=name, pos=[0, 0, 1.0])
            b.add_freejoint(name="root")
        else:
            b = blocks[parent].add_body(name=name, pos=list(centres[i] - centres[parent]))
            if body_cfg.layout != "rigid":
                spine_names += _add_spine(b, body_cfg.spine, parent, i, *joints[i])
        b.add_geom(
            name=f"{name}_box",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[d / 2, w / 2, h / 2],
            density=body_cfg.density,
            contype=_ROBOT_TYPE,
            conaffinity=_ROBOT_AFFINITY,
            rgba=[0.25, 0.4, 0.7, 1] if i % 2 == 0 else [0.3, 0.5, 0.8, 1],
            **_contact(cfg),
        )
        blocks.append(b)
    _add_camera(spec, blocks[0], float(centres[:, 0].mean()), float(centres[:, 1].mean()))
    return blocks, spine_names


def _add_camera(spec: mujoco.MjSpec, body, x: float, y: float) -> None:
    """The video's camera "track": 2 m to the right of the trunk's centre (x, y in ``body``'s frame), following it."""
    body.add_camera(
        default=own_default(spec),
        name="track",
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[x, y - 2.0, 0.8],
        xyaxes=[1, 0, 0, 0, 0.4, 1],
    )


def _add_spine(body, spine, parent: int, i: int, anchor, axes) -> list[str]:
    """The spine hinges (spring and damper in parallel) between block ``parent + 1`` and ``i + 1``."""
    names = []
    for ax in axes:
        jn = f"spine_{parent + 1}_{i + 1}_{ax}"
        j = body.add_joint(
            name=jn,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            pos=list(anchor),
            axis=list(_AXES[ax]),
            stiffness=spine.stiffness,
            damping=spine.damping,
        )
        if spine.range is not None:
            j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            j.range = list(spine.range)
        names.append(jn)
    return names


def _add_legs(cfg: Config, blocks, hosts, sides, leg_x) -> list[str]:
    """Two-segment legs with hip and knee hinges, a knee contact sphere and a foot site: the joint names."""
    legs = cfg.robot.legs
    w = cfg.robot.body.block_size[1]
    r = legs.radius
    joint_names = []
    for leg, (host, side, dx) in enumerate(zip(hosts, sides, leg_x), start=1):
        hip_pos = [dx, side * (w / 2 + r + 0.005), 0.0]
        upper = _add_segment(
            blocks[host],
            f"upper_leg_{leg}",
            hip_pos,
            f"hip_{leg}",
            legs.upper_length,
            legs.hip_range,
            legs,
            [0.75, 0.75, 0.78, 1],
            abduction=f"abd_{leg}" if legs.dof == 3 else None,
        )
        lower = _add_segment(
            upper,
            f"lower_leg_{leg}",
            [0, 0, -legs.upper_length],
            f"knee_{leg}",
            legs.lower_length,
            legs.knee_range,
            legs,
            [0.65, 0.65, 0.7, 1],
        )
        # Massless sphere at the knee: lets a fallen robot rest on its knees.
        lower.add_geom(
            name=f"knee_{leg}_contact",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[r * 1.05, 0, 0],
            density=0.0,
            contype=_ROBOT_TYPE,
            conaffinity=_ROBOT_AFFINITY,
            rgba=[0.4, 0.4, 0.45, 1],
            **_contact(cfg),
        )
        lower.add_site(name=f"foot_{leg}", pos=[0, 0, -legs.lower_length], size=[r, 0, 0])
        joint_names += [f"{role}_{leg}" for role in LEG_ROLES[legs.dof]]
    return joint_names


def _add_pd_actuators(spec: mujoco.MjSpec, joint_names: list[str], gains: JointGains) -> None:
    """One actuator per leg joint, ``tau = u - kp q - kd dq`` (kd native unless filtered), force-limited."""
    for k, jn in enumerate(joint_names):
        act = spec.add_actuator(
            default=own_default(spec), name=f"pd_{jn}", target=jn, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        gp = np.zeros(10)
        gp[0] = 1.0
        act.gainprm = gp
        bp = np.zeros(10)
        bp[1] = -gains.kp[k]
        bp[2] = -(0.0 if gains.derivative_filter[k] > 0 else gains.kd[k])
        act.biasprm = bp
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        if math.isfinite(gains.torque_limit[k]):
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-gains.torque_limit[k], gains.torque_limit[k]]


def _add_soil_actuators(spec: mujoco.MjSpec, n_legs: int, terrain_frames: bool) -> None:
    """Soil: per foot and axis, a force actuator (force = ctrl) and a damper (force = -ctrl * velocity)
    with a Cartesian site transmission to the foot from the world origin (flat ground: world
    axes) or from the foot's soil frame (terrain: normal = the frame's z), so that the
    implicit integrators treat the soil damping implicitly. All force actuators first, then
    the dampers."""
    for kind in ("spring", "damper"):
        for leg in range(1, n_legs + 1):
            for k, ax in enumerate("xyz"):
                gear = np.zeros(6)
                gear[k] = 1.0
                ref = f"soil_frame_{leg}" if terrain_frames else "world_origin"
                act = spec.add_actuator(
                    default=own_default(spec),
                    name=f"soil_{kind}_{leg}_{ax}",
                    target=f"foot_{leg}",
                    refsite=ref,
                    trntype=mujoco.mjtTrn.mjTRN_SITE,
                )
                act.gear = gear
                act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
                gp = np.zeros(10)
                if kind == "spring":
                    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
                    gp[0] = 1.0
                else:
                    act.gaintype = mujoco.mjtGain.mjGAIN_AFFINE
                    gp[2] = -1.0
                act.gainprm = gp
                act.biastype = mujoco.mjtBias.mjBIAS_NONE
                act.group = 5


def _ids(model: mujoco.MjModel, kind, names) -> list[int]:
    return [mujoco.mj_name2id(model, kind, n) for n in names]


def _prepare_import(cfg: Config) -> ImportedRobot:
    """An imported robot's spec with legsim's options, scene, camera and collision groups."""
    assert cfg.robot.file is not None  # (the config requires it for an imported robot)
    imported = load_robot(cfg, cfg.resolve_path(cfg.robot.file))
    spec = imported.spec
    spec.compiler.discardvisual = False  # (URDF's default: it would drop the legs' geoms legsim stops colliding)
    _set_options(spec, cfg)
    _add_scene(spec)
    for cam in spec.cameras:
        if cam.name == "track":
            cam.name = "file_track"
    _add_camera(spec, spec.body(imported.base), 0.0, 0.0)
    contact = _contact(cfg)
    for g in spec.geoms:  # legs: the soil acts on the feet; the rest of the robot meets the ground
        knee = g.name in imported.knee_geoms
        if g.parent.name in imported.leg_bodies and not knee:
            g.contype, g.conaffinity = 0, 0
        elif g.contype or g.conaffinity or knee:
            g.contype, g.conaffinity = _ROBOT_TYPE, _ROBOT_AFFINITY
            g.friction, g.solref = contact["friction"], contact["solref"]
    return imported


def leg_geometry(
    model: mujoco.MjModel, base: int, joint_names, foot_sites, n_legs: int, knee: str
) -> LegGeometry | None:
    """The closed-form geometry of the legs, if every leg has legsim's form, else None.

    ``base`` is the trunk's body id. legsim's form, at zero joint angles with the trunk level: the hip and knee axes are -y
    (and an abduction axis +x at the hip's point), the knee straight below the hip and the
    foot straight below the knee, every leg with the same two lengths.
    """
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)  # qpos0: the trunk at the file's pose, joints at 0
    jid = np.array(_ids(model, mujoco.mjtObj.mjOBJ_JOINT, joint_names)).reshape(n_legs, -1)
    rot = d.xmat[base].reshape(3, 3)  # trunk axes
    pairs: list[tuple[float, float]] = []
    for leg in range(n_legs):
        anchors = (d.xanchor[jid[leg]] - d.xpos[base]) @ rot
        axes = d.xaxis[jid[leg]] @ rot
        foot = (d.site_xpos[foot_sites[leg]] - d.xpos[base]) @ rot
        hip, kn = anchors[-2], anchors[-1]
        scale = float(np.linalg.norm(foot - hip)) or 1.0
        tol = 1e-6 * scale
        ok = (
            np.allclose(axes[-2:], _JOINT_AXIS, atol=1e-6)
            and np.allclose(kn[:2], hip[:2], atol=tol)
            and np.allclose(foot[:2], kn[:2], atol=tol)
            and kn[2] < hip[2]
            and foot[2] < kn[2]
        )
        if axes.shape[0] == 3:
            ok = ok and np.allclose(axes[0], _ABD_AXIS, atol=1e-6) and np.allclose(anchors[0], hip, atol=tol)
        if not ok:
            return None
        pairs.append((hip[2] - kn[2], kn[2] - foot[2]))
    lengths = np.array(pairs)
    if np.ptp(lengths, axis=0).max() > 1e-6 * lengths.max():
        return None
    return LegGeometry(float(lengths[0, 0]), float(lengths[0, 1]), knee)


#: the names of what legsim adds to a robot's spec (see :mod:`legsim.robots.defaults`)
_ADDED = ("knee_", "foot_", "pd_", "soil_", "world_origin", "ground", "step_", "legsim_soil", "track")


#: MuJoCo's words for a file's problem -> the legsim field that fixes it
_COMPILER_HINTS = {
    "balanceinertia": "set robot.compiler.balanceinertia = true",
    "mass and inertia of moving bodies": 'set robot.compiler.boundmass and boundinertia (or inertiafromgeom = "true")',
    "Error opening file": "a mesh or texture file the robot file names is not where MuJoCo looked (its compiler's "
    "meshdir / texturedir, from the robot file's directory): set robot.compiler.meshdir (or texturedir) to the "
    "directory that holds it, relative to the configuration file, or remove the file's mesh geoms",
}


def added_note(message: str) -> str:
    """A note for a MuJoCo error: about an element legsim added (not one of the file's), or the
    ``[robot.compiler]`` field that fixes the file's problem."""
    import re

    m = re.search(r"Element name '([^']*)'", message)
    if m and m.group(1).startswith(_ADDED):
        return (
            f" (element {m.group(1)!r} is one legsim adds to the robot, not one of the file's: please report "
            "it, with the file)"
        )
    for words, hint in _COMPILER_HINTS.items():
        if words in message:
            return f" (in legsim: {hint})"
    return ""


def build_model(cfg: Config) -> RobotModel:
    """Build and compile the robot described by ``cfg``.

    Raises:
        ModelError: if the robot file or its mapping is wrong, or MuJoCo rejects the model.
    """
    imported = None
    if cfg.robot.source == "builtin":
        spec = _new_spec(cfg)
    else:
        imported = _prepare_import(cfg)
        spec = imported.spec
    terrain, heights = build_terrain(cfg.ground.terrain, Path(cfg.base_dir))
    if not cfg.simulation.ground:
        terrain, heights = build_terrain(TerrainConfig(), Path("."))
    if cfg.simulation.ground:
        _add_ground(spec, cfg, terrain, heights)
    if imported is None:
        centres, parents, joints, hosts, sides, leg_x = _block_layout(cfg)
        blocks, spine_names = _add_trunk(spec, cfg, centres, parents, joints)
        joint_names = _add_legs(cfg, blocks, hosts, sides, leg_x)
        block_names = [f"block_{i + 1}" for i in range(len(blocks))]
    else:
        joint_names, spine_names, block_names = imported.joint_names, imported.other_joints, [imported.base]
    gains = resolve_gains(cfg.control, joint_names) if imported is None or imported.gains is None else imported.gains
    if imported is not None and imported.gains is not None and cfg.control.joints:
        raise ModelError(
            'control.joints: robot.mapping.actuators = "file" takes every gain from the file; remove '
            'control.joints or set robot.mapping.actuators = "legsim"'
        )
    _add_pd_actuators(spec, joint_names, gains)
    n_legs = cfg.robot.legs.n_legs
    soil_spring = soil_damper = -1
    if cfg.simulation.ground:
        soil_spring, soil_damper = len(joint_names), len(joint_names) + 3 * n_legs
        _add_soil_actuators(spec, n_legs, not terrain.flat)
    try:
        model = spec.compile()
    except Exception as e:  # MuJoCo raises ValueError with its own message
        raise ModelError(f"MuJoCo could not compile the robot: {e}{added_note(str(e))}") from None
    if imported is not None and model.jnt_qposadr[model.body_jntadr[model.body(imported.base).id]] != 0:
        raise ModelError(
            f"{cfg.robot.file}: the trunk {imported.base!r} must be the first body with joints in the "
            "file (its free joint first in qpos)"
        )

    if terrain.kind == GRID:  # MuJoCo's own heights: the surface the blocks and knees meet
        h = model.hfield(0)
        heights = model.hfield_data[: h.nrow[0] * h.ncol[0]].reshape(h.nrow[0], h.ncol[0]) * h.size[2] + terrain.base
        terrain = Terrain(GRID, terrain.prm, heights.astype(float), terrain.base)
    frames = np.zeros(0, dtype=int)
    if not terrain.flat and cfg.simulation.ground:
        frames = np.array(
            [
                model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"soil_frame_{i + 1}")]
                for i in range(n_legs)
            ]
        )
    jid = _ids(model, mujoco.mjtObj.mjOBJ_JOINT, joint_names)
    sid = _ids(model, mujoco.mjtObj.mjOBJ_JOINT, spine_names)
    feet = np.array(_ids(model, mujoco.mjtObj.mjOBJ_SITE, [f"foot_{i + 1}" for i in range(n_legs)]))
    block_ids = np.array(_ids(model, mujoco.mjtObj.mjOBJ_BODY, block_names))
    geometry = (
        LegGeometry.from_config(cfg.robot.legs)
        if imported is None
        else leg_geometry(model, int(block_ids[0]), joint_names, feet, n_legs, cfg.robot.legs.knee)
    )
    # other free bodies in the file (a ball) are objects in the world, not the robot
    objects = int((model.jnt_type == mujoco.mjtJoint.mjJNT_FREE).sum()) > 1
    com_body = int(block_ids[0]) if objects else 0
    mass = float(model.body_subtreemass[com_body]) if objects else float(model.body_mass.sum())
    return RobotModel(
        model=model,
        spec=spec,
        n_legs=n_legs,
        joint_names=tuple(joint_names),
        joint_qpos=np.array([model.jnt_qposadr[j] for j in jid]),
        joint_dof=np.array([model.jnt_dofadr[j] for j in jid]),
        spine_names=tuple(spine_names),
        spine_qpos=np.array([model.jnt_qposadr[j] for j in sid], dtype=int),
        block_bodies=block_ids,
        foot_sites=feet,
        soil_spring=soil_spring,
        soil_damper=soil_damper,
        gains=gains,
        total_mass=mass,
        has_ground=cfg.simulation.ground,
        body_masses={model.body(i).name: float(model.body_mass[i]) for i in range(1, model.nbody)},
        config_key=model_key(cfg),
        terrain=terrain,
        soil_frames=frames,
        geometry=geometry,
        joint_map={} if imported is None else imported.joint_map,
        removed={} if imported is None else imported.removed,
        com_body=com_body,
    )


def model_summary(robot: RobotModel) -> dict:
    """A JSON-ready description of the compiled model."""
    m = robot.model
    return {
        "total_mass_kg": robot.total_mass,
        "nq": int(m.nq),
        "nv": int(m.nv),
        "nu": int(m.nu),
        "nbody": int(m.nbody),
        "n_legs": robot.n_legs,
        "timestep_s": float(m.opt.timestep),
        "body_mass_kg": robot.body_masses,
        "joints": list(robot.joint_names),
        "spine_joints": list(robot.spine_names),
        "joints_per_leg": robot.dof,
        "file_joints": robot.joint_map,
        "removed_from_file": robot.removed,
        "actuators": [m.actuator(i).name for i in range(m.nu)],
    }
