"""Closed-form lubrication forces and the implicit normal-gap update.

All functions are ``@njit(cache=True)`` kernels, callable from numba
code and from Python.  Conventions (see docs/lubrication.md):

* ``w`` is dh0/dt, the rate of change of the surface gap (negative while the
  spheres approach); the approach speed is V = -w.
* Forces are positive when repulsive.
* ``hmin`` is the flattened-contact film (thesis: 0.1).  For h0 < hmin the
  thesis replaces the two caps by a flat circular film of thickness hmin and
  radius ``a_c`` (cases (b) and (c) of section 4.4).
"""

import math

import numpy as np
from numba import njit

from ..engine.lanes import sel


@njit(cache=True)
def reduced_radius(r1, r2):
    return r1 * r2 / (r1 + r2)


@njit(cache=True)
def film_geometry(r1, r2, h0, hmin):
    """Return (rstar, r0, ac) of the thesis film.

    rstar: reduced radius R1 R2/(R1+R2).
    r0:    radius of the projected disc, (R1+R2)/4 as in the LUB listing,
           enlarged to ac when the flat contact is wider (case (c)).
    ac:    radius of the flat film (0 when h0 >= hmin).  From the listing:
           each sphere is flattened by (hmin-h0)/2 and the chord of a sphere
           of radius (R1+R2+hmin)/2 at that depth is used.
    """
    rstar = r1 * r2 / (r1 + r2)
    r0 = 0.25 * (r1 + r2)
    ac = 0.0
    if h0 < hmin:
        ac = math.sqrt((hmin - h0) * (r1 + r2 + hmin) * 0.5)
        if ac > r0:
            r0 = ac
    return rstar, r0, ac


@njit(cache=True, inline="always")
def film_thickness(rr, h0, rstar, ac, hmin):
    """Film thickness at squared radius rr (= x^2 + y^2).

    Spherical film h0 + rr/(2 R*) when ac == 0; otherwise hmin inside the flat
    zone and hmin + (rr - ac^2)/(2 R*) outside it (continuous at ac).
    """
    if ac <= 0.0:
        return h0 + 0.5 * rr / rstar
    a2 = ac * ac
    if rr <= a2:
        return hmin
    return hmin + 0.5 * (rr - a2) / rstar


# error_model='numpy': both films are computed and one is picked, and the one not picked may
# divide by zero (a gap of exactly 0 in the spherical formula)
@njit(cache=True, error_model="numpy")
def squeeze_coefficient(r1, r2, h0, eta, hmin):
    """Dashpot coefficient c = F/V of the thesis squeeze film (V > 0).

    Spherical film (h0 >= hmin), exact for p = 0 at r0:
        c = 6 pi eta R*^2 / h0 * (1 - h0/hb)^2,  hb = h0 + r0^2/(2 R*)
    Flattened film (h0 < hmin): Stefan disc of radius ac and film hmin in
    series with the spherical annulus, see docs/lubrication.md.  (Written with
    as few divisions as it takes, and without the square root of ac: the
    lubrication pass calls it once or twice per pair and step.)  Floats, or
    lanes vectors of radii and gaps (engine/lanes.py): both films are computed
    and the one that applies is picked, so a lane gets the bits of a float.
    """
    rsum = r1 + r2
    inv_rstar = rsum / (r1 * r2)
    r02 = 0.0625 * rsum * rsum          # r0^2 with r0 = (R1+R2)/4
    d = 0.5 * r02 * inv_rstar           # hb - h0
    hb = h0 + d
    # 6 pi eta R*^2/h0 (d/hb)^2
    spherical = 6.0 * math.pi * eta * d * d / (h0 * hb * hb * inv_rstar * inv_rstar)
    hf = hmin
    a2 = (hmin - h0) * (rsum + hmin) * 0.5      # ac^2 (film_geometry)
    ih = 1.0 / hf
    stefan = 1.5 * math.pi * eta * a2 * a2 * ih * ih * ih
    d = 0.5 * (r02 - a2) * inv_rstar          # hb - hf
    ib = 1.0 / (hf + d)
    rstar = 1.0 / inv_rstar
    pc = 3.0 * eta * rstar * (ih * ih - ib * ib)
    annulus = 6.0 * math.pi * eta * rstar * rstar * d * d * ih * ib * ib
    # case (c), a2 >= r0^2: the whole disc is flat
    flat = sel(a2 >= r02, stefan, annulus + math.pi * a2 * pc + stefan)
    return sel(h0 >= hmin, spherical, flat)


