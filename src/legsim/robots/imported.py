"""Robots from files: an MJCF or URDF robot, mapped onto legsim's legs and feet.

MuJoCo parses the file (URDF through its own URDF compiler) into a ``mujoco.MjSpec``;
:func:`load_robot` then makes it a legsim robot, on the spec, before legsim adds its
ground, PD actuators and soil actuators (:func:`legsim.robots.model.build_model`):

* the mapped joints are renamed to legsim's names (``abd_i``, ``hip_i``, ``knee_i``,
  :func:`legsim.robots.kinematics.leg_joint_names`), so gait tables, gains, signals and
  plots name them as they name the built-in robot's; the file's names are kept in
  :attr:`ImportedRobot.joint_map`;
* a site ``foot_i`` is put at each foot's contact point, where the soil acts;
* bodies named in ``mapping.masses`` get those masses (inertia scaled alike);
* the file's actuators and keyframes are removed (legsim's PD actuators drive the mapped
  joints; with ``mapping.actuators = "file"`` they take the gains and torque limits of
  the file's position actuators), and so are ground planes and height fields in the
  world body (legsim adds its own ground);
* joint-level actuator force limits (``actuatorfrcrange``, which URDF's ``effort`` becomes)
  are removed: legsim's soil actuators act on the feet through the joints, and MuJoCo's
  joint limit would clip the soil's force with the motor's; a mapped joint's torque limit
  is its PD actuator's (with ``mapping.actuators = "file"`` the tighter of the two);
* the legs' geoms stop colliding (the soil law acts on the feet), the other colliding
  geoms meet legsim's ground with its contact parameters, and a massless sphere at each
  knee lets a fallen robot rest on its knees, as the built-in robot does.

Every problem with the file or the mapping is a :class:`legsim.errors.ModelError` that
names the file, the element and what to change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from legsim.errors import ModelError
from legsim.robots.actuators import JointGains
from legsim.robots.defaults import own_default
from legsim.robots.kinematics import LEG_ROLES

__all__ = ["ImportedRobot", "load_robot", "file_gains"]

_HINGE = mujoco.mjtJoint.mjJNT_HINGE
_FREE = mujoco.mjtJoint.mjJNT_FREE
_SLIDE = mujoco.mjtJoint.mjJNT_SLIDE
_GROUND_GEOMS = (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_HFIELD)


@dataclass
class ImportedRobot:
    """A robot file made ready for legsim (see the module docstring).

    Attributes:
        spec: the file's spec, changed as described above (not yet compiled).
        base: name of the trunk body (the free joint's).
        joint_names: legsim's names of the mapped joints, in actuator order.
        joint_map: legsim name -> the file's name, for each mapped joint.
        other_joints: the file's unmapped, named hinge and slide joints (passive: no actuator),
            recorded as ``spine_angle``.
        removed: what was taken out of the file, e.g. ``{"actuators": [...]}``.
        gains: the file's servo gains of the mapped joints (``mapping.actuators = "file"``), else None.
        leg_bodies: names of the bodies that move with the legs (from each leg's first joint down).
        knee_geoms: names of the knee contact spheres legsim added.
    """

    spec: mujoco.MjSpec
    base: str
    joint_names: list[str]
    joint_map: dict[str, str]
    other_joints: list[str]
    removed: dict[str, list[str]] = field(default_factory=dict)
    gains: JointGains | None = None
    leg_bodies: set[str] = field(default_factory=set)
    knee_geoms: set[str] = field(default_factory=set)


def _limited(flag, bounds) -> bool:
    """Whether a MuJoCo limit is on: "true", or "auto" with a range given (low < high)."""
    return flag == mujoco.mjtLimited.mjLIMITED_TRUE or (
        flag == mujoco.mjtLimited.mjLIMITED_AUTO and bounds[0] < bounds[1]
    )


def _cap(bounds) -> float:
    return max(abs(bounds[0]), abs(bounds[1]))


def _fail(path: Path, what: str) -> ModelError:
    return ModelError(f"{path}: {what}")


def _parse(path: Path, source: str) -> mujoco.MjSpec:
    from legsim.inputs import ROBOT_BYTES, check_input_file

    if not path.exists():
        raise ModelError(
            f"robot.file: {path} does not exist; give the path of the robot's {source.upper()} file "
            "(relative to the configuration's directory)"
        )
    check_input_file(path, "robot.file", ROBOT_BYTES, ModelError)
    text = path.read_text(encoding="utf-8", errors="replace").lstrip()
    root = "<robot" if source == "urdf" else "<mujoco"
    if root not in text[:4096]:
        raise ModelError(
            f"robot.file: {path} is not a{'n' if source == 'mjcf' else ''} {source.upper()} file (no "
            f"{root}> element); check robot.source ({source!r}) and robot.file"
        )
    try:
        return mujoco.MjSpec.from_file(str(path))
    except Exception as e:  # MuJoCo's parser raises ValueError with the line
        raise ModelError(f"robot.file: MuJoCo could not read {path}: {e}") from None


def _names(items) -> list[str]:
    return [x.name for x in items if x.name]


def _subtree(body) -> list:
    """The body and every body below it."""
    out, todo = [], [body]
    while todo:
        b = todo.pop()
        out.append(b)
        todo.extend(b.bodies)
    return out


def _ancestors(body) -> list[str]:
    out = []
    while body is not None and body.name != "world":
        out.append(body.name)
        body = body.parent
    return out


def _free_body(spec: mujoco.MjSpec, path: Path, base: str | None, floating: bool):
    """The trunk: the body of the robot's free joint (``base`` if given; other free bodies stay in the
    world as free objects). ``floating``: a trunk without one gets a free joint."""
    free = [j for j in spec.joints if j.type == _FREE]
    if floating and base is not None and spec.body(base) is not None and not any(j.parent.name == base for j in free):
        body = spec.body(base)
        if body.parent is None or body.parent.name != "world":
            raise _fail(
                path,
                f"robot.mapping.floating_base: the trunk {base!r} is not a child of the world body, "
                "so a free joint cannot carry it; name the file's root link as robot.mapping.base",
            )
        body.add_freejoint(name="root")
        return body
    if floating and base is None and not free:
        roots = [b for b in spec.worldbody.bodies]
        if len(roots) != 1:
            raise _fail(
                path,
                f"robot.mapping.floating_base: the world has {len(roots)} child bodies "
                f"({', '.join(b.name or '?' for b in roots)}); name the trunk with robot.mapping.base",
            )
        roots[0].add_freejoint(name="root")
        return roots[0]
    if not free:
        raise _fail(
            path,
            "the robot has no free joint, so it could not walk: set robot.mapping.floating_base = "
            "true (legsim adds one at the trunk), or give its trunk a <freejoint/> (MJCF) or a joint "
            'of type="floating" from a "world" link (URDF)',
        )
    if base is not None:
        mine = [j for j in free if j.parent.name == base]
        if not mine:
            raise _fail(
                path,
                f"robot.mapping.base = {base!r}, but its free joint is not in the file (the free "
                f"joints are on {', '.join(repr(j.parent.name) for j in free)}); set "
                "robot.mapping.base to one of them, or robot.mapping.floating_base = true",
            )
        body = mine[0].parent
    elif len(free) > 1:
        raise _fail(
            path,
            f"{len(free)} free bodies ({', '.join(repr(j.parent.name) for j in free)}); name the "
            "robot's trunk with robot.mapping.base (the others stay in the world as free objects)",
        )
    else:
        body = free[0].parent
    if body.parent is None or body.parent.name != "world":
        raise _fail(path, f"the free joint's body {body.name!r} is not a child of the world body")
    return body


def _compiler(spec: mujoco.MjSpec, cfg) -> None:
    """``[robot.compiler]`` onto the file's compiler options."""
    c = cfg.robot.compiler
    if c.balanceinertia is not None:
        spec.compiler.balanceinertia = c.balanceinertia
    if c.inertiafromgeom is not None:
        spec.compiler.inertiafromgeom = getattr(
            mujoco.mjtInertiaFromGeom, f"mjINERTIAFROMGEOM_{c.inertiafromgeom.upper()}"
        )
    if c.boundmass is not None:
        spec.compiler.boundmass = c.boundmass
    if c.boundinertia is not None:
        spec.compiler.boundinertia = c.boundinertia
    if c.meshdir is not None:
        spec.meshdir = str(cfg.resolve_path(c.meshdir))
    if c.texturedir is not None:
        spec.texturedir = str(cfg.resolve_path(c.texturedir))


def _leg_joints(spec: mujoco.MjSpec, path: Path, leg_no: int, leg, base_name: str):
    """The mapped joints of one leg, checked: hinges, each below the one before, under the trunk."""
    joints: list[Any] = []
    hinges = [j.name for j in spec.joints if j.type == _HINGE and j.name]
    for name in leg.joints:
        j = spec.joint(name)
        if j is None:
            raise _fail(
                path,
                f"robot.mapping.legs[{leg_no - 1}].joints: no joint {name!r} in the file; its hinge "
                f"joints are: {', '.join(hinges) or 'none'}",
            )
        if j.type != _HINGE:
            raise _fail(
                path,
                f"robot.mapping.legs[{leg_no - 1}].joints: joint {name!r} is not a hinge "
                f"({mujoco.mjtJoint(j.type).name}); leg joints must be hinges",
            )
        up = _ancestors(j.parent)
        if base_name not in up:
            raise _fail(
                path,
                f"robot.mapping.legs[{leg_no - 1}].joints: joint {name!r} is not on the trunk {base_name!r}'s tree",
            )
        if joints and joints[-1].parent.name not in up:
            raise _fail(
                path,
                f"robot.mapping.legs[{leg_no - 1}].joints: joint {name!r} is not below "
                f"{joints[-1].name!r}; list a leg's joints from the hip down",
            )
        if j.parent.name == base_name:
            raise _fail(
                path,
                f"robot.mapping.legs[{leg_no - 1}].joints: joint {name!r} moves the trunk "
                f"{base_name!r} itself, not a leg",
            )
        joints.append(j)
    return joints


def _foot(spec: mujoco.MjSpec, path: Path, leg_no: int, leg, knee) -> tuple:
    """(body, position in the body's frame) of a leg's foot point."""
    site, body, geom = spec.site(leg.foot), spec.body(leg.foot), spec.geom(leg.foot)
    offset = np.asarray(leg.foot_offset, dtype=float)
    if site is not None:
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, np.asarray(site.quat, dtype=float))
        where, pos = site.parent, np.asarray(site.pos, dtype=float) + rot.reshape(3, 3) @ offset
    elif body is not None and body.name != "world":
        where, pos = body, offset
    elif geom is not None and geom.parent.name != "world":
        # a geom (gymnasium's ant names its leg geoms, not their bodies): its far end if given by fromto
        ft = np.asarray(geom.fromto, dtype=float)
        where, pos = geom.parent, (ft[3:] if np.isfinite(ft).all() else np.asarray(geom.pos, dtype=float)) + offset
    else:
        raise _fail(
            path,
            f"robot.mapping.legs[{leg_no - 1}].foot: no site, body or geom {leg.foot!r} in the file; "
            f"its sites are: {', '.join(_names(spec.sites)) or 'none'}",
        )
    if knee.parent.name not in _ancestors(where):
        raise _fail(
            path, f"robot.mapping.legs[{leg_no - 1}].foot: {leg.foot!r} is not below the leg's last joint {knee.name!r}"
        )
    return where, pos


