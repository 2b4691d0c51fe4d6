"""Meeting points for threads inside one parallel loop.

numba offers no atomic operations on the CPU, and each of its parallel loops starts and joins
the threads anew: at 3,000 spheres on two threads the three parallel loops of a step cost
about 13 us of a 375 us step.  The threaded step loop (stepper._run_blocks) therefore runs
one parallel loop for a whole run of steps, one thread per block, and the threads meet at a
barrier where a step needs everyone's results (0.45 us each here).  The barrier is built on
LLVM's atomic instructions (numba.extending.intrinsic): an atomic add counts the arrivals,
and the last to arrive advances a generation counter that the others wait on.  Waiting spins
briefly and then yields the CPU, so a thread the system has put aside still gets to run.

Only for loops whose every iteration runs on a thread of its own at the same time (as many
blocks as numba's threads, none of them nested): an iteration that waits for one that has
not started would wait forever.
"""
import platform

import numba as nb
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _fits(arr, index, *value):
    """An int64 vector, an integer index (and an integer value)."""
    return (isinstance(arr, types.Array) and arr.dtype == types.int64 and arr.ndim == 1
            and isinstance(index, types.Integer)
            and all(isinstance(v, types.Integer) for v in value))


def _element(context, builder, sig, args):
    """Pointer to arr[index] and, when given, the value as int64."""
    arr_type, index_type = sig.args[0], sig.args[1]
    array = context.make_array(arr_type)(context, builder, args[0])
    i = context.cast(builder, args[1], index_type, types.intp)
    ptr = cgutils.get_item_pointer(context, builder, arr_type, array, [i], wraparound=False,
                                   boundscheck=False)
    value = context.cast(builder, args[2], sig.args[2], types.int64) if len(args) > 2 else None
    return ptr, value


@intrinsic
def atomic_add(typingctx, arr, index, value):
    """arr[index] += value at once for all threads (int64 vector); returns the old value."""
    def codegen(context, builder, sig, args):
        ptr, v = _element(context, builder, sig, args)
        return builder.atomic_rmw("add", ptr, v, "seq_cst")
    return (types.int64(arr, index, value), codegen) if _fits(arr, index, value) else None


@intrinsic
def atomic_load(typingctx, arr, index):
    """arr[index] as last published by any thread (acquire: later reads see what the
    publisher wrote before it)."""
    def codegen(context, builder, sig, args):
        ptr, _ = _element(context, builder, sig, args)
        return builder.load_atomic(ptr, "acquire", 8)
    return (types.int64(arr, index), codegen) if _fits(arr, index) else None


@intrinsic
def atomic_store(typingctx, arr, index, value):
    """arr[index] = value, published with everything this thread wrote before (release)."""
    def codegen(context, builder, sig, args):
        ptr, v = _element(context, builder, sig, args)
        builder.store_atomic(v, ptr, "release", 8)
        return context.get_dummy_value()
    return (types.void(arr, index, value), codegen) if _fits(arr, index, value) else None


# the CPU's wait-loop hint, where LLVM names one for this machine (x86 PAUSE); elsewhere the
# wait spins without it (an x86 intrinsic does not compile for another target)
SPIN_HINT = "llvm.x86.sse2.pause" if platform.machine().lower() in (
    "x86_64", "amd64", "i386", "i686") else None


@intrinsic
def _spin_pause(typingctx):
    """The CPU's hint that this is a wait loop (SPIN_HINT; nothing where there is none)."""
    def codegen(context, builder, sig, args):
        if SPIN_HINT is not None:
            fn = cgutils.get_or_insert_function(
                builder.module, ir.FunctionType(ir.VoidType(), []), SPIN_HINT)
            builder.call(fn, [])
        return context.get_dummy_value()
    return types.void(), codegen


@intrinsic
def _yield_cpu(typingctx):
    """Give the CPU to another thread (POSIX sched_yield)."""
    def codegen(context, builder, sig, args):
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.IntType(32), []), "sched_yield")
        builder.call(fn, [])
        return context.get_dummy_value()
    return types.void(), codegen


SPINS = 20000    # waits of a few us spin; longer ones yield the CPU between looks

# the layout of a barrier's int64 vector (its users may keep more after these)
ARRIVED, GENERATION, N_BARRIER = 0, 1, 2


@nb.njit(cache=True, inline="always")
def barrier(sync, parties):
    """Wait until ``parties`` threads have come here; sync: int64 vector, ARRIVED and
    GENERATION zero at first and then only touched here.  Everything a thread wrote before
    is seen by every thread after."""
    generation = atomic_load(sync, GENERATION)
    if atomic_add(sync, ARRIVED, 1) == parties - 1:
        atomic_store(sync, ARRIVED, 0)          # the last to come opens the next round
        atomic_add(sync, GENERATION, 1)
    else:
        looks = 0
        while atomic_load(sync, GENERATION) == generation:
            looks += 1
            if looks < SPINS:
                _spin_pause()
            else:
                _yield_cpu()