@njit(cache=True)
def squeeze_force(r1, r2, h0, w, eta, hmin, hmax, cavitation):
    """Closed-form normal squeeze force (repulsive > 0) on the truncated disc.

    w = dh0/dt.  With cavitation (cavitation=True) a separating pair (w > 0)
    gets no force at all (the whole film would be in tension); without it the
    force is the linear, attractive mirror image.  Zero when h0 > hmax.
    """
    if h0 > hmax:
        return 0.0
    v = -w
    if cavitation and v <= 0.0:
        return 0.0
    return squeeze_coefficient(r1, r2, h0, eta, hmin) * v


@njit(cache=True)
def squeeze_pressure(r, r1, r2, h0, w, eta, hmin):
    """Closed-form pressure p(r) of pure squeeze (no cavitation applied)."""
    rstar, r0, ac = film_geometry(r1, r2, h0, hmin)
    if r >= r0:
        return 0.0
    v = -w
    if ac <= 0.0:
        h = h0 + 0.5 * r * r / rstar
        hb = h0 + 0.5 * r0 * r0 / rstar
        return 3.0 * eta * v * rstar * (1.0 / (h * h) - 1.0 / (hb * hb))
    hf = hmin
    a2 = ac * ac
    if ac >= r0:
        return 3.0 * eta * v * (a2 - r * r) / (hf * hf * hf)
    hb = hf + 0.5 * (r0 * r0 - a2) / rstar
    pc = 3.0 * eta * v * rstar * (1.0 / (hf * hf) - 1.0 / (hb * hb))
    if r <= ac:
        return pc + 3.0 * eta * v * (a2 - r * r) / (hf * hf * hf)
    h = hf + 0.5 * (r * r - a2) / rstar
    return 3.0 * eta * v * rstar * (1.0 / (h * h) - 1.0 / (hb * hb))


@njit(cache=True)
def sliding_lift_infinite(rstar, h0, u, eta):
    """Reference only: half-Sommerfeld lift of the sphere-plane wedge.

    Clipping the infinite-domain solution p = -(6/5) eta U x / h^2 to p >= 0
    gives F = (6 sqrt(2) pi / 5) eta |U| R*^1.5 / sqrt(h0).  It is NOT the
    lift of the thesis model (finite disc, p = 0 on r0 makes it 5x smaller
    at h0 = 1), so method 0 does not use it; see docs/lubrication.md.
    """
    return 6.0 * math.sqrt(2.0) * math.pi / 5.0 * eta * abs(u) \
        * rstar ** 1.5 / math.sqrt(h0)


# --- implicit integration of the squeeze dashpot ----------------------------

_GL_X = np.array([-0.9602898564975363, -0.7966664774136267,
                  -0.5255324099163290, -0.1834346424956498,
                  0.1834346424956498, 0.5255324099163290,
                  0.7966664774136267, 0.9602898564975363])
_GL_W = np.array([0.1012285362903763, 0.2223810344533745,
                  0.3137066661229267, 0.3626837833783620,
                  0.3626837833783620, 0.3137066661229267,
                  0.2223810344533745, 0.1012285362903763])


@njit(cache=True)
def _g_spherical(h, delta):
    # primitive of (1/h) (delta/(h+delta))^2
    return math.log(h / (h + delta)) + delta / (h + delta)


