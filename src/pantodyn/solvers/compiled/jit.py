"""How the kernels are compiled: the three numba decorators of this package.

Compile time is what they are chosen for (the first run after an install compiles the loop).
numba compiles a kernel into its own LLVM module, links into it the modules of every kernel it
calls and optimises and generates machine code for the whole again: a kernel's code is compiled
once in its own module and once more in each module of a kernel above it. And it compiles a
kernel once per distinct tuple of argument types it is called with, a literal constant
(``True``, ``-1``, ``0``) counting as a type of its own. Hence:

- :data:`kernel` — a kernel only other kernels call: cached, and without the CPython and C
  wrappers that would let Python call it (for a kernel of a few lines, most of its code);
- :data:`inlined` — a piece of the time loop with one caller (or a dispatch of a few lines):
  inlined into its caller in numba's IR, so that it is no module of its own and adds no level
  of recompilation; compiled with its caller's options (none of these pieces is fastmath);
- :data:`entry` — what Python calls (:func:`~.loop.run_chunk`, and kernels the solver or the
  tests call directly): cached, with its wrappers.

Callers pass no literal constant where a kernel has a variable (``np.int64(-1)``, a flag read
from the state): each kernel is compiled once per run, the same for the modal and FE paths.
Neither changes an operation: the kernels compute what they did, to the last bit.
"""

from __future__ import annotations

import numba

#: a kernel called only from other kernels: cached, no Python wrappers
kernel = numba.njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)

#: a piece inlined into its caller at numba's IR (no module, no cache of its own)
inlined = numba.njit(inline="always")

#: a kernel Python calls: cached, with its CPython wrapper (not the C one, for C callers)
entry = numba.njit(cache=True, no_cfunc_wrapper=True)


def reduction_kernel(fastmath: set):
    """:data:`kernel` with fastmath flags (the vectorised reductions of :mod:`.band`)."""
    return numba.njit(cache=True, fastmath=fastmath, no_cpython_wrapper=True, no_cfunc_wrapper=True)
