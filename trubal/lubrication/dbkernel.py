"""Numba look-up kernel for the lubrication database (packed float64 table).

Packed layout (see :mod:`trubal.lubrication.database`):

    t[0]  format version             t[1..4]  node counts nh, nw, ntx, nty
    t[5], t[6]   h0 range (lo, hi)   t[7], t[8]    w range
    t[9], t[10]  theta_x range       t[11], t[12]  theta_y range
    t[13] reference radius (10)      t[14] reference viscosity (1)
    t[15] hmin used for the table    t[16] grid n   t[17] scheme code
    t[18..21] node spacing along h0, w, theta_x, theta_y; t[22..25] their inverses
    t[DB_HEADER:] forces F[ih, iw, itx, ity] in C order.

Table variables: gap h0, dh0/dt = w, and the rotation rates (theta_x,
theta_y) of sphere 2 about x and y with sphere 1 at rest (the thesis's
relative rotation), for two spheres of radius 10 and eta = 1.
"""

import math

from numba import njit

from .closed_form import squeeze_coefficient, squeeze_force
from .constants import (P_DB_SCALING, P_HMAX, P_HMIN, ST_BAD_INPUT,
                        ST_INACTIVE, ST_OK, ST_OUT_OF_TABLE)

DB_HEADER = 32
DB_VERSION = 2.0      # layout of the packed array (not of the stored file)


@njit(cache=True, inline="always")
def _locate(v, lo, hi, cnt, step, inv_step):
    """Return (i1, i2, v1, signed inverse spacing from v1 towards v2, v, clamped) for the
    thesis interpolation: i1 is the node nearest to v, i2 the other end of its interval."""
    clamped = False
    if v < lo:
        v = lo
        clamped = True
    elif v > hi:
        v = hi
        clamped = True
    a = int(math.floor((v - lo) * inv_step))
    if a < 0:
        a = 0
    if a > cnt - 2:
        a = cnt - 2
    va = lo + a * step
    if v - va <= va + step - v:
        return a, a + 1, va, inv_step, v, clamped
    return a + 1, a, va + step, -inv_step, v, clamped


@njit(cache=True)
def table_interp(t, h, w, tx, ty):
    """Thesis eq. 4.27: value at the nearest node plus one-sided first-order
    corrections along each axis.  Returns (F, clamped)."""
    nh = int(t[1])
    nw = int(t[2])
    nx = int(t[3])
    ny = int(t[4])
    h1, h2, hv1, ih, h, c1 = _locate(h, t[5], t[6], nh, t[18], t[22])
    w1, w2, wv1, iw, w, c2 = _locate(w, t[7], t[8], nw, t[19], t[23])
    x1, x2, xv1, ix, tx, c3 = _locate(tx, t[9], t[10], nx, t[20], t[24])
    y1, y2, yv1, iy, ty, c4 = _locate(ty, t[11], t[12], ny, t[21], t[25])
    sh = nw * nx * ny
    sw = nx * ny
    sx = ny
    o = DB_HEADER
    f1 = t[o + h1 * sh + w1 * sw + x1 * sx + y1]
    fh = t[o + h2 * sh + w1 * sw + x1 * sx + y1]
    fw = t[o + h1 * sh + w2 * sw + x1 * sx + y1]
    fx = t[o + h1 * sh + w1 * sw + x2 * sx + y1]
    fy = t[o + h1 * sh + w1 * sw + x1 * sx + y2]
    f = f1 + (fh - f1) * ih * (h - hv1) + (fw - f1) * iw * (w - wv1) \
        + (fx - f1) * ix * (tx - xv1) + (fy - f1) * iy * (ty - yv1)
    return f, c1 or c2 or c3 or c4


@njit(cache=True)
def fit_velocities(t, w, tx, ty):
    """Return lambda >= 1 such that (w, tx, ty)/lambda lies inside the table's velocity ranges.

    The cavitating Reynolds force is positively homogeneous of degree one in the velocities
    (the source term is linear in them and the constraint p >= 0 is a cone), so
    F(h, w, tx, ty) = lambda F(h, w/lambda, tx/lambda, ty/lambda) exactly: a state faster than
    the table is looked up scaled into it (needs w_lo < 0 < w_hi and rotation ranges from 0)."""
    lam = 1.0
    if w < t[7] and t[7] < 0.0:
        lam = max(lam, w / t[7])
    elif w > t[8] and t[8] > 0.0:
        lam = max(lam, w / t[8])
    if tx > t[10] and t[10] > 0.0:
        lam = max(lam, tx / t[10])
    if ty > t[12] and t[12] > 0.0:
        lam = max(lam, ty / t[12])
    return lam


