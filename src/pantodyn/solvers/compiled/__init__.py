r"""The Newmark (and HHT-alpha) time loop compiled with numba: the fast path of
``modal-newmark`` and ``direct-newmark``.

For compatibility contact imposed by a Lagrange multiplier, the Python loop of
:class:`~pantodyn.solvers.newmark.NewmarkSolver` (with :class:`~pantodyn.solvers.base.Solver`'s
``run`` / ``advance`` / ``_advance_to``) spends much of its time in the interpreter: some forty
numpy calls per step and the orchestration around them. The kernels of this package are the
same algorithm, operation by operation, written for numba, on either structure:

- a mass-normalised modal one (M, C, K exactly diagonal; dense dropper and support rows, the
  contact wire read through the basis rows), ~1000-2300 coordinates;
- the FE one (M, C, K sparse, symmetric, banded in the node-by-node DOF order: a band of 5-6),
  ~4500 DOFs on the EN 50318 line.

Both paths share every kernel, compiled for the same argument types (one compile serves both);
only the structure's arrays differ. The modules, bottom up:

- :mod:`.jit` — the decorators, chosen for compile time: ``kernel`` (a module of its own, no
  Python wrappers), ``inlined`` (compiled as part of its caller), ``entry`` (what Python calls);
- :mod:`.layout` — the indices of the model tuple, the work arrays and the parameters, the
  counters and the error codes;
- :mod:`.band` — the structure's linear algebra: band products, banded Cholesky and solve (a
  band of 0 is the modal path's elementwise algebra, to the last bit), CSR and dense rows;
- :mod:`.wire` — the contact wire under the head (Hermite functions on the element's basis rows
  or free DOFs) and A^-1 n from cached unit-vector solutions;
- :mod:`.droppers` — the slack droppers: which are slack, their preload change, the Woodbury
  pieces of their rank-one stiffness terms;
- :mod:`.integrator` — Newmark's coefficients, the step's factorisation, HHT-alpha's
  previous-step forces;
- :mod:`.contact_step` — the constrained step in contact (the multiplier, the active set, the
  projection) and the consistent accelerations in contact;
- :mod:`.free_step` — the step and the accelerations in free flight;
- :mod:`.state` — the state tuple, and the hooks through which ``direct-imex``'s explicit
  messenger (:mod:`pantodyn.solvers.imex`) runs in the same loop and steps (nothing for the
  monolithic state);
- :mod:`.loop` — the time loop: steps cut at mesh nodes, contact loss and regain located in
  the step, the checks and the record, all in :func:`~.loop.run_chunk`, into which the two
  steps are inlined once each;
- :mod:`.fpenv` — subnormal numbers flushed to zero while the loop runs (x86-64);
- :mod:`.solver` — :class:`~.solver.FastNewmarkSolver`, which packs the arrays, calls the loop
  in chunks and raises the Python path's errors.

A state is a tuple ``(t, force, in_contact, s, sd, sdd, y, yd, ydd, slack)`` of fresh arrays,
as the Python ``State`` (``direct-imex``: the contact wire's DOFs, then the messenger's
``dm, vm, am``; :mod:`.state`). The results equal the Python path's to round-off (the same
operations; sums and products in another order: vectorised reductions, band against CSR
products, loops against LAPACK's substitutions).

numba caches every kernel beside its module (``cache=True``) and invalidates a kernel's cache
when *its own* file changes, not when a kernel it calls (inlined, from another module) does;
the cache folder therefore carries a stamp of this package's sources, and its numba files are
deleted where the stamp does not match (:func:`~.jit.clear_if_stale`): after an edit or an
upgrade the loop compiles afresh.

The first run after an install compiles the loop (about half a minute; the module layout that
keeps it there is :mod:`.jit`'s docstring; ``benchmarks/bench_first_run.py`` measures it).
"""
