"""Direct finite-difference solution of the Reynolds equation for a pair.

Frame: z is the unit vector from the centre of sphere 1 to the centre of
sphere 2, x and y span the plane normal to it.  Sphere 1's surface is
z = -r^2/(2 R1), sphere 2's is z = h0 + r^2/(2 R2), so the film is
h = h0 + r^2/(2 R*) (flattened to hmin inside radius ac when h0 < hmin).
The pressure obeys

    div(h^3 grad p) = 6 eta div(U h) + 12 eta dh/dt

on the projected disc r < r0 = (R1+R2)/4 with p = 0 on the rim, where U is
the sum of the two surface velocities in the plane (entrainment velocity).

Two discretisations on the same (n+1) x (n+1) node grid (spacing 2 r0/n):

* conservative (method 1, default): face fluxes h^3 dp/dn with h evaluated
  analytically at the face centre, Shortley-Weller arms to the circle for
  nodes next to the rim (second order), Couette fluxes U h at the same faces;
  red-black SOR (projected for cavitation), relative-residual stopping.
* thesis (method 2): h^3 lap p + grad(h^3).grad p = RHS with central
  differences and the same unequal arms (the LUB listing), lexicographic
  Gauss-Seidel, stop when max |dp| < 0.01, post-hoc clipping of p < 0.

See docs/lubrication.md for the derivations and the sign conventions.
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .closed_form import film_geometry, film_thickness, squeeze_force
from .constants import (CAV_AUTO, CAV_NONE, CAV_POSTHOC, CAV_PROJECTED,
                        KIN_THESIS, M_CLOSED, M_DATABASE, M_DIRECT, M_THESIS,
                        P_CAV, P_HMAX, P_HMIN, P_KIN, P_MAX_ITER, P_OMEGA,
                        P_RIM_C0, P_RIM_C2, P_RIM_CX, P_RIM_CY,
                        P_THESIS_COSPHI, P_THESIS_TOL, P_TOL, P_WARM,
                        ST_BAD_INPUT, ST_CAP, ST_INACTIVE, ST_OK, W_FIELDS,
                        W_GEOMETRY, W_HEADER, KIN_CONSISTENT, default_params,
                        work_size, METHOD_NAMES)
from .dbkernel import db_lookup


@njit(cache=True, inline="always")
def _h(x, y, h0, rstar, ac, hmin):
    return film_thickness(x * x + y * y, h0, rstar, ac, hmin)


@njit(cache=True, inline="always")
def _usum(x, y, kin, r1, r2, ux, uy, wx1, wy1, wx2, wy2):
    """Sum of the two surface velocities (x and y components) at (x, y)."""
    if kin == KIN_THESIS:
        rr = x * x + y * y
        l1 = r1 - 0.5 * rr / r1
        l2 = -r2 + 0.5 * rr / r2
        return (wy1 * l1 + ux + wy2 * l2, -wx1 * l1 + uy - wx2 * l2)
    f = (r2 - r1) / (r1 + r2)
    return (r1 * wy1 - r2 * wy2 + f * ux, -r1 * wx1 + r2 * wx2 + f * uy)


@njit(cache=True, inline="always")
def _dhdt(x, y, kin, w, wx1, wy1, wx2, wy2):
    """Rate of change of the local film thickness used as squeeze source."""
    if kin == KIN_THESIS:
        # thesis: difference of the rigid-body normal surface velocities
        return w + y * (wx2 - wx1) - x * (wy2 - wy1)
    return w


@njit(cache=True, inline="always")
def _div_usum(x, y, kin, r1, r2, wx1, wy1, wx2, wy2):
    """d(u1+u2)/dx + d(v1+v2)/dy (zero for consistent kinematics)."""
    if kin == KIN_THESIS:
        return -x * wy1 / r1 + x * wy2 / r2 + y * wx1 / r1 - y * wx2 / r2
    return 0.0


@njit(cache=True, inline="always")
def _grad_h(x, y, rstar, ac):
    if ac > 0.0 and x * x + y * y <= ac * ac:
        return 0.0, 0.0
    return x / rstar, y / rstar


@njit(cache=True, inline="always")
def _fields(n):
    """Layout of the stencil in work: nodes per side, nodes, and the offsets of the fields
    p (pressure), the E, W, N, S coefficients, the diagonal D and the right-hand side B."""
    m = n + 1
    nn = m * m
    oP = W_HEADER
    return m, nn, oP, oP + nn, oP + 2 * nn, oP + 3 * nn, oP + 4 * nn, oP + 5 * nn, oP + 6 * nn


@njit(cache=True, inline="always")
def _views(work, n):
    """Nodes per side, nodes, and the fields p, E, W, N, S, D, B of work as arrays."""
    m, nn, oP, oE, oW, oN, oS, oD, oB = _fields(n)
    return (m, nn, work[oP:oP + nn], work[oE:oE + nn], work[oW:oW + nn], work[oN:oN + nn],
            work[oS:oS + nn], work[oD:oD + nn], work[oB:oB + nn])


# the grid's geometry on the unit disc (field index after the W_FIELDS scratch fields); a pair
# with disc radius r0 sees every length times r0
G_RR = 0     # 4 fields: squared distance from the centre of the E, W, N, S face centres
G_G = 4      # 4 fields: 1 / (arm x cell width) of the E, W, N, S faces; 0 off the disc
G_MASK = 8   # 4 fields: 1 where the E, W, N, S neighbour is an unknown, 0 where it is the rim
G_IM = 12    # 2 fields: 1 / cell width in x and in y
G_WZ = 14    # quadrature weight of each node: fz = r0^2 sum WZ p


@njit(cache=True, inline="always")
def _arms(x, y, dx, rr0, lim):
    """Arms from node (x, y) to its E, W, N, S neighbours or to the circle rr0 (Shortley-Weller),
    and whether each neighbour lies on or beyond the rim."""
    xe = x + dx
    ge = xe * xe + y * y >= lim
    aE = math.sqrt(rr0 - y * y) - x if ge else dx
    xw = x - dx
    gw = xw * xw + y * y >= lim
    aW = x + math.sqrt(rr0 - y * y) if gw else dx
    yn = y + dx
    gn = x * x + yn * yn >= lim
    aN = math.sqrt(rr0 - x * x) - y if gn else dx
    ys = y - dx
    gs = x * x + ys * ys >= lim
    aS = y + math.sqrt(rr0 - x * x) if gs else dx
    tiny = 1e-9 * dx
    return (max(aE, tiny), max(aW, tiny), max(aN, tiny), max(aS, tiny), ge, gw, gn, gs)


@njit(cache=True)
def _geometry(work, n):
    """Fill the geometry fields of the n x n grid once per work array (work[3] = n when done)
    and return their offset.  The conservative scheme's arms to the rim, face positions and
    quadrature weights all scale with r0, so every pair shares them."""
    m = n + 1
    nn = m * m
    og = W_HEADER + W_FIELDS * nn
    if work[3] == n:
        return og
    for k in range(W_GEOMETRY * nn):
        work[og + k] = 0.0
    dx = 2.0 / n
    lim = 1.0 - 1e-12
    for i in range(m):
        y = -1.0 + i * dx
        for j in range(m):
            x = -1.0 + j * dx
            if x * x + y * y >= lim:
                continue
            k = og + i * m + j
            aE, aW, aN, aS, ge, gw, gn, gs = _arms(x, y, dx, 1.0, lim)
            mx = 0.5 * (aE + aW)
            my = 0.5 * (aN + aS)
            xe = x + 0.5 * aE
            xw = x - 0.5 * aW
            yn = y + 0.5 * aN
            ys = y - 0.5 * aS
            work[k + (G_RR + 0) * nn] = xe * xe + y * y
            work[k + (G_RR + 1) * nn] = xw * xw + y * y
            work[k + (G_RR + 2) * nn] = x * x + yn * yn
            work[k + (G_RR + 3) * nn] = x * x + ys * ys
            work[k + (G_G + 0) * nn] = 1.0 / (aE * mx)
            work[k + (G_G + 1) * nn] = 1.0 / (aW * mx)
            work[k + (G_G + 2) * nn] = 1.0 / (aN * my)
            work[k + (G_G + 3) * nn] = 1.0 / (aS * my)
            work[k + (G_MASK + 0) * nn] = 0.0 if ge else 1.0
            work[k + (G_MASK + 1) * nn] = 0.0 if gw else 1.0
            work[k + (G_MASK + 2) * nn] = 0.0 if gn else 1.0
            work[k + (G_MASK + 3) * nn] = 0.0 if gs else 1.0
            work[k + G_IM * nn] = 1.0 / mx
            work[k + (G_IM + 1) * nn] = 1.0 / my
    # quadrature: the tensor trapezoid with exact end pieces to the circle, averaged over the
    # two orderings (rows first, columns first), as weights per node
    ow = og + G_WZ * nn
    for order in range(2):
        for i in range(m):
            a = -1.0 + i * dx
            if a * a >= lim:
                continue
            al = a - dx
            au = a + dx
            below = al if al * al < lim else -1.0
            above = au if au * au < lim else 1.0
            wa = 0.25 * (above - below)
            c = math.sqrt(1.0 - a * a)
            for j in range(m):
                b = -1.0 + j * dx
                if a * a + b * b >= lim:
                    continue
                bl = b - dx
                br = b + dx
                left = bl if bl * bl + a * a < lim else -c
                right = br if br * br + a * a < lim else c
                node = i * m + j if order == 0 else j * m + i
                work[ow + node] += wa * 0.5 * (right - left)
    work[3] = n
    return og


@njit(cache=True)
def _assemble_scaled(n, r0, rstar, ac, h0, hmin, usx, usy, w, eta, work):
    """The conservative scheme's stencil for uniform entrainment velocity (usx, usy) from the
    shared geometry fields: the same equations as _assemble, without the per-node arms, square
    roots and divisions.  Returns (unknowns, |B|_2); the stencil is stored normalised."""
    m, nn, _p, E, W, N, S, D, B = _views(work, n)
    og = _geometry(work, n)
    geo = work[og:og + W_GEOMETRY * nn]
    inv_r02 = 1.0 / (r0 * r0)
    half = 0.5 * r0 * r0 / rstar      # film h = h0 + half * (scaled rr)
    flat = ac > 0.0
    a2 = ac * ac * inv_r02
    base = hmin if flat else h0
    e6 = 6.0 * eta / r0
    src = 12.0 * eta * w
    nunk = 0
    bnorm = 0.0
    for k in range(nn):
        gE = geo[G_G * nn + k]
        if gE == 0.0:
            E[k] = 0.0
            W[k] = 0.0
            N[k] = 0.0
            S[k] = 0.0
            D[k] = 0.0
            B[k] = 0.0
            continue
        nunk += 1
        rE = geo[G_RR * nn + k]
        rW = geo[(G_RR + 1) * nn + k]
        rN = geo[(G_RR + 2) * nn + k]
        rS = geo[(G_RR + 3) * nn + k]
        if flat:
            rE = max(rE - a2, 0.0)
            rW = max(rW - a2, 0.0)
            rN = max(rN - a2, 0.0)
            rS = max(rS - a2, 0.0)
        he = base + half * rE
        hw = base + half * rW
        hn = base + half * rN
        hs = base + half * rS
        cE = he * he * he * gE * inv_r02
        cW = hw * hw * hw * geo[(G_G + 1) * nn + k] * inv_r02
        cN = hn * hn * hn * geo[(G_G + 2) * nn + k] * inv_r02
        cS = hs * hs * hs * geo[(G_G + 3) * nn + k] * inv_r02
        d = cE + cW + cN + cS
        b = -(e6 * (usx * (he - hw) * geo[G_IM * nn + k]
                    + usy * (hn - hs) * geo[(G_IM + 1) * nn + k]) + src)
        inv = 1.0 / d
        E[k] = cE * geo[G_MASK * nn + k] * inv
        W[k] = cW * geo[(G_MASK + 1) * nn + k] * inv
        N[k] = cN * geo[(G_MASK + 2) * nn + k] * inv
        S[k] = cS * geo[(G_MASK + 3) * nn + k] * inv
        D[k] = d
        B[k] = b * inv
        bnorm += b * b
    return nunk, math.sqrt(bnorm)


@njit(cache=True)
def _integrate_scaled(work, n, r0, ac, clip):
    """(fz, fx, fy) from the shared quadrature weights (the conservative rule of _integrate)."""
    m, nn, oP = n + 1, (n + 1) * (n + 1), W_HEADER
    ow = W_HEADER + (W_FIELDS + G_WZ) * nn
    r02 = r0 * r0
    a2 = ac * ac / r02
    dx = 2.0 / n
    fz = 0.0
    fx = 0.0
    fy = 0.0
    for i in range(m):
        y = -1.0 + i * dx
        for j in range(m):
            wk = work[ow + i * m + j]
            if wk == 0.0:
                continue
            p = work[oP + i * m + j]
            if clip and p < 0.0:
                p = 0.0
            f = wk * p
            fz += f
            x = -1.0 + j * dx
            if not (ac > 0.0 and x * x + y * y <= a2):
                fx -= f * x
                fy -= f * y
    return r02 * fz, r02 * fx, r02 * fy


@njit(cache=True)
def _assemble(scheme, n, r0, rstar, ac, h0, hmin, r1, r2, w, ux, uy,
              wx1, wy1, wx2, wy2, eta, kin, rim, work):
    """Fill the stencil fields in work; return the number of unknowns and
    |B|_2.  Equation at node P:  D p_P - sum C_nb p_nb = B, stored normalised:
    the fields hold D and C_nb / D, B / D (zero off the disc)."""
    m, nn, oP, oE, oW, oN, oS, oD, oB = _fields(n)
    dx = 2.0 * r0 / n
    rr0 = r0 * r0
    inside_lim = rr0 * (1.0 - 1e-12)
    nunk = 0
    bnorm = 0.0
    for i in range(m):
        y = -r0 + i * dx
        for j in range(m):
            x = -r0 + j * dx
            k = i * m + j
            work[oE + k] = 0.0
            work[oW + k] = 0.0
            work[oN + k] = 0.0
            work[oS + k] = 0.0
            work[oB + k] = 0.0
            if x * x + y * y >= inside_lim:
                work[oD + k] = 0.0
                continue
            nunk += 1
            aE, aW, aN, aS, ge, gw, gn, gs = _arms(x, y, dx, rr0, inside_lim)
            mx = 0.5 * (aE + aW)
            my = 0.5 * (aN + aS)
            if scheme == M_DIRECT:
                he = _h(x + 0.5 * aE, y, h0, rstar, ac, hmin)
                hw = _h(x - 0.5 * aW, y, h0, rstar, ac, hmin)
                hn = _h(x, y + 0.5 * aN, h0, rstar, ac, hmin)
                hs = _h(x, y - 0.5 * aS, h0, rstar, ac, hmin)
                cE = he * he * he / (aE * mx)
                cW = hw * hw * hw / (aW * mx)
                cN = hn * hn * hn / (aN * my)
                cS = hs * hs * hs / (aS * my)
                ue, _ = _usum(x + 0.5 * aE, y, kin, r1, r2, ux, uy,
                              wx1, wy1, wx2, wy2)
                uw, _ = _usum(x - 0.5 * aW, y, kin, r1, r2, ux, uy,
                              wx1, wy1, wx2, wy2)
                _, vn = _usum(x, y + 0.5 * aN, kin, r1, r2, ux, uy,
                              wx1, wy1, wx2, wy2)
                _, vs = _usum(x, y - 0.5 * aS, kin, r1, r2, ux, uy,
                              wx1, wy1, wx2, wy2)
                rhs = 6.0 * eta * ((ue * he - uw * hw) / mx
                                   + (vn * hn - vs * hs) / my) \
                    + 12.0 * eta * _dhdt(x, y, kin, w, wx1, wy1, wx2, wy2)
            else:
                hp = _h(x, y, h0, rstar, ac, hmin)
                a1 = hp * hp * hp
                gx, gy = _grad_h(x, y, rstar, ac)
                a2 = 3.0 * hp * hp * gx
                a3 = 3.0 * hp * hp * gy
                sx = aE + aW
                sy = aN + aS
                cE = 2.0 * a1 / (aE * sx) + a2 / sx
                cW = 2.0 * a1 / (aW * sx) - a2 / sx
                cN = 2.0 * a1 / (aN * sy) + a3 / sy
                cS = 2.0 * a1 / (aS * sy) - a3 / sy
                us, vs_ = _usum(x, y, kin, r1, r2, ux, uy, wx1, wy1, wx2, wy2)
                rhs = 6.0 * eta * (us * gx + vs_ * gy + hp * _div_usum(
                    x, y, kin, r1, r2, wx1, wy1, wx2, wy2)) \
                    + 12.0 * eta * _dhdt(x, y, kin, w, wx1, wy1, wx2, wy2)
            # the D p - sum C p = B form: B = -rhs (+ ghost data)
            b = -rhs
            c0 = rim[0]
            c2 = rim[1]
            cxr = rim[2]
            cyr = rim[3]
            hasrim = c0 != 0.0 or c2 != 0.0 or cxr != 0.0 or cyr != 0.0
            if ge:
                if hasrim:
                    xb = x + aE
                    hb = _h(xb, y, h0, rstar, ac, hmin)
                    b += cE * (c0 + (c2 + cxr * xb + cyr * y) / (hb * hb))
            else:
                work[oE + k] = cE
            if gw:
                if hasrim:
                    xb = x - aW
                    hb = _h(xb, y, h0, rstar, ac, hmin)
                    b += cW * (c0 + (c2 + cxr * xb + cyr * y) / (hb * hb))
            else:
                work[oW + k] = cW
            if gn:
                if hasrim:
                    yb = y + aN
                    hb = _h(x, yb, h0, rstar, ac, hmin)
                    b += cN * (c0 + (c2 + cxr * x + cyr * yb) / (hb * hb))
            else:
                work[oN + k] = cN
            if gs:
                if hasrim:
                    yb = y - aS
                    hb = _h(x, yb, h0, rstar, ac, hmin)
                    b += cS * (c0 + (c2 + cxr * x + cyr * yb) / (hb * hb))
            else:
                work[oS + k] = cS
            # stored normalised by the diagonal (what the sweeps use)
            d = cE + cW + cN + cS
            inv = 1.0 / d
            work[oE + k] *= inv
            work[oW + k] *= inv
            work[oN + k] *= inv
            work[oS + k] *= inv
            work[oD + k] = d
            work[oB + k] = b * inv
            bnorm += b * b
    return nunk, math.sqrt(bnorm)


@njit(cache=True, inline="always")
def _gs_value(work, k, m, oP, oE, oW, oN, oS, oD, oB):
    """The Gauss-Seidel value at an unknown node k (neighbours beyond the rim have C = 0, and
    an unknown's four neighbours are always inside the square)."""
    return (work[oB + k] + work[oE + k] * work[oP + k + 1] + work[oW + k] * work[oP + k - 1]
            + work[oN + k] * work[oP + k + m] + work[oS + k] * work[oP + k - m])


@njit(cache=True)
def _residual(work, n, project):
    """|L p - B|_2 over the unknowns, with the constraint p >= 0 where it is active."""
    m, nn, P, E, W, N, S, D, B = _views(work, n)
    one = np.uint64(1)
    um = np.uint64(m)
    acc = 0.0
    for q in range(m + 1, nn - m - 1):      # unknowns are never on the square's edge
        k = np.uint64(q)
        d = D[k]
        if d == 0.0:
            continue
        g = B[k] + E[k] * P[k + one] + W[k] * P[k - one] + N[k] * P[k + um] + S[k] * P[k - um]
        r = d * (g - P[k])
        if project and P[k] <= 0.0 and r < 0.0:
            r = 0.0      # active constraint p = 0 with L p - B >= 0
        acc += r * r
    return math.sqrt(acc)


@njit(cache=True)
def _rescale_start(work, n):
    """Scale the start field p by the lambda >= 0 that minimises |lambda L p - B| (one matrix
    product).  Between steps a pair's state changes mostly in the size of its velocities, and
    the cavitating solution is homogeneous of degree one in them, so the rescaled previous
    field is a much better start than the field itself."""
    m, nn, oP, oE, oW, oN, oS, oD, oB = _fields(n)
    num = 0.0
    den = 0.0
    for k in range(nn):
        d = work[oD + k]
        if d == 0.0:
            continue
        # L p = D p - sum C p = D (p - (g - B/D))
        lp = d * (work[oP + k] - _gs_value(work, k, m, oP, oE, oW, oN, oS, oD, oB)
                  + work[oB + k])
        num += lp * d * work[oB + k]
        den += lp * lp
    if den > 0.0:
        lam = num / den
        if lam < 0.0:
            lam = 0.0
        for k in range(nn):
            work[oP + k] *= lam


@njit(cache=True)
def _solve_sor(work, n, omega, project, tol, bnorm, max_iter):
    """Red-black (projected) SOR; returns (sweeps, relative residual).

    Each sweep accumulates the size of its own updates, D (p_new - p_old)/omega, a cheap
    estimate of the residual; only when that estimate is below tol is the true residual
    computed (one matrix product), and the solve stops when the true one is below tol too.
    Each row's unknowns are one run of nodes (the disc is convex): the sweeps visit only those."""
    m, nn, P, E, W, N, S, D, B = _views(work, n)
    lo = np.zeros(m, np.int64)
    hi = np.zeros(m, np.int64)
    for i in range(m):
        for j in range(m):
            if D[i * m + j] != 0.0:
                if hi[i] == 0:
                    lo[i] = j
                hi[i] = j + 1
    # unsigned indices: numba then drops its negative-index test, which made the sweep 2.4x
    # slower (an unknown's neighbours k +- 1, k +- m are always on the grid)
    one = np.uint64(1)
    um = np.uint64(m)
    it = 0
    res = _residual(work, n, project) / bnorm
    inv_om = 1.0 / omega
    while res > tol and it < max_iter:
        est = 0.0
        for colour in range(2):
            for i in range(m):
                j0 = lo[i] + ((i + lo[i] + colour) & 1)
                start = np.uint64(i * m + j0)
                for q in range((hi[i] - j0 + 1) // 2):
                    k = start + np.uint64(2 * q)
                    g = (B[k] + E[k] * P[k + one] + W[k] * P[k - one]
                         + N[k] * P[k + um] + S[k] * P[k - um])
                    old = P[k]
                    v = old + omega * (g - old)
                    if project:
                        v = max(v, 0.0)
                    P[k] = v
                    r = D[k] * (v - old)
                    est += r * r
        it += 1
        if math.sqrt(est) * inv_om <= tol * bnorm or it >= max_iter:
            res = _residual(work, n, project) / bnorm
    return it, res


@njit(cache=True)
def _solve_thesis_gs(work, n, tol_change, max_iter):
    """Lexicographic Gauss-Seidel, stop when max |dp| < tol_change."""
    m, nn, oP, oE, oW, oN, oS, oD, oB = _fields(n)
    it = 0
    while it < max_iter:
        change = 0.0
        for k in range(nn):
            if work[oD + k] == 0.0:
                continue
            g = _gs_value(work, k, m, oP, oE, oW, oN, oS, oD, oB)
            d = abs(g - work[oP + k])
            if d > change:
                change = d
            work[oP + k] = g
        it += 1
        if change < tol_change:
            break
        if not math.isfinite(change):
            # the scheme is not diagonally dominant everywhere (its grad(h^3) term can turn a
            # coefficient negative next to a flattened contact): on coarse grids it can diverge
            break
    return it, change


@njit(cache=True)
def _integrate(work, n, r0, ac, rstar, scheme, clip, cosphi):
    """Integrate p into (fz, fx, fy); fx, fy are the thesis's components
    -(1/r0) * integral of p x (resp. p y) over the curved (non-flat) part."""
    m = n + 1
    oP = W_HEADER
    dx = 2.0 * r0 / n
    rr0 = r0 * r0
    lim = rr0 * (1.0 - 1e-12)
    a2 = ac * ac
    fz = 0.0
    fx = 0.0
    fy = 0.0
    if scheme == M_THESIS:
        # the listing: node sum times dx^2 over nodes inside the circle
        for i in range(m):
            y = -r0 + i * dx
            for j in range(m):
                x = -r0 + j * dx
                rr = x * x + y * y
                if rr > rr0:
                    continue
                p = work[oP + i * m + j]
                if clip and p < 0.0:
                    p = 0.0
                f = p * dx * dx
                if ac > 0.0 and rr <= a2:
                    fz += f
                else:
                    wz = 1.0
                    if cosphi:
                        wz = math.sqrt(max(0.0, 1.0 - rr / rr0))
                    fz += f * wz
                    fx -= f * x / r0
                    fy -= f * y / r0
        return fz, fx, fy
    # conservative: tensor trapezoid with exact end pieces to the circle,
    # averaged over the two orderings (rows first, columns first) so that
    # the quadrature has the symmetry of the grid
    for order in range(2):
        for i in range(m):
            a = -r0 + i * dx            # outer coordinate
            if a * a >= lim:
                continue
            al = a - dx
            au = a + dx
            below = al if al * al < lim else -r0
            above = au if au * au < lim else r0
            wa = 0.25 * (above - below)   # 0.5 trapezoid x 0.5 average
            c = math.sqrt(rr0 - a * a)
            gz = 0.0
            gx = 0.0
            gy = 0.0
            for j in range(m):
                b = -r0 + j * dx        # inner coordinate
                if a * a + b * b >= lim:
                    continue
                bl = b - dx
                br = b + dx
                left = bl if bl * bl + a * a < lim else -c
                right = br if br * br + a * a < lim else c
                wb = 0.5 * (right - left)
                if order == 0:
                    x = b
                    y = a
                    p = work[oP + i * m + j]
                else:
                    x = a
                    y = b
                    p = work[oP + j * m + i]
                if clip and p < 0.0:
                    p = 0.0
                rr = x * x + y * y
                if ac > 0.0 and rr <= a2:
                    gz += wb * p
                else:
                    wz = 1.0
                    if cosphi:
                        wz = math.sqrt(max(0.0, 1.0 - rr / rr0))
                    gz += wb * p * wz
                    gx -= wb * p * x / r0
                    gy -= wb * p * y / r0
            fz += wa * gz
            fx += wa * gx
            fy += wa * gy
    return fz, fx, fy


@njit(cache=True)
def solve_field(scheme, r1, r2, h0, w, ux, uy, wx1, wy1, wx2, wy2, eta, n,
                params, work):
    """Solve one pair with scheme M_DIRECT or M_THESIS on an n x n grid.

    The pressure field is left in work[W_HEADER : W_HEADER + (n+1)^2]
    (row i = y index, column j = x index, x_j = -r0 + j*2r0/n).
    Returns (fz, fx, fy, iterations, residual, status).  For the thesis
    scheme 'residual' is the last max |dp| between sweeps."""
    if n < 2 or work.shape[0] < W_HEADER + (W_FIELDS + W_GEOMETRY) * (n + 1) * (n + 1) \
            or r1 <= 0.0 or r2 <= 0.0:
        return 0.0, 0.0, 0.0, 0, 0.0, ST_BAD_INPUT
    hmin = params[P_HMIN]
    hmax = params[P_HMAX]
    if h0 > hmax:
        return 0.0, 0.0, 0.0, 0, 0.0, ST_INACTIVE
    rstar, r0, ac = film_geometry(r1, r2, h0, hmin)
    if h0 <= 0.0 and ac <= 0.0:
        return 0.0, 0.0, 0.0, 0, 0.0, ST_BAD_INPUT   # needs hmin > 0
    kin = int(params[P_KIN])
    cav = int(params[P_CAV])
    if cav == CAV_AUTO:
        cav = CAV_PROJECTED if scheme == M_DIRECT else CAV_POSTHOC
    rim = np.empty(4)
    rim[0] = params[P_RIM_C0]
    rim[1] = params[P_RIM_C2]
    rim[2] = params[P_RIM_CX]
    rim[3] = params[P_RIM_CY]
    cosphi = params[P_THESIS_COSPHI] != 0.0
    # the engine's case (conservative scheme, uniform entrainment velocity, p = 0 on the rim)
    # runs on the grid geometry shared by all pairs; the others build it node by node
    scaled = (scheme == M_DIRECT and kin == KIN_CONSISTENT and not cosphi
              and rim[0] == 0.0 and rim[1] == 0.0 and rim[2] == 0.0 and rim[3] == 0.0)
    if scaled:
        usx, usy = _usum(0.0, 0.0, kin, r1, r2, ux, uy, wx1, wy1, wx2, wy2)
        nunk, bnorm = _assemble_scaled(n, r0, rstar, ac, h0, hmin, usx, usy, w, eta, work)
    else:
        nunk, bnorm = _assemble(scheme, n, r0, rstar, ac, h0, hmin, r1, r2, w,
                                ux, uy, wx1, wy1, wx2, wy2, eta, kin, rim, work)
    m = n + 1
    nn = m * m
    oP = W_HEADER
    warm = params[P_WARM] != 0.0 and work[2] == 1.0 and work[0] == n \
        and work[1] == r0
    if not warm:
        for k in range(nn):
            work[oP + k] = 0.0
    elif cav == CAV_PROJECTED and scheme == M_DIRECT:
        for k in range(nn):
            if work[oP + k] < 0.0:
                work[oP + k] = 0.0
    for k in range(nn):
        if work[oP + 5 * nn + k] == 0.0:   # D == 0: outside the disc
            work[oP + k] = 0.0
    work[0] = n
    work[1] = r0
    work[2] = 1.0
    if bnorm == 0.0:
        for k in range(nn):
            work[oP + k] = 0.0
        return 0.0, 0.0, 0.0, 0, 0.0, ST_OK
    max_iter = int(params[P_MAX_ITER])
    status = ST_OK
    if warm and params[P_WARM] >= 2.0:
        _rescale_start(work, n)
    if scheme == M_DIRECT:
        omega = params[P_OMEGA]
        if omega <= 0.0:
            # measured optimum (docs/accuracy.md): the Poisson value of a grid of half the
            # size, 2/(1 + sin(2 pi/n)); the Poisson value 2/(1 + sin(pi/n)) takes about twice
            # the sweeps on these films (the h^3 weight makes the rim region dominate)
            omega = 2.0 / (1.0 + math.sin(2.0 * math.pi / n))
        it, res = _solve_sor(work, n, omega, cav == CAV_PROJECTED,
                             params[P_TOL], bnorm, max_iter)
        if res > params[P_TOL]:
            status |= ST_CAP
    else:
        it, res = _solve_thesis_gs(work, n, params[P_THESIS_TOL], max_iter)
        if not math.isfinite(res):
            # diverged: counted as not converged, and the pair gets the exact squeeze force of
            # its film instead of a non-finite one (the field is cleared for the next start)
            for k in range(nn):
                work[oP + k] = 0.0
            work[2] = 0.0
            fz = squeeze_force(r1, r2, h0, w, eta, hmin, hmax, cav != CAV_NONE)
            return fz, 0.0, 0.0, it, res, status | ST_CAP
        if res >= params[P_THESIS_TOL]:
            status |= ST_CAP
    clip = cav != CAV_NONE
    if scaled:
        fz, fx, fy = _integrate_scaled(work, n, r0, ac, clip)
    else:
        fz, fx, fy = _integrate(work, n, r0, ac, rstar, scheme, clip, cosphi)
    return fz, fx, fy, it, res, status


@njit(cache=True)
def pair_force(method, r1, r2, h0, w, ux, uy, wx1, wy1, wx2, wy2, eta, grid,
               params, work):
    """Lubrication force on sphere 2 in the local frame (see module doc).

    method: M_CLOSED (0), M_DIRECT (1), M_THESIS (2), M_DATABASE (3).
    For M_DIRECT / M_THESIS, work needs work_size(grid) float64 entries (the
    pressure field and scratch; keep one per pair for warm starts).  For
    M_DATABASE, work is the packed table (Database.packed).  M_CLOSED ignores
    work.  Returns (fz, fx, fy, iterations, residual, status)."""
    if h0 > params[P_HMAX]:
        return 0.0, 0.0, 0.0, 0, 0.0, ST_INACTIVE
    if method == M_CLOSED:
        cav = int(params[P_CAV]) != CAV_NONE
        fz = squeeze_force(r1, r2, h0, w, eta, params[P_HMIN],
                           params[P_HMAX], cav)
        return fz, 0.0, 0.0, 0, 0.0, ST_OK
    if method == M_DIRECT or method == M_THESIS:
        return solve_field(method, r1, r2, h0, w, ux, uy, wx1, wy1, wx2, wy2,
                           eta, grid, params, work)
    if method == M_DATABASE:
        fz, st = db_lookup(work, r1, r2, h0, w, ux, uy, wx1, wy1, wx2, wy2,
                           eta, params)
        return fz, 0.0, 0.0, 0, 0.0, st
    return 0.0, 0.0, 0.0, 0, 0.0, ST_BAD_INPUT


# --- plain Python wrapper ---------------------------------------------------

@dataclass
class PairSolution:
    fz: float
    fx: float
    fy: float
    iterations: int
    residual: float
    status: int
    method: str
    grid: int
    r0: float
    pressure: np.ndarray | None   # (grid+1, grid+1), row = y, col = x
    x: np.ndarray | None          # node coordinates (same along y)

    @property
    def capped(self):
        return bool(self.status & ST_CAP)


def solve_pair(r1=10.0, r2=10.0, h0=0.5, w=-1.0, ux=0.0, uy=0.0, wx1=0.0,
               wy1=0.0, wx2=0.0, wy2=0.0, eta=1.0, method="direct", grid=20,
               params=None, work=None, database=None, **param_kw):
    """Solve one pair and return a :class:`PairSolution` (Python level).

    ``method`` is a name ("closed", "direct", "thesis", "database") or code.
    Extra keywords go to :func:`default_params` when params is None.
    """
    code = METHOD_NAMES[method] if isinstance(method, str) else int(method)
    name = {v: k for k, v in METHOD_NAMES.items()}[code]
    if params is None:
        params = default_params(**param_kw)
    if code == M_DATABASE:
        if database is None:
            from .database import get_database
            database = get_database()
        work = database.packed()
    elif work is None:
        work = np.zeros(work_size(grid))
    fz, fx, fy, it, res, st = pair_force(code, r1, r2, h0, w, ux, uy, wx1,
                                         wy1, wx2, wy2, eta, grid, params,
                                         work)
    pressure = None
    xs = None
    r0 = film_geometry(r1, r2, h0, params[P_HMIN])[1]
    if code in (M_DIRECT, M_THESIS) and not st & (ST_INACTIVE | ST_BAD_INPUT):
        m = grid + 1
        pressure = work[W_HEADER:W_HEADER + m * m].reshape(m, m).copy()
        xs = -r0 + np.arange(m) * (2.0 * r0 / grid)
    return PairSolution(float(fz), float(fx), float(fy), int(it), float(res),
                        int(st), name, int(grid), float(r0), pressure, xs)
