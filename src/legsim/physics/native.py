"""MuJoCo's C functions called from compiled (numba) code.

The engine's loop (:mod:`legsim.physics.engine`) steps MuJoCo itself: ``mj_step1``,
``mj_step2``, ``mj_getState``, ``mj_setState``, ``mj_energyPos``, ``mj_energyVel``,
``mj_applyFT`` and ``mju_boxQP`` are called through
their addresses in the ``libmujoco`` the ``mujoco`` package ships, with the
``mjModel`` / ``mjData`` pointers of the Python objects. The addresses are run-time
arguments of the compiled functions (not constants baked into them), so numba caches
the compiled code across processes.

:class:`Native` holds the addresses for one model and data; the ``call_*`` intrinsics
are what compiled code calls.
"""

from __future__ import annotations

import ctypes
import glob
import os
from dataclasses import dataclass

import mujoco
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["Native", "functions", "call_model_data", "call_state", "call_box_qp", "call_apply_ft", "constraint_count"]

_VOID_P = ir.IntType(8).as_pointer()
_DOUBLE_P = ir.DoubleType().as_pointer()
_INT_P = ir.IntType(32).as_pointer()


def _library() -> ctypes.CDLL:
    """The libmujoco the Python bindings use (the same process-wide copy)."""
    here = os.path.dirname(mujoco.__file__)
    found = sorted(
        glob.glob(os.path.join(here, "libmujoco.so*"))
        + glob.glob(os.path.join(here, "libmujoco*.dylib"))
        + glob.glob(os.path.join(here, "mujoco.dll"))
    )
    if not found:
        raise ImportError(f"legsim's engine needs MuJoCo's shared library next to {mujoco.__file__}")
    return ctypes.CDLL(found[0])


_LIB = None


@dataclass(frozen=True)
class Functions:
    """Addresses of the C functions the engine calls."""

    step1: int
    step2: int
    get_state: int
    set_state: int
    box_qp: int
    energy_pos: int
    energy_vel: int
    apply_ft: int

    def array(self) -> np.ndarray:
        """(8,) int64: the order compiled code indexes them in."""
        return np.array(
            [
                self.step1,
                self.step2,
                self.get_state,
                self.set_state,
                self.box_qp,
                self.energy_pos,
                self.energy_vel,
                self.apply_ft,
            ],
            dtype=np.int64,
        )


def functions() -> Functions:
    """The C functions' addresses (the library is opened once per process)."""
    global _LIB
    if _LIB is None:
        _LIB = _library()

    def addr(name: str) -> int:
        address = ctypes.cast(getattr(_LIB, name), ctypes.c_void_p).value
        if address is None:
            raise RuntimeError(f"MuJoCo's library has no {name}")
        return int(address)

    return Functions(
        addr("mj_step1"),
        addr("mj_step2"),
        addr("mj_getState"),
        addr("mj_setState"),
        addr("mju_boxQP"),
        addr("mj_energyPos"),
        addr("mj_energyVel"),
        addr("mj_applyFT"),
    )


@dataclass(frozen=True)
class Native:
    """What compiled code needs to step one simulation: function addresses and the model/data
    pointers (``fast``: a second model of the same sizes, the ``auto`` integrator's implicitfast
    one; the model itself when there is none)."""

    fn: Functions
    model: int
    data: int
    fast: int

    @classmethod
    def of(cls, model: mujoco.MjModel, data: mujoco.MjData, fast: mujoco.MjModel | None = None) -> Native:
        return cls(
            functions(), int(model._address), int(data._address), int((model if fast is None else fast)._address)
        )

    def as_tuple(self) -> tuple:
        """(function addresses (8,), model, data, fast model): what compiled code takes."""
        return self.fn.array(), self.model, self.data, self.fast


_NCON_FROM_TIME = None  # bytes from mjData.time back to mjData.ncon (found once per process)


