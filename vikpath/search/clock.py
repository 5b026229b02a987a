"""A monotonic clock that compiled code can read: :func:`monotonic_ns`.

Numba has no clock of its own, and a kernel that runs many queries in one
call (:mod:`vikpath.planning.chunks`) still has to report each query's search time.
The clock is the C library's ``clock_gettime`` on ``CLOCK_MONOTONIC``, the
clock :func:`time.monotonic_ns` reads on Linux and macOS, called by symbol
name, so the kernels that use it stay cacheable (a ctypes function pointer
would bake an address into the compiled code, which numba refuses to cache).
Elsewhere (Windows) it reads -1: :data:`HAVE_CLOCK` is False, and callers
report such times as unknown rather than as zero.
"""

from __future__ import annotations

import sys

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: ``CLOCK_MONOTONIC``'s number in <time.h>: 1 on Linux, 6 on macOS.
_CLOCK_IDS = {"linux": 1, "darwin": 6}
_CLOCK_ID = next((number for prefix, number in _CLOCK_IDS.items() if sys.platform.startswith(prefix)), None)

#: Whether :func:`monotonic_ns` reads a real clock on this platform.
HAVE_CLOCK = _CLOCK_ID is not None


@intrinsic
def monotonic_ns(typingctx):
    """Nanoseconds on the monotonic clock (int64), from compiled code only;
    -1 where :data:`HAVE_CLOCK` is False."""

    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        if _CLOCK_ID is None:
            return ir.Constant(i64, -1)
        timespec = ir.LiteralStructType([i64, i64])  # tv_sec, tv_nsec: 64-bit on both platforms
        now = cgutils.alloca_once(builder, timespec)
        function_type = ir.FunctionType(ir.IntType(32), [ir.IntType(32), timespec.as_pointer()])
        clock_gettime = cgutils.get_or_insert_function(builder.module, function_type, "clock_gettime")
        builder.call(clock_gettime, [ir.Constant(ir.IntType(32), _CLOCK_ID), now])
        seconds = builder.load(cgutils.gep_inbounds(builder, now, 0, 0))
        nanoseconds = builder.load(cgutils.gep_inbounds(builder, now, 0, 1))
        return builder.add(builder.mul(seconds, ir.Constant(i64, 1_000_000_000)), nanoseconds)

    return types.int64(), codegen
