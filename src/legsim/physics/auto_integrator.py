"""The ``auto`` integrator: MuJoCo's implicitfast where it equals the discrete step, discrete elsewhere.

Under ``discrete``, MuJoCo takes a joint's or actuator's stiffness K implicitly in position
(``q_{k+1} = q_k + h v_{k+1}``), so that a force ``-K q - D v`` acts as
``-K q_k - (D + h K) v_{k+1}``. Folding ``h K`` into the damping gives implicitfast the same
step: its effective inertia ``M + h (D + h K)`` and its force at the step's start are the
discrete step's. What remains different is how each treats MuJoCo's constraints (contacts,
joint limits, equalities): where a step starts with none (``nefc = 0``), the two steps are
the same physics, and implicitfast costs a fraction of the discrete solve. The engine
(:mod:`legsim.physics.engine`) decides at every step from MuJoCo's own collision detection
and constraint count, so a knee or block that touches the ground, or a joint that reaches
its limit, is stepped by ``discrete`` from the step it starts in; no margin is needed.

:func:`fast_twin` makes the implicitfast model of a compiled discrete one: the same sizes
(one ``MjData`` steps under both), each joint's stiffness times h added to its dofs'
damping, and each actuator's position gain times h to its velocity gain.
"""

from __future__ import annotations

import copy
import weakref

import mujoco
import numpy as np

__all__ = ["fast_twin", "twin_of", "folded_damping", "AUTO_REFUSED"]

#: why a model cannot run under ``auto`` (then every step is discrete)
AUTO_REFUSED = ("tendon stiffness", "a length-dependent actuator gain")


def folded_damping(kd: np.ndarray, kp: np.ndarray, h: float) -> np.ndarray:
    """(J,) the PD actuators' velocity gains under implicitfast: ``kd + h kp``, N m s/rad."""
    return kd + h * kp


def fast_twin(m: mujoco.MjModel) -> tuple[mujoco.MjModel | None, str | None]:
    """The implicitfast model whose constraint-free steps are ``m``'s discrete ones.

    Returns:
        (the model, None), or (None, the reason) when a stiffness cannot be folded (a
        tendon's, or an actuator gain that depends on its length).
    """
    if np.any(m.tendon_stiffness != 0):
        return None, AUTO_REFUSED[0]
    if np.any(m.actuator_gainprm[:, 1] != 0):
        return None, AUTO_REFUSED[1]
    h = m.opt.timestep
    fast = copy.deepcopy(m)
    fast.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for j in range(m.njnt):
        k = m.jnt_stiffness[j]
        if k == 0:
            continue
        ndof = {int(mujoco.mjtJoint.mjJNT_FREE): 6, int(mujoco.mjtJoint.mjJNT_BALL): 3}.get(int(m.jnt_type[j]), 1)
        a = m.jnt_dofadr[j]
        fast.dof_damping[a : a + ndof] = m.dof_damping[a : a + ndof] + h * k
    affine = m.actuator_biastype == int(mujoco.mjtBias.mjBIAS_AFFINE)
    stiff = affine & (m.actuator_biasprm[:, 1] != 0)
    # bias b0 + b1 length + b2 velocity with b1 = -K: b2 - h K (written as -(kd + h kp) for a PD)
    fast.actuator_biasprm[stiff, 2] = -folded_damping(-m.actuator_biasprm[stiff, 2], -m.actuator_biasprm[stiff, 1], h)
    return fast, None


_TWINS: weakref.WeakKeyDictionary[mujoco.MjModel, tuple] = weakref.WeakKeyDictionary()


def twin_of(m: mujoco.MjModel) -> tuple[mujoco.MjModel | None, str | None]:
    """:func:`fast_twin` of ``m``, made once per model (runs and episodes of one robot share it).

    The twin is a copy taken now: a model changed afterwards (a test that edits its options)
    needs a twin of its own, so the cache holds the twin with a fingerprint of ``m``'s options."""
    key = (m.opt.timestep, int(m.opt.integrator), m.opt.iterations, m.opt.tolerance)
    held = _TWINS.get(m)
    if held is None or held[0] != key:
        held = (key, *fast_twin(m))
        _TWINS[m] = held
    return held[1], held[2]