def _ncon_offset() -> int:
    """Where ``mjData.ncon`` sits before ``mjData.time``, bytes, found in a small model's data
    (a box resting on a plane: its five counts ncon, ne, nf, nl, nefc in a row)."""
    global _NCON_FROM_TIME
    if _NCON_FROM_TIME is None:
        xml = (
            "<mujoco><worldbody><geom type='plane' size='1 1 0.1'/><body pos='0 0 0.049'><freejoint/>"
            "<geom type='box' size='.1 .1 .05'/></body></worldbody></mujoco>"
        )
        m = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        pattern = [d.ncon, d.ne, d.nf, d.nl, d.nefc]
        before = 256
        ints = list((ctypes.c_int32 * (before // 4)).from_address(d.energy.ctypes.data - 8 - before))
        found = [i for i in range(len(ints) - 4) if ints[i : i + 5] == pattern]
        if len(found) != 1 or pattern[0] == 0 or pattern[4] == 0:
            raise ImportError("legsim could not find mjData's constraint counts in this MuJoCo's memory layout")
        _NCON_FROM_TIME = before - 4 * found[0]
    return _NCON_FROM_TIME


def constraint_count(d: mujoco.MjData) -> np.ndarray:
    """(1,) int32 view of ``d.nefc``, MuJoCo's number of scalar constraints, for compiled code."""
    address = d.energy.ctypes.data - 8 - _ncon_offset() + 16  # (ncon, ne, nf, nl, then nefc)
    view = np.ctypeslib.as_array((ctypes.c_int32 * 1).from_address(address))
    if int(view[0]) != d.nefc:
        raise RuntimeError("legsim's view of mjData.nefc does not read MuJoCo's value")
    return view


@intrinsic
def call_model_data(typingctx, fn, model, data):
    """``fn(model, data)`` for ``void fn(const mjModel*, mjData*)`` (mj_step1, mj_step2)."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        f, m, d = args
        fnty = ir.FunctionType(ir.VoidType(), [_VOID_P, _VOID_P])
        builder.call(
            builder.inttoptr(f, fnty.as_pointer()), [builder.inttoptr(m, _VOID_P), builder.inttoptr(d, _VOID_P)]
        )
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_state(typingctx, fn, model, data, state, spec):
    """``fn(model, data, state, spec)`` for mj_getState / mj_setState; ``state`` is an array's address."""
    sig = types.void(types.int64, types.int64, types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        f, m, d, s, spec_ = args
        fnty = ir.FunctionType(ir.VoidType(), [_VOID_P, _VOID_P, _DOUBLE_P, ir.IntType(32)])
        builder.call(
            builder.inttoptr(f, fnty.as_pointer()),
            [
                builder.inttoptr(m, _VOID_P),
                builder.inttoptr(d, _VOID_P),
                builder.inttoptr(s, _DOUBLE_P),
                builder.trunc(spec_, ir.IntType(32)),
            ],
        )
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_box_qp(typingctx, fn, res, r, index, hessian, g, n, lower, upper):
    """``mju_boxQP(res, R, index, H, g, n, lower, upper)``, the pointers as addresses; returns its rank (-1: failed)."""
    sig = types.int64(*([types.int64] * 9))

    def codegen(context, builder, signature, args):
        f, res_, r_, idx, h_, g_, n_, lo, hi = args
        fnty = ir.FunctionType(
            ir.IntType(32), [_DOUBLE_P, _DOUBLE_P, _INT_P, _DOUBLE_P, _DOUBLE_P, ir.IntType(32), _DOUBLE_P, _DOUBLE_P]
        )
        out = builder.call(
            builder.inttoptr(f, fnty.as_pointer()),
            [
                builder.inttoptr(res_, _DOUBLE_P),
                builder.inttoptr(r_, _DOUBLE_P),
                builder.inttoptr(idx, _INT_P),
                builder.inttoptr(h_, _DOUBLE_P),
                builder.inttoptr(g_, _DOUBLE_P),
                builder.trunc(n_, ir.IntType(32)),
                builder.inttoptr(lo, _DOUBLE_P),
                builder.inttoptr(hi, _DOUBLE_P),
            ],
        )
        return builder.sext(out, ir.IntType(64))

    return sig, codegen


@intrinsic
def call_apply_ft(typingctx, fn, model, data, force, torque, point, body, qfrc):
    """``mj_applyFT(model, data, force, torque, point, body, qfrc)``, the arrays as addresses."""
    sig = types.void(*([types.int64] * 8))

    def codegen(context, builder, signature, args):
        f, m, d, fo, to, po, bo, qf = args
        fnty = ir.FunctionType(
            ir.VoidType(), [_VOID_P, _VOID_P, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P, ir.IntType(32), _DOUBLE_P]
        )
        builder.call(
            builder.inttoptr(f, fnty.as_pointer()),
            [
                builder.inttoptr(m, _VOID_P),
                builder.inttoptr(d, _VOID_P),
                builder.inttoptr(fo, _DOUBLE_P),
                builder.inttoptr(to, _DOUBLE_P),
                builder.inttoptr(po, _DOUBLE_P),
                builder.trunc(bo, ir.IntType(32)),
                builder.inttoptr(qf, _DOUBLE_P),
            ],
        )
        return context.get_dummy_value()

    return sig, codegen
