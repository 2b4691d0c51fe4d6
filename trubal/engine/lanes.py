"""Four contacts at once: a numba type for four doubles in one vector register (``Vec4``), and
the few functions the contact laws need to run on either a float or a Vec4.

The laws (laws/) are written once, over numbers: ``+ - * /``, comparisons, ``sel`` for a value
picked by a condition (both sides computed), ``sqrt``, ``any_`` for a branch taken when any
lane needs it.  Given floats they compile to the scalar code the passes always ran; given Vec4s
to packed AVX instructions on four contacts (contact.py's rows).  Each lane does the IEEE
operations of the scalar code in the same order and nothing is fused (no fastmath), so a
contact gets the same bits in a lane as alone.
"""
import operator

import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic, models, overload, register_model

WIDTH = 4


class Vec4Type(types.Type):
    def __init__(self):
        super().__init__(name="Vec4")


class Mask4Type(types.Type):
    def __init__(self):
        super().__init__(name="Mask4")


vec4 = Vec4Type()
mask4 = Mask4Type()
_LV = ir.VectorType(ir.DoubleType(), WIDTH)
_LM = ir.VectorType(ir.IntType(1), WIDTH)


@register_model(Vec4Type)
class _Vec4Model(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _LV)


@register_model(Mask4Type)
class _Mask4Model(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _LM)


def _i32(k):
    return ir.Constant(ir.IntType(32), k)


def _vector(context, builder, ty, value):
    """A Vec4 argument as it is, a number broadcast to the four lanes."""
    if isinstance(ty, Vec4Type):
        return value
    x = context.cast(builder, value, ty, types.float64)
    v = ir.Constant(_LV, ir.Undefined)
    for k in range(WIDTH):
        v = builder.insert_element(v, x, _i32(k))
    return v


def _either(a, b):
    return ((isinstance(a, Vec4Type) or isinstance(b, Vec4Type))
            and isinstance(a, (Vec4Type, types.Number))
            and isinstance(b, (Vec4Type, types.Number)))


@intrinsic
def make4(typingctx, a, b, c, d):
    """The Vec4 of four numbers (lane 0 first)."""
    def codegen(context, builder, sig, args):
        v = ir.Constant(_LV, ir.Undefined)
        for k, (x, t) in enumerate(zip(args, sig.args)):
            v = builder.insert_element(v, context.cast(builder, x, t, types.float64), _i32(k))
        return v
    return vec4(a, b, c, d), codegen


@intrinsic
def lane(typingctx, v, k):
    """Lane k of a Vec4 (a float) or of a Mask4 (a bool)."""
    if not isinstance(k, types.Integer):
        return None
    if isinstance(v, Vec4Type):
        out = types.float64
    elif isinstance(v, Mask4Type):
        out = types.boolean
    else:
        return None

    def codegen(context, builder, sig, args):
        x = builder.extract_element(args[0], builder.trunc(args[1], ir.IntType(32))
                                    if args[1].type.width > 32 else args[1])
        return x
    return out(v, k), codegen


def _arithmetic(op, name):
    @intrinsic
    def apply(typingctx, a, b):
        def codegen(context, builder, sig, args):
            return getattr(builder, name)(_vector(context, builder, sig.args[0], args[0]),
                                          _vector(context, builder, sig.args[1], args[1]))
        return vec4(a, b), codegen

    @overload(op, inline="always")
    def _typed(a, b):
        if _either(a, b):
            return lambda a, b: apply(a, b)
    return apply


def _in_place(iop, apply):
    @overload(iop, inline="always")
    def _typed(a, b):
        if _either(a, b):
            return lambda a, b: apply(a, b)


for _op, _iop, _name in ((operator.add, operator.iadd, "fadd"),
                         (operator.sub, operator.isub, "fsub"),
                         (operator.mul, operator.imul, "fmul"),
                         (operator.truediv, operator.itruediv, "fdiv")):
    _in_place(_iop, _arithmetic(_op, _name))


