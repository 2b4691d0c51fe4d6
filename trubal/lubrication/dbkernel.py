"""Numba look-up kernel for the lubrication database (packed float64 table).

Packed layout (see :mod:`trubal.lubrication.database`):

    t[0]  format version             t[1..4]  node counts nh, nw, ntx, nty
    t[5], t[6]   h0 range (lo, hi)   t[7], t[8]    w range
    t[9], t[10]  theta_x range       t[11], t[12]  theta_y range
    t[13] reference radius (10)      t[14] reference viscosity (1)
    t[15] hmin used for the table    t[16] grid n   t[17] scheme code
    t[18..21] node spacing along h0, w, theta_x, theta_y; t[22..25] their inverses
    t[26] 1 / reference radius       t[27] 1 / reference viscosity
    t[DB_HEADER:] forces F[ih, iw, itx, ity] in C order.

Table variables: gap h0, dh0/dt = w, and the rotation rates (theta_x,
theta_y) of sphere 2 about x and y with sphere 1 at rest (the thesis's
relative rotation), for two spheres of radius 10 and eta = 1.
"""


import math

from numba import njit

from ..engine.lanes import any_, at, fabs, sel, trunc, zero_like

from .closed_form import squeeze_coefficient
from .constants import (P_DB_SCALING, P_HMAX, P_HMIN, ST_BAD_INPUT, ST_INACTIVE, ST_OK,
                        ST_OUT_OF_TABLE)

DB_HEADER = 32
DB_VERSION = 3.0      # layout of the packed array (not of the stored file)


@njit(cache=True, inline="always")
def _axis(v, lo, inv_step, cnt):
    """Where v lies on a uniform axis of cnt nodes, for the thesis interpolation: the node k
    nearest to v, the other end m of its interval (both whole numbers, as floats), the
    distance from k towards m in node spacings (0 to 0.5), and whether v had to be clamped
    into the axis (a NaN is clamped to the first node, so no read leaves the table).  Floats
    or lanes vectors; no branch (which side of the middle v falls on is random)."""
    u = (v - lo) * inv_step
    top = cnt - 1.0
    above_first = u >= 0.0          # (both false for a NaN)
    below_last = u <= top
    u = sel(above_first, sel(below_last, u, top), 0.0)
    a = trunc(u)
    a = sel(a > top - 1.0, top - 1.0, a)
    k = trunc(u + 0.5)
    return k, 2.0 * a + 1.0 - k, fabs(u - k), ~(above_first & below_last)


@njit(cache=True, inline="always")
def table_interp(t, h, w, tx, ty):
    """Thesis eq. 4.27: value at the nearest node plus one-sided first-order
    corrections along each axis (towards the other end of each interval).
    Floats or lanes vectors of states; returns (F, clamped)."""
    nw = t[2]
    nx = t[3]
    ny = t[4]
    h1, h2, dh, c1 = _axis(h, t[5], t[22], t[1])
    w1, w2, dw, c2 = _axis(w, t[7], t[23], nw)
    x1, x2, dx, c3 = _axis(tx, t[9], t[24], nx)
    y1, y2, dy, c4 = _axis(ty, t[11], t[25], ny)
    sw = nx * ny
    sh = nw * sw
    # (whole numbers far below 2^53: exact as floats)
    k = DB_HEADER + h1 * sh + w1 * sw + x1 * ny + y1
    f1 = at(t, k)
    f = f1 + (at(t, k + (h2 - h1) * sh) - f1) * dh + (at(t, k + (w2 - w1) * sw) - f1) * dw \
        + (at(t, k + (x2 - x1) * ny) - f1) * dx
    # (the engine's axisymmetric look-ups sit on the node theta_y = 0: dy is 0 there)
    f = sel(dy > 0.0, f + (at(t, k + (y2 - y1)) - f1) * dy, f)
    return f, c1 | c2 | c3 | c4


@njit(cache=True, inline="always")
def fit_velocities(t, w, tx, ty):
    """Return lambda >= 1 such that (w, tx, ty)/lambda lies inside the table's velocity ranges.

    The cavitating Reynolds force is positively homogeneous of degree one in the velocities
    (the source term is linear in them and the constraint p >= 0 is a cone), so
    F(h, w, tx, ty) = lambda F(h, w/lambda, tx/lambda, ty/lambda) exactly: a state faster than
    the table is looked up scaled into it (needs w_lo < 0 < w_hi and rotation ranges from 0).
    Floats or lanes vectors."""
    lam = zero_like(w) + 1.0
    # (each division only where some lane needs it: w cannot lie both below t[7] < 0 and
    # above t[8] > 0)
    if t[7] < 0.0 and any_(w < t[7]):
        lam = sel(w < t[7], _larger(lam, w / t[7]), lam)
    if t[8] > 0.0 and any_(w > t[8]):
        lam = sel(w > t[8], _larger(lam, w / t[8]), lam)
    if t[10] > 0.0 and any_(tx > t[10]):
        lam = sel(tx > t[10], _larger(lam, tx / t[10]), lam)
    if t[12] > 0.0 and any_(ty > t[12]):
        lam = sel(ty > t[12], _larger(lam, ty / t[12]), lam)
    return lam


@njit(cache=True, inline="always")
def _larger(a, b):
    """max(a, b) as Python's max takes it: a unless b is larger."""
    return sel(b > a, b, a)


