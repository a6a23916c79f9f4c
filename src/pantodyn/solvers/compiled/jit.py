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
  small kernel taking the model tuple, most of its code);
- numba's ``np.linalg`` and ``np.dot`` are LAPACK and BLAS calls behind several modules of
  checks and error messages (``np.linalg.solve`` 2.5 s, ``inv`` 0.7 s, ``np.dot`` 1.6 s of
  the first run, linked into the loop's module as well): the loop's small dense algebra
  (the slack droppers' Woodbury capacitance, the pantograph block) is loops instead
  (:func:`~.band._small_inv`, :func:`~.band._rows_dot`, :func:`~.band._rows_t_dot`), which
  took the first run's compile from 30.3 to 26.5 s on this machine;
- numba's default error model ("python") guards every division with a zero check that raises
  ``ZeroDivisionError`` (code for the check and for building the exception): the kernels use
  the "numpy" model, where a division by zero gives inf or NaN, as in numpy. Nothing in the
  loop relies on the exception: a zero pivot or an empty step would already make the state
  non-finite, which the loop's check reports as a blow-up (``BLOWUP_SOLVE``/``BLOWUP_STATE``);
- a branch numba types is lowered and optimised whether or not it is ever taken. The steps'
  Newmark-only branches are pruned before typing in HHT-alpha runs (the presets'
  integrator): :func:`~.loop.run_chunk` takes a marker ``newmark``, None for HHT-alpha (an
  int for Newmark), and the steps test ``newmark is None``. numba's dead-branch pruning
  removes a branch on ``x is None`` where x is an argument of type None, also through the
  steps inlined into the loop (their arguments are the loop's). A Newmark run compiles both
  branches (and takes its own), as before. Likewise ``c_product``: None where the structure's
  C is alpha M + beta K, so that only HHT-alpha's two-product load is compiled
  (:func:`~.integrator._hht_rayleigh`).

Together the last two took the first run's extra time from 32.7 to 26.5 s (direct-newmark)
and from 37.6 to 33.7 s (direct-imex) in this venv at load 0.5-0.9
(``benchmarks/bench_first_run.py``; docs/performance.md, eleventh session). The
statistics of the main job are identical to the last digit.

numba also lowers each 1-D array expression (``a0 * y + a2 * yd``) with an allocation and
broadcasting checks per operand: the steps' expressions on the pantograph's few coordinates
are loops instead (:func:`~.integrator._histories`, ``_axpy``, ``_pantograph_load``), which
took ``run_chunk``'s unoptimised IR from 83 950 to 77 304 lines and its compile by 1.5-2.3 s
(docs/performance.md, twelfth session).

What did not help (measured): passing a kernel only the arrays it reads instead of the model
tuple (no change), numba's optimisation level 1 or 2 instead of 3 (within 1 s), numba's
literal dispatch on the integrator (``numba.literally``: 77 s, it compiles twice), an
integrator marker whose type an overload turns into a constant (LLVM drops the branch only
after numba has lowered it: no gain), the messenger's kernels of ``direct-imex`` inlined into
two (no change), loop vectorisation off (``NUMBA_LOOP_VECTORIZE=0``: 3.5-5 s less compile but
the main job 20-40 % slower).

Hence:

- :data:`kernel` — a kernel only other kernels call: cached, without the Python wrappers;
- :data:`inlined` — compiled as part of its caller (numba's IR inlining: no module, no cache of
  its own), with its caller's options (none of them is fastmath);
- :data:`entry` — what Python calls (:func:`~.loop.run_chunk`, and the band kernels the solver
  or the tests call): cached, with the CPython wrapper only;
- :func:`reduction_kernel` — a :data:`kernel` with fastmath flags (:mod:`.band`'s reductions).

None of this changes an operation, with one exception: the small dense algebra of the loops
below sums in another order than LAPACK and BLAS did (round-off: the main job's statistics
moved by at most 3.9e-10 of their value).

The cache is numba's: beside the package (``__pycache__``), else in ``NUMBA_CACHE_DIR``, else
in the user's cache folder (``~/.cache/numba``). Where none of them is writable (a read-only
install run by a user without a writable home), numba refuses to decorate a cached kernel;
the kernels are then compiled without a cache, in memory, on every run, with one
:class:`JitCacheUnavailable` warning.

numba invalidates a kernel's cache when *its own* file changes, not when a function inlined
into it from another file does (the steps inlined into the loop): an edit of
``contact_step.py``, or an upgrade that leaves the old cache files beside the new package
(pip does not remove them), would run the old compiled loop with no sign of it. So the cache
folder carries a stamp, the SHA-256 of this package's sources (:func:`sources_digest`); where
it does not match, numba's files there are deleted before any kernel is loaded
(:func:`clear_if_stale`) and the kernels compile afresh.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
from pathlib import Path

import numba

from ...notes import Note

#: why the kernels are compiled without a cache (None: they are cached)
uncached: str | None = None


class JitCacheUnavailable(Note):
    """numba has no writable folder for the compiled loop's cache: it is compiled in memory on
    every run. The command line shows it as one ``note:`` line."""


#: the stamp file in a cache folder: the sources' digest its numba files were compiled from
STAMP = "pantodyn-sources.sha256"

#: the cache folders checked in this process
_checked: set[str] = set()


#: the folders (beside this package's) whose sources reach the loop: direct-imex's messenger
#: kernels are inlined into its steps through :mod:`.state`'s hooks
INLINED_FROM = ("imex",)


def sources_digest() -> str:
    """SHA-256 (hex) of this package's sources and of :data:`INLINED_FROM`'s: every ``.py``
    file of those folders, by name and content (a change anywhere may reach the loop through an
    inlined function)."""
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for folder in (here, *(here.parent / name for name in INLINED_FROM)):
        for f in sorted(folder.glob("*.py")):
            h.update(f"{folder.name}/{f.name}".encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def clear_if_stale(folder: Path, digest: str) -> bool:
    """Delete numba's cache files (``*.nbi``, ``*.nbc``) in ``folder`` unless its stamp is
    ``digest``, then write the stamp (atomically); returns whether files were deleted. A folder
    that cannot be written is left as it is (numba then finds its own way: it recompiles what
    it cannot load)."""
    stamp = folder / STAMP
    try:
        if stamp.read_text().strip() == digest:
            return False
    except OSError:
        pass
    deleted = False
    try:
        for f in folder.iterdir():
            if f.suffix in (".nbi", ".nbc"):
                f.unlink(missing_ok=True)
                deleted = True
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=STAMP + ".")
        with os.fdopen(fd, "w") as out:
            out.write(digest + "\n")
        os.replace(tmp, stamp)
    except OSError:
        pass
    return deleted


def _check_cache_folder(dispatcher) -> None:
    """:func:`clear_if_stale` on the cache folder numba chose for ``dispatcher``, once per
    folder and process (before any kernel of it is loaded: they load at their first call)."""
    cache = getattr(dispatcher, "_cache", None)
    folder = getattr(cache, "cache_path", None)
    if folder is None or folder in _checked:
        return
    _checked.add(folder)
    try:  # numba made it when it chose it; a stamp in a folder of its own from the start
        Path(folder).mkdir(parents=True, exist_ok=True)
    except OSError:
        return
    clear_if_stale(Path(folder), sources_digest())


def _cached(**options):
    """``numba.njit(cache=True, **options)``, or without the cache where numba finds no
    writable folder for it."""
    with_cache = numba.njit(cache=True, **options)

    def decorate(function):
        global uncached
        if uncached is None:
            try:
                dispatcher = with_cache(function)
                _check_cache_folder(dispatcher)
                return dispatcher
            except RuntimeError as exc:  # "cannot cache function ...: no locator available"
                if "cannot cache" not in str(exc):
                    raise
                uncached = str(exc)
                warnings.warn(
                    JitCacheUnavailable(
                        "no writable folder for the compiled time loop's cache (the package's "
                        "folder and the user cache are read-only): the loop is compiled on "
                        "every run, about half a minute; set NUMBA_CACHE_DIR to a writable "
                        "folder to keep it"
                    ),
                    stacklevel=2,
                )
        return numba.njit(**options)(function)

    return decorate


#: a kernel called only from other kernels: cached, no Python wrappers
kernel = _cached(no_cpython_wrapper=True, no_cfunc_wrapper=True, error_model="numpy")

#: a piece inlined into its caller at numba's IR (no module, no cache of its own)
inlined = numba.njit(inline="always", error_model="numpy")

#: a kernel Python calls: cached, with its CPython wrapper (not the C one, for C callers)
entry = _cached(no_cfunc_wrapper=True, error_model="numpy")


def reduction_kernel(fastmath: set):
    """:data:`kernel` with fastmath flags (the vectorised reductions of :mod:`.band`)."""
    return _cached(
        fastmath=fastmath, no_cpython_wrapper=True, no_cfunc_wrapper=True, error_model="numpy"
    )