@njit(cache=True)
def db_lookup(t, r1, r2, h0, w, ux, uy, wx1, wy1, wx2, wy2, eta, params):
    """Normal force from the packed table t; returns (fz, status).

    Scaling (params[P_DB_SCALING]):
      0 similarity (default): s = R*/R*_ref, look up (h0/s, w, U/R_ref) and
        multiply by C = c(R1,R2,h0)/c(R_ref,R_ref,h0/s) (closed-form squeeze
        coefficients; C = s exactly for equal radii with h0 >= hmin, where
        the cavitating Reynolds force is self-similar).  U is the
        entrainment velocity of the consistent kinematics.
      1 thesis: look up (h0, w, |theta_2 - theta_1|) and multiply by the
        eq. 4.28 factor 2.60041 (R1+R2)/20 - 1.60041.

    Beyond the table: velocities (w, rotation rates) beyond its ranges are scaled into
    it exactly (:func:`fit_velocities`, not counted); a gap outside its h0 range gets the
    closed-form squeeze force instead (exact for pure approach; the sliding and rolling lift
    is left out) and the status bit ST_OUT_OF_TABLE.
    """
    if t.shape[0] < DB_HEADER or t[0] != DB_VERSION:
        return 0.0, ST_BAD_INPUT
    if h0 > params[P_HMAX]:
        return 0.0, ST_INACTIVE
    rref = t[13]
    hmin = params[P_HMIN]
    if int(params[P_DB_SCALING]) == 1:
        factor = 2.60041 * (r1 + r2) / 20.0 - 1.60041
        hq = h0
        tx = abs(wx2 - wx1)
        ty = abs(wy2 - wy1)
        c_ratio = factor
    else:
        rstar = r1 * r2 / (r1 + r2)
        s = rstar / (0.5 * rref)
        fr = (r2 - r1) / (r1 + r2)
        uxs = r1 * wy1 - r2 * wy2 + fr * ux
        uys = -r1 * wx1 + r2 * wx2 + fr * uy
        # reference state: sphere 2 spinning at (tx, ty) gives
        # U = (-R_ref ty, R_ref tx); fz depends on |U_x|, |U_y| only
        tx = abs(uys) / rref
        ty = abs(uxs) / rref
        hq = h0 / s
        c_ratio = 0.0
    if hq < t[5] or hq > t[6]:
        fz = squeeze_force(r1, r2, h0, w, eta, hmin, params[P_HMAX], True)
        return fz, ST_OUT_OF_TABLE
    if c_ratio == 0.0:
        if r1 == rref and r2 == rref:
            c_ratio = 1.0      # the table's own pair: the two coefficients are the same number
        elif h0 >= hmin and hq >= hmin:
            # both films spherical: c = 6 pi eta R*^2/h (d/(h+d))^2 with d = r0^2/(2 R*),
            # and R*^2/h0 over R*_ref^2/hq is s, so the ratio needs no full coefficient
            r0 = 0.25 * (r1 + r2)
            da = r0 * r0 / (2.0 * rstar)
            dr = 0.25 * rref
            g = da * (hq + dr) / (dr * (h0 + da))
            c_ratio = s * g * g
        else:
            c_act = squeeze_coefficient(r1, r2, h0, 1.0, hmin)
            c_ref = squeeze_coefficient(rref, rref, hq, 1.0, hmin)
            c_ratio = c_act / c_ref
    lam = fit_velocities(t, w, tx, ty)
    if lam == 1.0:
        f, cl = table_interp(t, hq, w, tx, ty)
    else:
        f, cl = table_interp(t, hq, w / lam, tx / lam, ty / lam)
    fz = eta / t[14] * c_ratio * lam * f
    st = ST_OK
    if cl:
        st |= ST_OUT_OF_TABLE
    if fz < 0.0:
        fz = 0.0
    return fz, st