def _file_posture(spec: mujoco.MjSpec, path: Path, names: list[str]) -> dict[str, float]:
    """Each named joint's angle in the file's posture: its first keyframe's, else the middle of its range
    (0 for an unlimited joint), rad."""
    try:
        model = spec.compile()
    except Exception as e:
        raise ModelError(f"robot.file: MuJoCo could not compile {path}: {e}") from None
    key = model.key_qpos[0] if model.nkey else None
    out = {}
    for name in names:
        j = model.joint(name)
        if key is not None:
            out[name] = float(key[j.qposadr[0]])
        elif model.jnt_limited[j.id]:
            out[name] = float(np.mean(model.jnt_range[j.id]))
        else:
            out[name] = 0.0
    return out


def _reframe(joint, sign: int, offset: float, degree: bool) -> None:
    """Make a hinge's angle legsim's: the file's angle = sign * legsim's + offset (rad; the axis flipped
    for -1; the reference, spring reference and range moved and flipped alike, in the file's angle
    unit: ``degree`` for an MJCF's default)."""
    offset = math.degrees(offset) if degree else offset
    if sign < 0:
        joint.axis = -np.asarray(joint.axis, dtype=float)
    joint.ref = sign * (joint.ref - offset)
    joint.springref = sign * (joint.springref - offset)
    if _limited(joint.limited, joint.range):
        lo, hi = sign * (np.asarray(joint.range, dtype=float) - offset)
        joint.range = [min(lo, hi), max(lo, hi)]