def _comparison(op, code):
    @intrinsic
    def apply(typingctx, a, b):
        def codegen(context, builder, sig, args):
            return builder.fcmp_ordered(code,
                                        _vector(context, builder, sig.args[0], args[0]),
                                        _vector(context, builder, sig.args[1], args[1]))
        return mask4(a, b), codegen

    @overload(op, inline="always")
    def _typed(a, b):
        if _either(a, b):
            return lambda a, b: apply(a, b)


for _op, _code in ((operator.lt, "<"), (operator.gt, ">"), (operator.le, "<="),
                   (operator.ge, ">=")):
    _comparison(_op, _code)


def _logic(op, name):
    @intrinsic
    def apply(typingctx, a, b):
        def codegen(context, builder, sig, args):
            return getattr(builder, name)(args[0], args[1])
        return mask4(a, b), codegen

    @overload(op, inline="always")
    def _typed(a, b):
        if isinstance(a, Mask4Type) and isinstance(b, Mask4Type):
            return lambda a, b: apply(a, b)


_logic(operator.and_, "and_")
_logic(operator.or_, "or_")


@intrinsic
def _negate(typingctx, a):
    def codegen(context, builder, sig, args):
        return builder.fneg(args[0])
    return vec4(a), codegen


@overload(operator.neg, inline="always")
def _neg(a):
    if isinstance(a, Vec4Type):
        return lambda a: _negate(a)


@intrinsic
def _select(typingctx, c, a, b):
    def codegen(context, builder, sig, args):
        return builder.select(args[0], _vector(context, builder, sig.args[1], args[1]),
                              _vector(context, builder, sig.args[2], args[2]))
    return vec4(c, a, b), codegen


@intrinsic
def _vsqrt(typingctx, a):
    def codegen(context, builder, sig, args):
        f = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_LV, [_LV]),
                                           "llvm.sqrt.v4f64")
        return builder.call(f, [args[0]])
    return vec4(a), codegen


@intrinsic
def _any_lane(typingctx, m):
    def codegen(context, builder, sig, args):
        bits = builder.bitcast(args[0], ir.IntType(WIDTH))
        return builder.icmp_unsigned("!=", bits, ir.Constant(ir.IntType(WIDTH), 0))
    return types.boolean(m), codegen


def sel(c, a, b):
    """a where c holds, else b; lane by lane for a Mask4 c (both sides are computed)."""
    return a if c else b


# (not inlined by numba: its IR inlining of a conditional expression trips a pedantic check;
# LLVM inlines these small functions anyway)
@overload(sel)
def _sel(c, a, b):
    if isinstance(c, Mask4Type):
        return lambda c, a, b: _select(c, a, b)
    if isinstance(c, types.Boolean):
        return lambda c, a, b: a if c else b


def sqrt(x):
    return np.sqrt(x)


@overload(sqrt, inline="always")
def _sqrt(x):
    if isinstance(x, Vec4Type):
        return lambda x: _vsqrt(x)
    if isinstance(x, types.Number):
        return lambda x: np.sqrt(x)


def any_(c):
    """Whether c holds in any lane (c itself for a bool)."""
    return bool(c)


@overload(any_, inline="always")
def _any(c):
    if isinstance(c, Mask4Type):
        return lambda c: _any_lane(c)
    if isinstance(c, types.Boolean):
        return lambda c: c


def zero_like(x):
    """0.0 of x's kind (a float or four lanes of it)."""
    return 0.0


@overload(zero_like, inline="always")
def _zero_like(x):
    if isinstance(x, Vec4Type):
        return lambda x: make4(0.0, 0.0, 0.0, 0.0)
    if isinstance(x, types.Number):
        return lambda x: 0.0


def flag(c):
    """1.0 where c holds, else 0.0."""
    return 1.0 if c else 0.0


@overload(flag)
def _flag(c):
    if isinstance(c, Mask4Type):
        return lambda c: _select(c, 1.0, 0.0)
    if isinstance(c, types.Boolean):
        return lambda c: 1.0 if c else 0.0
