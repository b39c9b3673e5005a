"""How legsim's per-step code is compiled: :data:`step_kernel`, numba without reference counting.

numba counts references to every array a compiled function receives: each call increments
and decrements the count of each array argument, and of each array in a record (a named
tuple) passed whole, with an atomic operation. The engine calls a dozen functions per physics
step with records of up to 60 arrays, and those counts were a third of its compiled time
(``perf``: about 900 atomic operations per step). The functions of a step, decorated with
:data:`step_kernel`, are compiled without numba's runtime (its ``_nrt`` option), so no count
is taken: they work on arrays their callers own, for the length of the call.

The rules of a :data:`step_kernel` function, which the compiler enforces for the first:

- it allocates no array (``np.empty``, ``np.zeros``, ``.copy()``, array arithmetic such as
  ``a - b * c``): it writes into buffers it is given;
- it returns no array, nor a record holding one (its caller would release a reference it
  never took), only numbers and flags;
- it calls only :data:`step_kernel` functions, or :data:`allocating_kernel` functions, which
  return no array (an array returned to it would never be released). (A plain ``njit``
  function called from a :data:`step_kernel` one inherits its lack of a runtime.)

``tests/test_engine.py`` checks the consequence from numba's own allocation counters: a run
allocates no more compiled arrays in 400 steps than in 200, and frees all it allocates.

``_nrt`` is numba's own option (the one its runtime's tests use), left out of its documentation
and type stubs; ``pyproject.toml`` bounds numba below 0.70, and a numba without the option
refuses it at the first compile ("Unrecognized options"), not silently.
"""

from __future__ import annotations

from typing import Any

from numba import njit

__all__ = ["step_kernel", "allocating_kernel", "copy_to"]


def _options(nrt: bool) -> dict[str, Any]:
    """njit's options: cached, without the GIL, with or without numba's runtime (``_nrt``, an option
    numba's type stubs leave out)."""
    return {"cache": True, "nogil": True, "_nrt": nrt}


#: the decorator of the functions a physics step calls: compiled, cached on disk, without the GIL
#: and without numba's reference counting (see the module docstring for what that asks)
step_kernel = njit(**_options(nrt=False))
#: the decorator of a function a :data:`step_kernel` function calls on a rare path that allocates
#: its own arrays (with numba's runtime, released before it returns); it returns no array
allocating_kernel = njit(**_options(nrt=True))


@step_kernel
def copy_to(dst, src):
    """``dst[:] = src`` for 1-D arrays of one length, in a :data:`step_kernel` function (numba's own
    array assignment may copy through a temporary, which needs its runtime)."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]
