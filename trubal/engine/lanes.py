"""Several contacts at once: a numba type for WIDTH doubles in one vector register (``vec``),
and the few functions the contact laws and the lubrication look-up (lubrication/dbkernel.py,
closed_form.squeeze_coefficient) need to run on either a float or a vector.

The laws (laws/) are written once, over numbers: ``+ - * /``, comparisons, ``sel`` for a value
picked by a condition (both sides computed), ``sqrt``, ``trunc``, ``fabs``, ``at`` (a table read
by a whole number held as a float), ``any_`` for a branch taken when any lane needs it.  Given floats they compile to the scalar code the passes always ran; given vectors
to packed AVX instructions on WIDTH contacts (contact.lane_contacts).  Each lane does the IEEE
operations of the scalar code in the same order and nothing is fused (no fastmath), so a
contact gets the same bits in a lane as alone.

WIDTH is 4, one AVX register of doubles: eight lanes (two registers an operation, which LLVM
interleaves) ran 7-9% slower in the contact pass, from the values spilled and the lanes taken
out one by one for the sums in list order (docs/performance.md).  The gathers (``take``,
``gather``, ``gather_table``) read a lane's values by an index tuple, so the width is this one
number.
"""
import operator

import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.core.imputils import lower_builtin
from numba.core.typing.templates import AbstractTemplate, infer_global, signature
from numba.extending import intrinsic, models, overload, register_model

WIDTH = 4


class VecType(types.Type):
    def __init__(self):
        super().__init__(name=f"Vec{WIDTH}")


class MaskType(types.Type):
    def __init__(self):
        super().__init__(name=f"Mask{WIDTH}")


vec = VecType()
mask = MaskType()
_LV = ir.VectorType(ir.DoubleType(), WIDTH)
_LM = ir.VectorType(ir.IntType(1), WIDTH)


@register_model(VecType)
class _VecModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _LV)


@register_model(MaskType)
class _MaskModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _LM)


def _i32(k):
    return ir.Constant(ir.IntType(32), k)


def _vector(context, builder, ty, value):
    """A vector argument as it is, a number broadcast to every lane."""
    if isinstance(ty, VecType):
        return value
    x = context.cast(builder, value, ty, types.float64)
    v = ir.Constant(_LV, ir.Undefined)
    for k in range(WIDTH):
        v = builder.insert_element(v, x, _i32(k))
    return v


def _either(a, b):
    return ((isinstance(a, VecType) or isinstance(b, VecType))
            and isinstance(a, (VecType, types.Number))
            and isinstance(b, (VecType, types.Number)))


@intrinsic
def from_tuple(typingctx, t):
    """The vector of a tuple of WIDTH numbers (lane 0 first)."""
    if not isinstance(t, types.UniTuple) or t.count != WIDTH:
        return None

    def codegen(context, builder, sig, args):
        v = ir.Constant(_LV, ir.Undefined)
        for k in range(WIDTH):
            x = context.cast(builder, builder.extract_value(args[0], k), t.dtype, types.float64)
            v = builder.insert_element(v, x, _i32(k))
        return v
    return vec(t), codegen


@intrinsic
def lanes_from(typingctx, p):
    """(p, p + 1, ..., p + WIDTH - 1), unsigned."""
    def codegen(context, builder, sig, args):
        out = cgutils.get_null_value(context.get_value_type(sig.return_type))
        start = context.cast(builder, args[0], sig.args[0], types.uint64)
        for k in range(WIDTH):
            out = builder.insert_value(out, builder.add(start, ir.Constant(start.type, k)), k)
        return out
    return types.UniTuple(types.uint64, WIDTH)(p), codegen


def _lane_indices(context, builder, sig, args):
    start = context.cast(builder, args[0], sig.args[0], types.uint64)
    end = context.cast(builder, args[1], sig.args[1], types.uint64)
    return [builder.add(start, ir.Constant(start.type, k)) for k in range(WIDTH)], end


