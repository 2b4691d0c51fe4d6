"""Closed-form squeeze film against an independent 1-D axisymmetric solve."""
import math

import numpy as np
import pytest

from trubal.lubrication.closed_form import (film_geometry, film_thickness,
                                            implicit_normal_gap_update,
                                            squeeze_coefficient,
                                            squeeze_force, squeeze_primitive)


def axisym_force(r1, r2, h0, hmin=0.1, ncell=40000):
    """Finite-volume solve of (1/r)(r h^3 p')' = -12 (eta = V = 1), p(r0)=0.

    Independent of the closed form: integrates the flux r h^3 p' = -6 r^2
    from the centre, then p from the rim inwards, then F = sum 2 pi r p dr.
    """
    rstar, r0, ac = film_geometry(r1, r2, h0, hmin)
    edges = np.linspace(0.0, r0, ncell + 1)
    rc = 0.5 * (edges[1:] + edges[:-1])
    h = np.array([film_thickness(r * r, h0, rstar, ac, hmin) for r in edges])
    dpdr = np.zeros_like(edges)
    dpdr[1:] = -6.0 * edges[1:] / h[1:] ** 3
    # p at the edges, integrating dp/dr from the rim (trapezoid)
    dp = 0.5 * (dpdr[1:] + dpdr[:-1]) * np.diff(edges)
    p_edges = np.concatenate([np.cumsum(dp[::-1])[::-1], [0.0]]) * -1.0
    p_c = 0.5 * (p_edges[1:] + p_edges[:-1])
    return float(np.sum(2.0 * math.pi * rc * p_c * np.diff(edges)))


@pytest.mark.parametrize("r1,r2,h0", [(10, 10, 1.0), (10, 10, 0.5),
                                      (10, 10, 0.1), (10, 10, 0.05),
                                      (10, 10, -0.3), (10, 15, 0.3),
                                      (10, 15, 0.02), (5, 20, 0.7)])
def test_closed_form_matches_axisymmetric_solve(r1, r2, h0):
    ref = axisym_force(r1, r2, h0)
    got = squeeze_force(r1, r2, h0, -1.0, 1.0, 0.1, 1.0, True)
    assert got == pytest.approx(ref, rel=2e-6)


def test_thesis_values_and_continuity():
    # values for R = 10, eta = V = 1 (hand check of the formula)
    for h0, f in [(1.0, 240.428), (0.5, 654.498), (0.1, 4356.869)]:
        assert squeeze_force(10., 10., h0, -1., 1., 0.1, 1., True) \
            == pytest.approx(f, rel=1e-5)
    below = squeeze_coefficient(10., 10., 0.1 - 1e-10, 1.0, 0.1)
    above = squeeze_coefficient(10., 10., 0.1, 1.0, 0.1)
    assert below == pytest.approx(above, rel=1e-6)


def test_cavitation_and_range():
    assert squeeze_force(10., 10., 0.5, +0.3, 1.0, 0.1, 1.0, True) == 0.0
    f = squeeze_force(10., 10., 0.5, -0.3, 1.0, 0.1, 1.0, True)
    g = squeeze_force(10., 10., 0.5, +0.3, 1.0, 0.1, 1.0, False)
    assert g == pytest.approx(-f)
    assert squeeze_force(10., 10., 1.01, -1.0, 1.0, 0.1, 1.0, True) == 0.0
    # linear in viscosity
    assert squeeze_force(10., 10., 0.5, -0.3, 2.5, 0.1, 1.0, True) \
        == pytest.approx(2.5 * f)


def test_primitive_is_antiderivative():
    for h in [0.9, 0.4, 0.12, 0.05, -0.4]:
        d = 1e-6
        num = (squeeze_primitive(10., 15., h + d, 1., 0.1, 1.)
               - squeeze_primitive(10., 15., h - d, 1., 0.1, 1.)) / (2 * d)
        assert num == pytest.approx(squeeze_coefficient(10., 15., h, 1., 0.1),
                                    rel=1e-5)


@pytest.mark.parametrize("dt", [1e-4, 1e-2, 1.0, 100.0])
def test_implicit_update_stops_at_exact_gap(dt):
    """Pair under lubrication alone: the gap must stop where the impulse
    Phi(h_i) - Phi(h_stop) equals the initial momentum, for any dt."""
    r1 = r2 = 10.0
    meff = 50.0
    h, w = 1.0, -2.0
    target = squeeze_primitive(r1, r2, h, 1., 0.1, 1.) + meff * w
    # solve Phi(h_stop) = target by bisection (independent of the update)
    lo, hi = -5.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if squeeze_primitive(r1, r2, mid, 1., 0.1, 1.) > target:
            hi = mid
        else:
            lo = mid
    h_stop = 0.5 * (lo + hi)
    for _ in range(int(min(2e4, 50.0 / dt)) + 50):
        h_new, w_new, f = implicit_normal_gap_update(r1, r2, meff, h, w, 0.0,
                                                     dt, 1.0, 0.1, 1.0)
        assert w_new <= 0.0 and f >= 0.0 and h_new <= h
        h, w = h_new, w_new
    assert h == pytest.approx(h_stop, abs=1e-6 + 1e-3 * abs(h_stop))


