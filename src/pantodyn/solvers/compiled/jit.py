"""How the kernels are compiled: the numba decorators of this package, chosen for compile time
(the first run after an install compiles the loop; ``benchmarks/bench_first_run.py``).

What costs compile time in numba (0.68, measured on this loop):

- a kernel is compiled into an LLVM module of its own, into which the modules of the kernels
  it calls are linked and optimised and compiled to machine code again: a kernel's code is
  compiled once in its own module and once more in the module of each kernel above it. The
  steps are therefore inlined into :func:`~.loop.run_chunk` (compiled once, in its module),
  and what they call are kernels, mostly one level deep (compiled twice);
- a kernel is compiled once per distinct tuple of argument types, a literal constant (``True``,
  ``-1``, ``0``) a type of its own: callers pass variables (``np.int64(-1)``, a flag read from
  the state), so that each kernel is compiled once per run, for the modal and FE paths alike;
- an inlined function's arguments are copies (an incref and decref of every array of a tuple:
  the model tuple has 26), and inlining nested inlined functions copies their IR block by
  block with its whole scope (quadratic): the big inlined pieces are inlined at one place, one
  level deep, and small ones take the few arrays or numbers they need;
- every kernel Python can call carries CPython and C wrappers unboxing its arguments (for a
  small kernel taking the model tuple, most of its code).

Hence:

- :data:`kernel` — a kernel only other kernels call: cached, without the Python wrappers;
- :data:`inlined` — compiled as part of its caller (numba's IR inlining: no module, no cache of
  its own), with its caller's options (none of them is fastmath);
- :data:`entry` — what Python calls (:func:`~.loop.run_chunk`, and the band kernels the solver
  or the tests call): cached, with the CPython wrapper only;
- :func:`reduction_kernel` — a :data:`kernel` with fastmath flags (:mod:`.band`'s reductions).

None of this changes an operation: the kernels compute what they did, to the last bit.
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