def file_gains(spec: mujoco.MjSpec, path: Path, joints: list[str]) -> JointGains:
    """The gains of the file's position servos on ``joints`` (file names): kp, kv and force range.

    A position servo is MuJoCo's ``tau = kp (ctrl - q) - kv dq``: fixed gain kp and affine
    bias (0, -kp, -kv), legsim's PD law with the reference in ctrl.
    """
    kp, kd, limit = [], [], []
    for name in joints:
        acts = [a for a in spec.actuators if a.trntype == mujoco.mjtTrn.mjTRN_JOINT and a.target == name]
        if len(acts) != 1:
            raise _fail(
                path,
                f'robot.mapping.actuators = "file": joint {name!r} has {len(acts)} actuators in the '
                'file, need exactly one position servo; or set robot.mapping.actuators = "legsim" '
                "and give control.* gains",
            )
        a = acts[0]
        g, b = np.asarray(a.gainprm, dtype=float), np.asarray(a.biasprm, dtype=float)
        servo = (
            a.gaintype == mujoco.mjtGain.mjGAIN_FIXED
            and a.biastype == mujoco.mjtBias.mjBIAS_AFFINE
            and g[0] > 0
            and math.isclose(b[1], -g[0])
            and b[0] == 0
            and a.gear[0] == 1.0
            and not np.any(a.gear[1:])
        )
        if not servo:
            raise _fail(
                path,
                f'robot.mapping.actuators = "file": actuator {a.name or "?"!r} on joint {name!r} is '
                "not a position servo (gain kp, bias 0 -kp -kv, gear 1); set robot.mapping.actuators = "
                '"legsim" and give control.* gains',
            )
        kp.append(g[0])
        kd.append(-b[2])
        j = spec.joint(name)
        limit.append(
            min(
                _cap(a.forcerange) if _limited(a.forcelimited, a.forcerange) else math.inf,
                _cap(j.actfrcrange) if _limited(j.actfrclimited, j.actfrcrange) else math.inf,
            )
        )
    n = len(joints)
    return JointGains(
        kp=np.array(kp), kd=np.array(kd), ki=np.zeros(n), torque_limit=np.array(limit), derivative_filter=np.zeros(n)
    )