@njit(cache=True, error_model="numpy")
def db_lookup(t, r1, r2, h0, w, ux, uy, wx1, wy1, wx2, wy2, eta, params):
    """Normal force from the packed table t for a pair given in its local frame (z on the
    line of centres, sphere 1 to sphere 2); returns (fz, status).

    Scaling (params[P_DB_SCALING]):
      0 similarity (default, :func:`similarity_lookup`): the entrainment speed |U| of the
        consistent kinematics, U = (R1 wy1 - R2 wy2 + f ux, -R1 wx1 + R2 wx2 + f uy) with
        f = (R2 - R1)/(R1 + R2).
      1 thesis (:func:`thesis_lookup`): the relative rotation rates |theta_2 - theta_1| about
        the frame's x and y axes, and the eq. 4.28 radius factor.
    """
    if t.shape[0] < DB_HEADER or t[0] != DB_VERSION:
        return 0.0, ST_BAD_INPUT
    if h0 > params[P_HMAX]:
        return 0.0, ST_INACTIVE
    if int(params[P_DB_SCALING]) == 1:
        return thesis_lookup(t, r1, r2, h0, w, abs(wx2 - wx1), abs(wy2 - wy1), eta,
                             params[P_HMIN])
    fr = (r2 - r1) / (r1 + r2)
    uxs = r1 * wy1 - r2 * wy2 + fr * ux
    uys = -r1 * wx1 + r2 * wx2 + fr * uy
    hmin = params[P_HMIN]
    fz, flagged = similarity_lookup(t, r1, r2, h0, w, math.sqrt(uxs * uxs + uys * uys), eta,
                                    hmin, squeeze_coefficient(r1, r2, h0, 1.0, hmin))
    return fz, (ST_OUT_OF_TABLE if flagged else ST_OK)


@njit(cache=True, inline="always")
def _interpolate_scaled(t, hq, w, tx, ty):
    """The table at (hq, w, tx, ty), velocities beyond its ranges scaled into it exactly
    (:func:`fit_velocities`; within them lambda = 1, and scaling by it would change no bit);
    returns (F, clamped)."""
    lam = fit_velocities(t, w, tx, ty)
    if any_(lam > 1.0):     # (rare: the table covers the usual velocities)
        inv = 1.0 / lam
        f, cl = table_interp(t, hq, w * inv, tx * inv, ty * inv)
        return lam * f, cl
    return table_interp(t, hq, w, tx, ty)


@njit(cache=True, inline="always")
def similarity_lookup(t, r1, r2, h0, w, u, eta, hmin, c_unit):
    """Exact radius scaling: with s = R*/R*_ref, look up (h0/s, w, |U|/R_ref) and multiply
    by C = c(R1,R2,h0)/c(R_ref,R_ref,h0/s), the ratio of the closed-form squeeze
    coefficients (C = s exactly for equal radii on a spherical film, where the cavitating
    Reynolds force is self-similar).  ``u``: the entrainment speed |U|.  ``c_unit``: the
    pair's squeeze coefficient at unit viscosity (closed_form.squeeze_coefficient).

    The film is axisymmetric about the line of centres, so the force depends on |U| and not
    on its direction: the look-up takes the pair's local x axis along U (the reference pair
    then spins about one table axis only, theta_y = 0), which makes it independent of how a
    frame is chosen about the line of centres.  A gap outside the table's range gets the
    closed-form squeeze force (exact for pure approach; the lift of sliding and rolling is
    left out), flagged.  Floats or lanes vectors (every case is computed and the one that
    applies picked); returns (fz, flagged: outside the table or clamped into it).
    """
    rref = t[13]
    rsum = r1 + r2
    prod = r1 * r2
    inv_s = 0.5 * rref * rsum / prod      # 1/s = R*_ref/R*
    hq = h0 * inv_s
    outside = (hq < t[5]) | (hq > t[6])
    squeeze = sel(w < 0.0, eta * c_unit * -w, 0.0)
    # both films spherical: c = 6 pi eta R*^2/h (d/(h+d))^2 with d = r0^2/(2 R*), and
    # R*^2/h0 over R*_ref^2/hq is s, so the ratio needs no full coefficient
    da = 0.03125 * rsum * rsum * rsum / prod    # r0^2/(2 R*) with r0 = (R1+R2)/4
    dr = 0.25 * rref
    g = da * (hq + dr) / (dr * (h0 + da))
    c_ratio = sel((h0 >= hmin) & (hq >= hmin), g * g / inv_s,
                  c_unit / squeeze_coefficient(rref, rref, hq, 1.0, hmin))
    # the table's own pair: the two coefficients are the same number
    c_ratio = sel((r1 == rref) & (r2 == rref), 1.0, c_ratio)
    f, cl = _interpolate_scaled(t, hq, w, u * t[26], 0.0)
    fz = eta * t[27] * c_ratio * f
    fz = sel(fz < 0.0, 0.0, fz)
    return sel(outside, squeeze, fz), outside | cl


@njit(cache=True, inline="always")
def thesis_lookup(t, r1, r2, h0, w, tx, ty, eta, hmin):
    """The thesis's scaling: look up (h0, w, tx, ty) as they are and multiply by the eq. 4.28
    factor 2.60041 (R1+R2)/20 - 1.60041 (a local fit near R = 10: it turns negative for
    R1 + R2 < 12.3).  A gap outside the table gets the closed-form squeeze force, flagged.
    One pair, floats."""
    if h0 < t[5] or h0 > t[6]:
        return (eta * squeeze_coefficient(r1, r2, h0, 1.0, hmin) * -w if w < 0.0 else 0.0), \
            ST_OUT_OF_TABLE
    factor = 2.60041 * (r1 + r2) / 20.0 - 1.60041
    f, cl = _interpolate_scaled(t, h0, w, tx, ty)
    fz = eta * t[27] * factor * f
    if fz < 0.0:
        fz = 0.0
    return fz, (ST_OUT_OF_TABLE if cl else ST_OK)