@intrinsic
def lanes_upto(typingctx, p, last):
    """(p, p + 1, ..., p + WIDTH - 1), each at most ``last``, unsigned: the last group of a
    range repeats its last index in the lanes past the end."""
    def codegen(context, builder, sig, args):
        idx, end = _lane_indices(context, builder, sig, args)
        out = cgutils.get_null_value(context.get_value_type(sig.return_type))
        for k, i in enumerate(idx):
            out = builder.insert_value(
                out, builder.select(builder.icmp_unsigned("<=", i, end), i, end), k)
        return out
    return types.UniTuple(types.uint64, WIDTH)(p, last), codegen


@intrinsic
def lanes_below(typingctx, p, end):
    """The mask of the lanes of (p, ..., p + WIDTH - 1) below ``end``."""
    def codegen(context, builder, sig, args):
        idx, stop = _lane_indices(context, builder, sig, args)
        out = ir.Constant(_LM, ir.Undefined)
        for k, i in enumerate(idx):
            out = builder.insert_element(out, builder.icmp_unsigned("<", i, stop), _i32(k))
        return out
    return mask(p, end), codegen


def _element(context, builder, aryty, ary, inds):
    a = context.make_array(aryty)(context, builder, ary)
    ptr = cgutils.get_item_pointer2(context, builder, data=a.data,
                                    shape=cgutils.unpack_tuple(builder, a.shape),
                                    strides=cgutils.unpack_tuple(builder, a.strides),
                                    layout=aryty.layout, inds=inds)
    return builder.load(ptr)


def _intp(context, builder, ty, value):
    return context.cast(builder, value, ty, types.intp)


@intrinsic
def take(typingctx, arr, idx):
    """(arr[idx[0]], ..., arr[idx[WIDTH - 1]]) of a 1-D array, the indices taken as valid."""
    if not (isinstance(arr, types.Array) and arr.ndim == 1 and isinstance(idx, types.UniTuple)
            and idx.count == WIDTH):
        return None

    def codegen(context, builder, sig, args):
        out = cgutils.get_null_value(context.get_value_type(sig.return_type))
        for k, i in enumerate(_lanes_of(context, builder, idx, args[1])):
            out = builder.insert_value(out, _element(context, builder, arr, args[0], [i]), k)
        return out
    return types.UniTuple(arr.dtype, WIDTH)(arr, idx), codegen


def _gathered(context, builder, aryty, ary, indices):
    """The vector of ary[indices[k]] (each a list of intp values), as doubles."""
    v = ir.Constant(_LV, ir.Undefined)
    for k, inds in enumerate(indices):
        x = context.cast(builder, _element(context, builder, aryty, ary, inds), aryty.dtype,
                         types.float64)
        v = builder.insert_element(v, x, _i32(k))
    return v


def _lanes_of(context, builder, ty, value):
    """The WIDTH members of a tuple of indices, as intp values."""
    return [_intp(context, builder, ty.dtype, builder.extract_value(value, k))
            for k in range(WIDTH)]