#: a tendon's properties, carried over when its path is rebuilt
_TENDON_PROPS = (
    "actfrclimited",
    "actfrcrange",
    "armature",
    "damping",
    "frictionloss",
    "group",
    "limited",
    "margin",
    "range",
    "rgba",
    "solimp_friction",
    "solimp_limit",
    "solref_friction",
    "solref_limit",
    "springlength",
    "stiffness",
    "width",
    "userdata",
)


def _retarget_tendons(spec: mujoco.MjSpec, renames: dict[str, str]):
    """Fixed tendons whose path names renamed joints (a wrap keeps its joint's name, not the joint): each is
    read now and rebuilt, with the new names, by the returned function (call it after the renames)."""
    redo = []
    for t in list(spec.tendons):
        path = [t.path[k] for k in range(len(t.path))]
        if not any(
            w.type == mujoco.mjtWrap.mjWRAP_JOINT and w.target is not None and w.target.name in renames for w in path
        ):
            continue
        if any(w.type != mujoco.mjtWrap.mjWRAP_JOINT for w in path):
            raise ModelError(
                f"tendon {t.name or '?'!r} wraps mapped joints and sites or geoms; legsim renames the "
                "mapped joints and cannot rebuild such a tendon"
            )
        redo.append(
            (
                t.name,
                {a: getattr(t, a) for a in _TENDON_PROPS},
                [(renames.get(w.target.name, w.target.name), float(w.coef)) for w in path],
            )
        )
        spec.delete(t)

    def rebuild() -> None:
        for name, props, wraps in redo:
            t = spec.add_tendon(name=name)
            for a, v in props.items():
                setattr(t, a, v)
            for joint, coef in wraps:
                t.wrap_joint(joint, coef)

    return rebuild