def test_implicit_update_matches_small_step_explicit():
    h, w = 0.5, -0.01
    meff, dt = 10.0, 1e-5
    h1, w1, f = implicit_normal_gap_update(10., 10., meff, h, w, 0.0, dt,
                                           1.0, 0.1, 1.0)
    fexp = squeeze_force(10., 10., h, w, 1.0, 0.1, 1.0, True)
    assert f == pytest.approx(fexp, rel=1e-3)
    # separating: no suction
    h2, w2, f2 = implicit_normal_gap_update(10., 10., meff, h, 0.01, 0.0, dt,
                                            1.0, 0.1, 1.0)
    assert f2 == 0.0 and w2 == 0.01


def test_pressure_on_a_film_flat_to_its_rim_is_stefans():
    """A gap so far closed that the flat film reaches past the projected disc (ac >= r0):
    parallel plates a distance hmin apart, whose squeeze pressure is Stefan's
    p(r) = 3 eta V (a^2 - r^2) / h^3, and force 3 pi eta V a^4 / (2 h^3)."""
    from trubal.lubrication.closed_form import squeeze_pressure
    r1 = r2 = 1.0
    hmin, h0, eta, w = 0.1, -0.3, 2.5, -0.7
    rstar, r0, ac = film_geometry(r1, r2, h0, hmin)
    assert ac >= 0.25 * (r1 + r2) and r0 == ac
    v = -w
    for r in (0.0, 0.2 * ac, 0.5 * ac, 0.9 * ac):
        stefan = 3.0 * eta * v * (ac * ac - r * r) / hmin ** 3
        assert squeeze_pressure(r, r1, r2, h0, w, eta, hmin) == pytest.approx(stefan, rel=1e-12)
    assert squeeze_pressure(1.01 * ac, r1, r2, h0, w, eta, hmin) == 0.0
    force = squeeze_force(r1, r2, h0, w, eta, hmin, 1.0, False)
    assert force == pytest.approx(1.5 * math.pi * eta * v * ac ** 4 / hmin ** 3, rel=1e-12)


@pytest.mark.parametrize("h0", [0.05, -0.02, 0.3])
def test_squeeze_pressure_meets_ambient_at_the_rim_and_is_continuous(h0):
    """Reynolds' boundary condition: the film's pressure falls to the ambient (zero) at the
    rim of the disc, and it is continuous where a flattened film meets the curved one."""
    from trubal.lubrication.closed_form import squeeze_pressure
    r1, r2, hmin, eta, w = 1.0, 1.5, 0.1, 1.0, -1.0
    rstar, r0, ac = film_geometry(r1, r2, h0, hmin)
    peak = squeeze_pressure(0.0, r1, r2, h0, w, eta, hmin)
    assert peak > 0.0
    assert abs(squeeze_pressure(r0 * (1 - 1e-9), r1, r2, h0, w, eta, hmin)) < 1e-6 * peak
    if ac > 0.0:
        inner = squeeze_pressure(ac * (1 - 1e-9), r1, r2, h0, w, eta, hmin)
        outer = squeeze_pressure(ac * (1 + 1e-9), r1, r2, h0, w, eta, hmin)
        assert inner == pytest.approx(outer, rel=1e-6)


@pytest.mark.parametrize("ha,hb", [(-0.9, 0.05), (-0.6, -0.2), (0.02, 0.6)])
def test_primitive_differences_are_integrals_of_the_coefficient(ha, hb):
    """Phi(hb) - Phi(ha) is the integral of c(h) from ha to hb, checked with scipy's
    adaptive quadrature, across deep overlaps where the flattened film is split in panels."""
    from scipy.integrate import quad
    r1, r2, hmin, hmax = 10.0, 15.0, 0.1, 1.0
    want, _ = quad(lambda h: squeeze_coefficient(r1, r2, h, 1.0, hmin), ha, hb,
                   points=[hmin] if ha < hmin < hb else None, epsabs=0, epsrel=1e-11,
                   limit=200)
    got = squeeze_primitive(r1, r2, hb, 1.0, hmin, hmax) - \
        squeeze_primitive(r1, r2, ha, 1.0, hmin, hmax)
    assert got == pytest.approx(want, rel=1e-7)