@intrinsic
def gather(typingctx, arr, idx, col):
    """The vector of arr[idx[k], col] (a 2-D float array), the indices taken as valid."""
    if not (isinstance(arr, types.Array) and arr.ndim == 2 and isinstance(idx, types.UniTuple)
            and idx.count == WIDTH and isinstance(col, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        c = _intp(context, builder, col, args[2])
        return _gathered(context, builder, arr, args[0],
                         [[i, c] for i in _lanes_of(context, builder, idx, args[1])])
    return vec(arr, idx, col), codegen


@intrinsic
def gather_table(typingctx, arr, table, ti, tj):
    """The vector of arr[table, ti[k], tj[k]] (a stack of tables per pair of types)."""
    if not (isinstance(arr, types.Array) and arr.ndim == 3 and isinstance(ti, types.UniTuple)
            and isinstance(tj, types.UniTuple) and ti.count == tj.count == WIDTH):
        return None

    def codegen(context, builder, sig, args):
        t = _intp(context, builder, table, args[1])
        return _gathered(context, builder, arr, args[0],
                         [[t, a, b] for a, b in zip(_lanes_of(context, builder, ti, args[2]),
                                                    _lanes_of(context, builder, tj, args[3]))])
    return vec(arr, table, ti, tj), codegen


@intrinsic
def lane(typingctx, v, k):
    """Lane k of a vector (a float) or of a mask (a bool)."""
    if not isinstance(k, types.Integer):
        return None
    if isinstance(v, VecType):
        out = types.float64
    elif isinstance(v, MaskType):
        out = types.boolean
    else:
        return None

    def codegen(context, builder, sig, args):
        x = builder.extract_element(args[0], builder.trunc(args[1], ir.IntType(32))
                                    if args[1].type.width > 32 else args[1])
        return x
    return out(v, k), codegen


# The operators are typed by templates and lowered straight to LLVM: an @overload of each would
# be inlined at numba's IR level at every use, which made the first compile 9 s longer.
def _binary(op, result, make):
    """Type op on (vector or number, vector or number) as ``result`` and lower it by
    make(builder, x, y) on the two operands as vectors."""
    @infer_global(op)
    class _Typed(AbstractTemplate):
        def generic(self, args, kws):
            if len(args) == 2 and not kws and _either(*args):
                return signature(result, *args)

    def lower(context, builder, sig, args):
        return make(builder, _vector(context, builder, sig.args[0], args[0]),
                    _vector(context, builder, sig.args[1], args[1]))
    for pair in ((VecType, VecType), (VecType, types.Number), (types.Number, VecType)):
        lower_builtin(op, *pair)(lower)


for _ops, _name in (((operator.add, operator.iadd), "fadd"),
                    ((operator.sub, operator.isub), "fsub"),
                    ((operator.mul, operator.imul), "fmul"),
                    ((operator.truediv, operator.itruediv), "fdiv")):
    for _op in _ops:
        _binary(_op, vec, lambda builder, x, y, _name=_name: getattr(builder, _name)(x, y))

for _op, _code in ((operator.lt, "<"), (operator.gt, ">"), (operator.le, "<="),
                   (operator.ge, ">="), (operator.eq, "==")):
    _binary(_op, mask, lambda builder, x, y, _code=_code: builder.fcmp_ordered(_code, x, y))


def _as_mask(builder, ty, value):
    """A mask argument as it is, a bool given to every lane."""
    if isinstance(ty, MaskType):
        return value
    m = ir.Constant(_LM, ir.Undefined)
    for k in range(WIDTH):
        m = builder.insert_element(m, value, _i32(k))
    return m


def _logical(op, make):
    """op on two masks, or a mask and a bool (the bool holds in every lane or in none)."""
    @infer_global(op)
    class _Typed(AbstractTemplate):
        def generic(self, args, kws):
            if (len(args) == 2 and not kws
                    and any(isinstance(a, MaskType) for a in args)
                    and all(isinstance(a, (MaskType, types.Boolean)) for a in args)):
                return signature(mask, *args)

    def lower(context, builder, sig, args):
        return make(builder, _as_mask(builder, sig.args[0], args[0]),
                    _as_mask(builder, sig.args[1], args[1]))
    for pair in ((MaskType, MaskType), (MaskType, types.Boolean), (types.Boolean, MaskType)):
        lower_builtin(op, *pair)(lower)


_logical(operator.and_, lambda builder, x, y: builder.and_(x, y))
_logical(operator.or_, lambda builder, x, y: builder.or_(x, y))


@infer_global(operator.invert)
class _Not(AbstractTemplate):
    def generic(self, args, kws):
        if len(args) == 1 and isinstance(args[0], MaskType):
            return signature(mask, args[0])


@lower_builtin(operator.invert, MaskType)
def _not(context, builder, sig, args):
    return builder.not_(args[0])


@infer_global(operator.neg)
class _Negated(AbstractTemplate):
    def generic(self, args, kws):
        if len(args) == 1 and isinstance(args[0], VecType):
            return signature(vec, args[0])


@lower_builtin(operator.neg, VecType)
def _negate(context, builder, sig, args):
    return builder.fneg(args[0])


@intrinsic
def _select(typingctx, c, a, b):
    def codegen(context, builder, sig, args):
        return builder.select(args[0], _vector(context, builder, sig.args[1], args[1]),
                              _vector(context, builder, sig.args[2], args[2]))
    return vec(c, a, b), codegen


def _unary_call(name):
    """A vector intrinsic of LLVM's taking and giving one vector (llvm.<name>.v4f64)."""
    def call(typingctx, a):
        def codegen(context, builder, sig, args):
            f = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_LV, [_LV]),
                                               f"llvm.{name}.v{WIDTH}f64")
            return builder.call(f, [args[0]])
        return vec(a), codegen
    call.__name__ = call.__qualname__ = f"_v{name}"
    return intrinsic(call)