def _rename(spec: mujoco.MjSpec, renames: dict[str, str], kind: str) -> None:
    """Rename joints or sites (old -> new) and what names them (sensors, equality constraints, fixed
    tendons), through unique temporary names."""
    find = spec.joint if kind == "joint" else spec.site
    objtype = mujoco.mjtObj.mjOBJ_JOINT if kind == "joint" else mujoco.mjtObj.mjOBJ_SITE
    rebuild = _retarget_tendons(spec, renames) if kind == "joint" else None
    items = {old: find(old) for old in renames}
    for i, item in enumerate(items.values()):
        item.name = f"__legsim_{kind}_{i}"
    for old, item in items.items():
        item.name = renames[old]
    for s in spec.sensors:
        if s.objtype == objtype and s.objname in renames:
            s.objname = renames[s.objname]
    for e in spec.equalities:
        if e.objtype == objtype:
            e.name1, e.name2 = renames.get(e.name1, e.name1), renames.get(e.name2, e.name2)
    if rebuild is not None:
        rebuild()


def _set_masses(spec: mujoco.MjSpec, path: Path, masses: dict[str, float]) -> None:
    """Give bodies new masses, their inertia scaled by the same factor about the same centre of mass."""
    try:
        model = spec.compile()
    except Exception as e:
        raise ModelError(f"robot.file: MuJoCo could not compile {path}: {e}") from None
    for name, kg in masses.items():
        body = spec.body(name)
        if body is None or name == "world":
            raise _fail(
                path,
                f"robot.mapping.masses: no body {name!r} in the file; its bodies are: "
                f"{', '.join(_names(spec.bodies)[1:])}",
            )
        i = model.body(name).id
        old = float(model.body_mass[i])
        if old <= 0:
            raise _fail(path, f"robot.mapping.masses: body {name!r} has no mass in the file to scale")
        body.explicitinertial = True
        body.mass = kg
        body.ipos, body.iquat = model.body_ipos[i], model.body_iquat[i]
        body.inertia = model.body_inertia[i] * (kg / old)
        body.fullinertia = np.full(6, np.nan)  # (the principal inertia above, not the file's full tensor)