@njit(cache=True)
def squeeze_primitive(r1, r2, h, eta, hmin, hmax):
    """Return Phi(h) = integral of c(h') dh' (up to a constant).

    c(h) is :func:`squeeze_coefficient`, zero above hmax.  The lubrication
    impulse on the pair while the gap goes from ha to hb (approaching) is
    exactly Phi(ha) - Phi(hb), whatever the motion within the step.
    """
    rstar = r1 * r2 / (r1 + r2)
    r0 = 0.25 * (r1 + r2)
    delta = 0.5 * r0 * r0 / rstar
    k = 6.0 * math.pi * eta * rstar * rstar
    if h > hmax:
        h = hmax
    if h >= hmin:
        return k * _g_spherical(h, delta)
    # flattened part: Gauss-Legendre on [h, hmin] (c is smooth there);
    # split into panels so that the quadrature stays accurate for deep
    # overlaps
    base = k * _g_spherical(hmin, delta)
    npan = 1 + int((hmin - h) / 0.25)
    width = (hmin - h) / npan
    s = 0.0
    for ip in range(npan):
        a = h + ip * width
        mid = a + 0.5 * width
        for q in range(8):
            s += _GL_W[q] * squeeze_coefficient(
                r1, r2, mid + 0.5 * width * _GL_X[q], eta, hmin)
    s *= 0.5 * width
    return base - s


@njit(cache=True)
def implicit_normal_gap_update(r1, r2, m_eff, h, w, a_other, dt, eta, hmin,
                               hmax):
    """Advance the relative normal motion of a pair over one step.

    The squeeze force of the thesis film (closed form) is integrated exactly;
    all other forces on the pair enter through the explicit relative normal
    acceleration ``a_other`` (= F_other_on_2/m2 - F_other_on_1/m1 along z).

    Unknowns: h' (new gap) and w' (new dh/dt) with
        h' = h + dt w'                          (position update)
        w' = w + dt a_other + (Phi(h) - Phi(h'))/m_eff   when approaching
    Phi is :func:`squeeze_primitive`.  The root is unique (the residual is
    monotone in h') and lies in [h + dt w*, h] with w* = w + dt a_other, so
    the gap never jumps past the stopping point and the film never pulls.

    Returns (h_new, w_new, f_avg): f_avg = m_eff (w' - w*)/dt >= 0 is the
    mean repulsive lubrication force over the step, to be applied along z
    to sphere 2 (and -f_avg to sphere 1) in place of the explicit force.
    """
    wstar = w + dt * a_other
    if wstar >= 0.0 or h + dt * wstar > hmax:
        # separating (no suction with cavitation), or the free motion stays
        # above the active window: plain update, no lubrication impulse
        return h + dt * wstar, wstar, 0.0
    phi_h = squeeze_primitive(r1, r2, h, eta, hmin, hmax)
    lo = h + dt * wstar
    hi = h
    if hmin <= 0.0 and lo <= 0.0:
        lo = 1e-12 * max(h, 1e-300)
    # residual f(x) = x - h - dt*(wstar + (phi_h - Phi(x))/m_eff); increasing
    x = 0.5 * (lo + hi)
    for it in range(200):
        phx = squeeze_primitive(r1, r2, x, eta, hmin, hmax)
        f = x - h - dt * (wstar + (phi_h - phx) / m_eff)
        if f > 0.0:
            hi = x
        else:
            lo = x
        cx = 0.0
        if x <= hmax:
            cx = squeeze_coefficient(r1, r2, x, eta, hmin)
        df = 1.0 + dt * cx / m_eff
        xn = x - f / df
        if xn <= lo or xn >= hi:
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= 1e-14 * (abs(x) + 1e-300) or hi - lo <= 1e-15 * (
                abs(hi) + 1e-300):
            x = xn
            break
        x = xn
    w_new = (x - h) / dt
    f_avg = m_eff * (w_new - wstar) / dt
    if f_avg < 0.0:
        f_avg = 0.0
    return x, w_new, f_avg