_vsqrt = _unary_call("sqrt")
_vtrunc = _unary_call("trunc")
_vfabs = _unary_call("fabs")


@intrinsic
def _at(typingctx, arr, k):
    """The vector of arr[k[lane]] of a 1-D float array, k holding whole numbers (valid
    indices)."""
    if not (isinstance(arr, types.Array) and arr.ndim == 1 and isinstance(k, VecType)):
        return None

    def codegen(context, builder, sig, args):
        idx = [[builder.fptosi(builder.extract_element(args[1], _i32(n)),
                               context.get_value_type(types.intp))] for n in range(WIDTH)]
        return _gathered(context, builder, arr, args[0], idx)
    return vec(arr, k), codegen


@intrinsic
def _any_lane(typingctx, m):
    def codegen(context, builder, sig, args):
        bits = builder.bitcast(args[0], ir.IntType(WIDTH))
        return builder.icmp_unsigned("!=", bits, ir.Constant(ir.IntType(WIDTH), 0))
    return types.boolean(m), codegen


def sel(c, a, b):
    """a where c holds, else b; lane by lane for a mask c (both sides are computed)."""
    return a if c else b


# (not inlined by numba: its IR inlining of a conditional expression trips a pedantic check;
# LLVM inlines these small functions anyway)
@overload(sel)
def _sel(c, a, b):
    if isinstance(c, MaskType):
        return lambda c, a, b: _select(c, a, b)
    if isinstance(c, types.Boolean):
        return lambda c, a, b: a if c else b


def _unary(name, scalar, vector, accepts, doc):
    """The function ``name`` of one number, which numba compiles to ``scalar`` on a number of
    the type ``accepts`` and to ``vector`` on a lanes vector."""
    def function(x):
        return scalar(x)
    function.__name__ = function.__qualname__ = name
    function.__doc__ = doc

    @overload(function, inline="always")
    def _typed(x):
        if isinstance(x, VecType):
            return lambda x: vector(x)
        if isinstance(x, accepts):
            return lambda x: scalar(x)
    return function


sqrt = _unary("sqrt", np.sqrt, _vsqrt, types.Number, "The square root (np.sqrt).")
trunc = _unary("trunc", np.trunc, _vtrunc, types.Float,
               "x rounded towards zero, as a float (np.trunc).")
fabs = _unary("fabs", abs, _vfabs, types.Float, "|x| (abs of a float).")


def at(arr, k):
    """arr[k] of a 1-D array for a float k holding a whole number; for a vector k, the vector
    of each lane's element."""
    return arr[int(k)]


@overload(at, inline="always")
def _at_overload(arr, k):
    if isinstance(k, VecType):
        return lambda arr, k: _at(arr, k)
    if isinstance(k, types.Float):
        return lambda arr, k: arr[np.intp(k)]


def any_(c):
    """Whether c holds in any lane (c itself for a bool)."""
    return bool(c)


@overload(any_, inline="always")
def _any(c):
    if isinstance(c, MaskType):
        return lambda c: _any_lane(c)
    if isinstance(c, types.Boolean):
        return lambda c: c


@intrinsic
def _broadcast(typingctx, x):
    def codegen(context, builder, sig, args):
        return _vector(context, builder, sig.args[0], args[0])
    return vec(x), codegen


def zero_like(x):
    """0.0 of x's kind (a float or a vector of it)."""
    return 0.0


@overload(zero_like, inline="always")
def _zero_like(x):
    if isinstance(x, VecType):
        return lambda x: _broadcast(0.0)
    if isinstance(x, types.Number):
        return lambda x: 0.0


@intrinsic
def zeros(typingctx):
    """The vector of WIDTH zeros."""
    def codegen(context, builder, sig, args):
        return ir.Constant(_LV, None)
    return vec(), codegen