def load_robot(cfg, path: Path) -> ImportedRobot:
    """Read ``robot.file`` and make it a legsim robot (see the module docstring).

    Args:
        cfg: the :class:`legsim.config.Config` (``robot.source``, ``robot.mapping``, ``ground``).
        path: the robot file, resolved.

    Raises:
        ModelError: the file cannot be read, or the mapping does not fit it.
    """
    rc = cfg.robot
    mapping = rc.mapping
    spec = _parse(path, rc.source)
    _compiler(spec, cfg)
    base = _free_body(spec, path, mapping.base, mapping.floating_base)
    if mapping.masses:
        _set_masses(spec, path, mapping.masses)
    dof = len(mapping.legs[0].joints)
    legs = []
    for n, leg in enumerate(mapping.legs, start=1):
        joints = _leg_joints(spec, path, n, leg, base.name)
        legs.append((joints, _foot(spec, path, n, leg, joints[-1])))
    file_joints = [j.name for joints, _ in legs for j in joints]
    gains = file_gains(spec, path, file_joints) if mapping.actuators == "file" else None
    held = [(n, name) for n, leg in enumerate(mapping.legs, start=1) for name in leg.hold]
    posture = _file_posture(spec, path, file_joints + [name for _, name in held]) if mapping.posture == "file" else {}
    for n, name in held:  # extra joints of a leg: a spring at their posture (MuJoCo's own joint spring)
        j = spec.joint(name)
        if j is None or j.type != _HINGE:
            raise _fail(path, f"robot.mapping.legs[{n - 1}].hold: no hinge joint {name!r} in the file")
        if name in file_joints:
            raise _fail(
                path,
                f"robot.mapping.legs[{n - 1}].hold: joint {name!r} is also mapped; hold only the leg's other joints",
            )
        joints, (foot_body, _) = legs[n - 1]
        below_hip = joints[0].parent.name in _ancestors(j.parent)  # (a joint below the leg's first one)
        above_foot = j.parent.name in _ancestors(foot_body) and j.parent.name != base.name
        if not (below_hip or above_foot):
            raise _fail(
                path,
                f"robot.mapping.legs[{n - 1}].hold: joint {name!r} is not on that leg (between the "
                "trunk and the foot, or below the leg's first joint)",
            )
        j.stiffness = np.array([mapping.hold_stiffness, 0.0, 0.0]) if np.ndim(j.stiffness) else mapping.hold_stiffness
        j.damping = np.array([mapping.hold_damping, 0.0, 0.0]) if np.ndim(j.damping) else mapping.hold_damping
        ref = posture.get(name, 0.0)
        j.springref = math.degrees(ref) if spec.compiler.degree else ref
    for leg, (joints, _) in zip(mapping.legs, legs):
        signs = leg.signs or [1] * len(joints)
        offsets = leg.offsets or [posture.get(j.name, 0.0) for j in joints]
        for j, sign, offset in zip(joints, signs, offsets):
            if sign != 1 or offset != 0.0:
                _reframe(j, sign, offset, bool(spec.compiler.degree))
    removed: dict[str, list[str]] = {}
    for kind, items in (("actuators", list(spec.actuators)), ("keyframes", list(spec.keys))):
        if items:
            removed[kind] = [x.name or "?" for x in items]
            for x in items:
                spec.delete(x)
    clipped = [j for j in spec.joints if _limited(j.actfrclimited, j.actfrcrange)]
    if clipped:
        removed["joint_actuatorfrcrange"] = [j.name for j in clipped]
        for j in clipped:
            j.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
    grounds = [g for g in spec.worldbody.geoms if g.type in _GROUND_GEOMS]
    if grounds:
        removed["ground_geoms"] = [g.name or "?" for g in grounds]
        for g in grounds:
            spec.delete(g)
    # legsim's names: the mapped joints; anything in the file that already uses one is renamed aside
    names = [f"{role}_{leg}" for leg in range(1, len(legs) + 1) for role in LEG_ROLES[dof]]
    renames = dict(zip(file_joints, names))
    taken = {j.name for j in spec.joints if j.name} - set(file_joints)
    renames.update({old: f"file_{old}" for old in taken & set(names)})
    _rename(spec, renames, "joint")
    feet = {f"foot_{leg}" for leg in range(1, len(legs) + 1)}
    taken_sites = feet & set(_names(spec.sites))
    if taken_sites:
        _rename(spec, {old: f"file_{old}" for old in taken_sites}, "site")
    legs_bodies: set[Any] = set()
    own = own_default(spec)  # (what legsim adds takes none of the file's defaults)
    for leg, (joints, (foot_body, foot_pos)) in enumerate(legs, start=1):
        foot_body.add_site(
            default=own, name=f"foot_{leg}", pos=foot_pos.tolist(), size=[cfg.robot.legs.foot_radius, 0, 0]
        )
        knee = joints[-1]
        knee.parent.add_geom(
            default=own,
            name=f"knee_{leg}_contact",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[cfg.robot.legs.foot_radius, 0, 0],
            pos=list(knee.pos),
            density=0.0,
            rgba=[0.4, 0.4, 0.45, 1],
        )
        legs_bodies.update(b.name for b in _subtree(joints[0].parent))
    other = [j.name for j in spec.joints if j.type in (_HINGE, _SLIDE) and j.name and j.name not in names]
    return ImportedRobot(
        spec=spec,
        base=base.name,
        joint_names=names,
        joint_map=dict(zip(names, file_joints)),
        other_joints=other,
        removed=removed,
        gains=gains,
        leg_bodies=legs_bodies,
        knee_geoms={f"knee_{leg}_contact" for leg in range(1, len(legs) + 1)},
    )
