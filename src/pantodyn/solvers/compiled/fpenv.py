"""Subnormal numbers flushed to zero while the compiled loop runs (x86-64: MXCSR's FTZ and
DAZ bits; elsewhere nothing changes).

Why: an implicit step spreads a disturbance over the whole line with an exponentially small
tail, so ahead of the waves every state vector, and every banded solve's result, carries a
band of ~100 subnormal entries between the response and exact zeros. An x86 core computes
with a subnormal operand or result through a microcode assist, ~100 times slower than a normal
operation: on the EN 50318 preset at 300 km/h a band product on such a state took 2.1x, and a
banded solve 1.6x, their time on the same vector with the subnormals set to 0, and the main
job's CPU time fell by a fifth with them flushed (docs/performance.md, eighth session). Values
below 2.2e-308 are far below the round-off of every quantity they are added to; flushing them
changes the statistics of that job by at most 6.5e-10 of their value (stat_min), the amplified
round-off the compiled loop already differs from the Python loop by.

The flags are the calling thread's: :func:`flushed_subnormals` sets them around the loop and
restores the caller's on the way out, so numpy and the Python loop keep IEEE subnormals.
"""

from __future__ import annotations

import contextlib
import platform

import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from .jit import entry

#: MXCSR's flush-to-zero (results) and denormals-are-zero (operands) bits
_FTZ_DAZ = (1 << 15) | (1 << 6)

#: whether this machine's floating-point control word is handled here
SUPPORTED = platform.machine().lower() in ("x86_64", "amd64")


def _mxcsr_call(builder, name, ptr):
    i8p = ir.IntType(8).as_pointer()
    fnty = ir.FunctionType(ir.VoidType(), [i8p])
    fn = cgutils.get_or_insert_function(builder.module, fnty, name)
    builder.call(fn, [builder.bitcast(ptr, i8p)])


@intrinsic
def _read_mxcsr(typingctx):
    """MXCSR (x86 SSE's control and status word) as an unsigned 32-bit integer."""

    def codegen(context, builder, signature, args):
        slot = cgutils.alloca_once(builder, ir.IntType(32))
        _mxcsr_call(builder, "llvm.x86.sse.stmxcsr", slot)
        return builder.load(slot)

    return types.uint32(), codegen


@intrinsic
def _write_mxcsr(typingctx, value):
    """Set MXCSR to ``value`` (uint32)."""

    def codegen(context, builder, signature, args):
        slot = cgutils.alloca_once(builder, ir.IntType(32))
        builder.store(args[0], slot)
        _mxcsr_call(builder, "llvm.x86.sse.ldmxcsr", slot)
        return context.get_dummy_value()

    return types.void(types.uint32), codegen


@entry
def _swap_mxcsr(value):
    """Set MXCSR to ``value`` (< 0: its own value with FTZ and DAZ set); returns the old one."""
    old = _read_mxcsr()
    _write_mxcsr(np.uint32(old | _FTZ_DAZ) if value < 0 else np.uint32(value))
    return np.int64(old)


@contextlib.contextmanager
def flushed_subnormals():
    """Subnormal operands and results taken as zero in this thread inside the block (x86-64;
    elsewhere a no-op); the thread's previous flags restored after it."""
    if not SUPPORTED:
        yield
        return
    old = _swap_mxcsr(-1)
    try:
        yield
    finally:
        _swap_mxcsr(old)
