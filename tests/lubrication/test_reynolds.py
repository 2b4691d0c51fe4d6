"""Direct solvers against independent oracles."""
import math

import numpy as np
import pytest

from trubal.lubrication import (M_CLOSED, M_DIRECT, ST_CAP,
                                ST_INACTIVE, default_params, pair_force,
                                solve_pair, work_size)
from trubal.lubrication.closed_form import squeeze_force, squeeze_pressure
from trubal.lubrication.constants import (CAV_NONE, CAV_POSTHOC, KIN_THESIS,
                                          P_RIM_CX)

GRIDS = (10, 20, 40, 80)


def _exact_field(sol, h0, r1=10.0, r2=10.0):
    X, Y = np.meshgrid(sol.x, sol.x)
    rr = np.hypot(X, Y)
    return np.vectorize(lambda r: squeeze_pressure(r, r1, r2, h0, -1.0, 1.0,
                                                   0.1))(rr)


def _order(e):
    e = np.abs(np.asarray(e, dtype=float))
    return np.log2(e[:-1] / e[1:])


@pytest.mark.parametrize("h0", [0.1, 0.5, 1.0])
def test_squeeze_pressure_second_order(h0):
    errs = []
    for n in GRIDS:
        s = solve_pair(h0=h0, grid=n)
        assert s.status == 0
        ex = _exact_field(s, h0)
        errs.append(np.abs(s.pressure - ex).max() / ex.max())
    orders = _order(errs)
    # pressures converge at second order from 20 on (10 under-resolves the
    # central boundary layer of width sqrt(2 R* h0) = 1 at h0 = 0.1)
    assert np.all(orders[1:] > 1.85), (errs, orders)
    assert errs[-1] < 5e-3


@pytest.mark.parametrize("h0", [0.5, 1.0])
def test_squeeze_force_second_order(h0):
    ex = squeeze_force(10., 10., h0, -1., 1., 0.1, 1., True)
    errs = [solve_pair(h0=h0, grid=n).fz / ex - 1.0 for n in GRIDS]
    orders = _order(errs)
    assert np.all(orders > 1.85), (errs, orders)
    assert abs(errs[1]) < 1e-3      # 20 x 20


def test_squeeze_force_small_gap():
    # at h0 = 0.1 discretisation and quadrature errors partly cancel, so the
    # force error is not monotone; it must still be O(dx^2)-small
    ex = squeeze_force(10., 10., 0.1, -1., 1., 0.1, 1., True)
    errs = [solve_pair(h0=0.1, grid=n).fz / ex - 1.0 for n in GRIDS]
    assert abs(errs[0]) < 0.1
    for n, e in zip(GRIDS[1:], errs[1:]):
        assert abs(e) < 2e-4 * (20.0 / n) ** 2 + 2e-5


@pytest.mark.parametrize("h0", [0.08, 0.0, -0.5])
def test_flattened_contact_against_closed_form(h0):
    ex = squeeze_force(10., 10., h0, -1., 1., 0.1, 1., True)
    e40 = solve_pair(h0=h0, grid=40).fz / ex - 1.0
    e80 = solve_pair(h0=h0, grid=80).fz / ex - 1.0
    assert abs(e80) < 5e-3 and abs(e40) < 1.5e-2


def test_thesis_scheme_behaviour():
    """The thesis scheme: a few % at 10x10, ~1 % at 20x20, and its stopping
    rule stops early on fine grids (documented defect, kept on purpose)."""
    ex = squeeze_force(10., 10., 1.0, -1., 1., 0.1, 1., True)
    e = {n: solve_pair(h0=1.0, grid=n, method="thesis").fz / ex - 1.0
         for n in (10, 20, 80)}
    assert 0.005 < abs(e[10]) < 0.06
    assert abs(e[20]) < 0.015
    assert e[80] < -0.08
    # with a tight stopping rule it converges to its own consistent limit
    tight = solve_pair(h0=1.0, grid=80, method="thesis", thesis_tol=1e-9,
                       max_iter=200000)
    assert abs(tight.fz / ex - 1.0) < 0.01


@pytest.mark.parametrize("scheme", ["direct", "thesis"])
def test_sliding_sphere_on_plane(scheme):
    """p = -(6/5) eta U x / h^2 with that pressure imposed on the rim and no
    cavitation (full Sommerfeld); the 1-D value -2 eta U x/h^2 is wrong."""
    U = 0.1                       # entrainment speed U = R1 * wy1
    errs = []
    for n in (20, 40, 80):
        p = default_params(cavitation=CAV_NONE, tol=1e-11, thesis_tol=1e-10,
                           max_iter=400000)
        p[P_RIM_CX] = -1.2 * U
        s = solve_pair(h0=0.5, w=0.0, wy1=U / 10.0, grid=n, method=scheme,
                       params=p)
        X, Y = np.meshgrid(s.x, s.x)
        h = 0.5 + (X ** 2 + Y ** 2) / 10.0
        inside = X ** 2 + Y ** 2 < 25.0 * (1 - 1e-12)
        ex = np.where(inside, -1.2 * U * X / h ** 2, 0.0)
        errs.append(np.abs(s.pressure - ex).max() / np.abs(ex).max())
        assert abs(s.fz) < 1e-6 * np.abs(ex).max()   # antisymmetric: no lift
        wrong = np.where(inside, -2.0 * U * X / h ** 2, 0.0)
        assert np.abs(s.pressure - wrong).max() / np.abs(ex).max() > 0.5
    assert np.all(_order(errs) > 1.8), errs
    assert errs[-1] < 3e-3


@pytest.mark.parametrize("method", ["direct", "thesis", "closed"])
def test_separation_gives_no_force(method):
    s = solve_pair(h0=0.4, w=+0.7, grid=20, method=method)
    assert s.fz == 0.0
    if method != "closed":
        assert s.pressure.max() <= 0.0 or method == "direct"
        if method == "direct":
            assert np.all(s.pressure == 0.0)   # projected: no suction at all


def test_full_sommerfeld_separation_is_mirror_image():
    a = solve_pair(h0=0.4, w=-0.7, grid=20, cavitation=CAV_NONE).fz
    b = solve_pair(h0=0.4, w=+0.7, grid=20, cavitation=CAV_NONE).fz
    assert a > 0 and b == pytest.approx(-a, rel=1e-6)


def test_rolling_lift():
    """V = 0, entrainment U: repulsive, even in U, degree-1 homogeneous,
    and the finite-disc values of the oracle notes (r0 = 5, U = 1)."""
    f = solve_pair(h0=0.5, w=0.0, wy1=0.1, grid=80).fz
    g = solve_pair(h0=0.5, w=0.0, wy1=-0.1, grid=80).fz
    k = solve_pair(h0=0.5, w=0.0, wy1=0.3, grid=80).fz
    assert f > 0.0 and g == pytest.approx(f, rel=1e-6)
    assert k == pytest.approx(3.0 * f, rel=1e-6)
    assert f == pytest.approx(32.35, rel=3e-3)               # projected
    post = solve_pair(h0=0.5, w=0.0, wy1=0.1, grid=80,
                      cavitation=CAV_POSTHOC).fz
    assert post == pytest.approx(27.29, rel=3e-3)            # post-hoc clip


def test_small_entrainment_does_not_change_positive_squeeze():
    # while p > 0 everywhere the problem is linear: F(V, U) = F(V, 0) + 0
    a = solve_pair(h0=0.3, w=-1.0, grid=40).fz
    b = solve_pair(h0=0.3, w=-1.0, wy1=0.2, grid=40).fz
    assert b == pytest.approx(a, rel=1e-6)


STATE = dict(h0=0.35, w=-0.013, ux=0.004, uy=-0.006, wx1=0.0011,
             wy1=-0.0023, wx2=0.0031, wy2=0.0017)


def _solve(r1, r2, st, n=40, method="direct"):
    return solve_pair(r1=r1, r2=r2, grid=n, method=method, **st)


@pytest.mark.parametrize("r1,r2", [(10.0, 10.0), (10.0, 15.0)])
def test_swapping_spheres(r1, r2):
    """Relabel 1 <-> 2: the frame turns by pi about x (x'=x, y'=-y, z'=-z);
    the relative velocity flips sign, angular velocities swap and rotate."""
    a = _solve(r1, r2, STATE)
    s = STATE
    swapped = dict(h0=s["h0"], w=s["w"], ux=-s["ux"], uy=s["uy"],
                   wx1=s["wx2"], wy1=-s["wy2"], wx2=s["wx1"], wy2=-s["wy1"])
    b = _solve(r2, r1, swapped)
    assert a.fz > 0 and b.fz == pytest.approx(a.fz, rel=1e-7)


def _rotate_state(st, ang):
    c, s = math.cos(ang), math.sin(ang)
    out = dict(st)
    for a, b in (("ux", "uy"), ("wx1", "wy1"), ("wx2", "wy2")):
        out[a] = c * st[a] - s * st[b]
        out[b] = s * st[a] + c * st[b]
    return out


def test_rotating_tangential_frame():
    a = _solve(10.0, 15.0, STATE)
    q = _solve(10.0, 15.0, _rotate_state(STATE, math.pi / 2))
    # the grid is invariant under quarter turns: equal to solver precision
    assert q.fz == pytest.approx(a.fz, rel=1e-6)
    assert q.fx == pytest.approx(-a.fy, rel=1e-5, abs=1e-9 * a.fz)
    assert q.fy == pytest.approx(a.fx, rel=1e-5, abs=1e-9 * a.fz)
    # 30 degrees: equal up to the discretisation
    a80 = _solve(10.0, 15.0, STATE, n=80)
    t80 = _solve(10.0, 15.0, _rotate_state(STATE, math.pi / 6), n=80)
    assert t80.fz == pytest.approx(a80.fz, rel=2e-3)


def test_linear_in_viscosity_and_homogeneous():
    a = _solve(10.0, 15.0, STATE)
    b = solve_pair(r1=10.0, r2=15.0, grid=40, eta=3.0, **STATE)
    assert b.fz == pytest.approx(3.0 * a.fz, rel=1e-6)
    # the tangential force carries the sliding (Couette) part of the pressure, which the
    # normal force of this squeeze-dominated state hardly sees
    assert a.fx != 0.0 and b.fx == pytest.approx(3.0 * a.fx, rel=1e-6)
    assert b.fy == pytest.approx(3.0 * a.fy, rel=1e-6)
    scaled = {k: (v * 2.0 if k != "h0" else v) for k, v in STATE.items()}
    c = _solve(10.0, 15.0, scaled)
    assert c.fz == pytest.approx(2.0 * a.fz, rel=1e-6)


@pytest.mark.parametrize("h0,tol", [(0.05, 0.03), (-0.4, 0.08)])
def test_thesis_scheme_on_a_flattened_film_against_closed_form(h0, tol):
    """Below HMIN the film is flat over the overlap: the thesis scheme, converged hard on a
    40 x 40 grid, against the closed form of the flat disc in series with the spherical
    annulus (its error here is a few per cent: coarser grids are worse, test above)."""
    ex = squeeze_force(10., 10., h0, -1., 1., 0.1, 1., True)
    got = solve_pair(h0=h0, grid=40, method="thesis", thesis_tol=1e-10, max_iter=200000)
    assert got.status == 0
    assert abs(got.fz / ex - 1.0) < tol


def test_thesis_scheme_is_linear_in_viscosity():
    """The thesis's non-conservative scheme too: three times the viscosity, three times the
    pressure and every force component (its sliding terms included).  Converged hard: its
    own stopping rule is an absolute change, which stops a stiffer problem at another point."""
    st = dict(h0=0.3, w=-0.01, ux=0.004, uy=-0.006, wx1=0.0011, wy1=-0.0023, wx2=0.0031,
              wy2=0.0017, thesis_tol=1e-10, max_iter=100000)
    a = solve_pair(r1=10.0, r2=15.0, grid=20, method="thesis", **st)
    b = solve_pair(r1=10.0, r2=15.0, grid=20, method="thesis", eta=3.0, **st)
    assert a.fz > 0.0 and abs(a.fx) > 1e-3 * a.fz
    for one, three in ((a.fz, b.fz), (a.fx, b.fx), (a.fy, b.fy)):
        assert three == pytest.approx(3.0 * one, rel=1e-7)


def test_thesis_kinematics_in_a_quarter_turned_frame():
    """With the thesis's surface kinematics (velocities that vary over the film with the
    spins) the direct solver must still be indifferent to how the tangential frame is
    turned: a quarter turn of every tangential velocity and spin turns the tangential force
    and leaves the normal force."""
    a = solve_pair(r1=10.0, r2=15.0, grid=40, kinematics=KIN_THESIS, **STATE)
    q = solve_pair(r1=10.0, r2=15.0, grid=40, kinematics=KIN_THESIS,
                   **_rotate_state(STATE, math.pi / 2))
    plain = _solve(10.0, 15.0, STATE)
    assert abs(a.fx - plain.fx) > 1e-3 * abs(plain.fx), "the kinematics made no difference"
    assert q.fz == pytest.approx(a.fz, rel=1e-6)
    assert q.fx == pytest.approx(-a.fy, rel=1e-5, abs=1e-9 * a.fz)
    assert q.fy == pytest.approx(a.fx, rel=1e-5, abs=1e-9 * a.fz)


def test_a_work_array_used_for_another_grid_gives_the_same_answer():
    """The solver keeps its grid geometry in the work array; a work array last used for a
    finer grid (as when the Reynolds grid is changed between cycles) must give what a fresh
    one gives."""
    st = dict(r1=10.0, r2=15.0, **STATE)
    fresh = [solve_pair(grid=n, **st) for n in (40, 20)]
    work = np.zeros(work_size(40))
    reused = [solve_pair(grid=n, work=work, **st) for n in (40, 20, 40)]
    for got, want in zip(reused, fresh + fresh[:1]):
        assert (got.fz, got.fx, got.fy) == pytest.approx((want.fz, want.fx, want.fy),
                                                         rel=1e-9)


def test_self_similar_scaling():
    """F(R, h0, V, w) = s F_10(h0/s, V, s w), s = R/10 (equal radii),
    checked with the direct solver at R = 15 and 6 in the spherical regime."""
    for R in (15.0, 6.0):
        s = R / 10.0
        for h0 in (0.2, 0.6):
            st = dict(w=-0.02, ux=0.003, wx1=0.001, wy1=-0.002, wx2=0.0005,
                      wy2=0.0015)
            big = solve_pair(r1=R, r2=R, h0=h0 * s, grid=40, **st).fz
            ref_st = {k: (v * s if k.startswith("w") and k != "w" else v)
                      for k, v in st.items()}
            ref = solve_pair(r1=10.0, r2=10.0, h0=h0, grid=40, **ref_st).fz
            assert big == pytest.approx(s * ref, rel=1e-6)


def test_warm_start_and_cap():
    params = default_params(warm=1)
    work = np.zeros(work_size(20))
    cold = pair_force(M_DIRECT, 10., 10., 0.3, -0.01, 0., 0., 0.0, 0.002,
                      0.0, -0.001, 1.0, 20, params, work)
    warm = pair_force(M_DIRECT, 10., 10., 0.3, -0.0101, 0., 0., 0.0, 0.002,
                      0.0, -0.001, 1.0, 20, params, work)
    again = pair_force(M_DIRECT, 10., 10., 0.3, -0.0101, 0., 0., 0.0, 0.002,
                       0.0, -0.001, 1.0, 20, default_params(),
                       np.zeros(work_size(20)))
    assert warm[3] < cold[3]
    assert warm[0] == pytest.approx(again[0], rel=1e-6)
    capped = pair_force(M_DIRECT, 10., 10., 0.3, -0.01, 0., 0., 0., 0., 0.,
                        0., 1.0, 20, default_params(max_iter=3),
                        np.zeros(work_size(20)))
    assert capped[3] == 3 and capped[5] & ST_CAP
    assert cold[5] == 0 and cold[4] <= 1e-8


def test_inactive_and_bad_input():
    r = pair_force(M_DIRECT, 10., 10., 1.2, -1., 0., 0., 0., 0., 0., 0., 1.,
                   20, default_params(), np.zeros(work_size(20)))
    assert r[0] == 0.0 and r[5] == ST_INACTIVE
    r = pair_force(M_DIRECT, 10., 10., 0.5, -1., 0., 0., 0., 0., 0., 0., 1.,
                   20, default_params(), np.zeros(10))
    assert r[0] == 0.0 and r[5] & 8
    r = pair_force(M_CLOSED, 10., 10., 0.5, -1., 0., 0., 0., 0., 0., 0., 1.,
                   20, default_params(), np.zeros(1))
    assert r[0] == pytest.approx(654.4985, rel=1e-6)


@pytest.mark.parametrize("n", [8, 20, 33])
@pytest.mark.parametrize("r1,r2,h0", [(10., 10., 0.5), (10., 15., 0.12), (15., 10., -0.4),
                                      (15., 15., 1.0)])
def test_shared_grid_geometry_gives_the_node_by_node_stencil(n, r1, r2, h0):
    """The engine's fast assembly (one grid geometry on the unit disc, scaled by r0) and the
    general one (arms and faces worked out per node) are two constructions of the same
    equations: every coefficient, right-hand side and quadrature result agrees to rounding."""
    from trubal.lubrication import reynolds as R
    from trubal.lubrication.closed_form import film_geometry
    from trubal.lubrication.constants import KIN_CONSISTENT
    rstar, r0, ac = film_geometry(r1, r2, h0, 0.1)
    ux, uy, wx1, wy1, wx2, wy2, w = 3e-3, -2e-3, 1e-3, -4e-3, 2e-3, 5e-4, -0.02
    general = np.zeros(work_size(n))
    R._assemble(M_DIRECT, n, r0, rstar, ac, h0, 0.1, r1, r2, w, ux, uy, wx1, wy1, wx2, wy2,
                1.7, KIN_CONSISTENT, np.zeros(4), general)
    usx, usy = R._usum(0.0, 0.0, KIN_CONSISTENT, r1, r2, ux, uy, wx1, wy1, wx2, wy2)
    scaled = np.zeros(work_size(n))
    R._assemble_scaled(n, r0, rstar, ac, h0, 0.1, usx, usy, w, 1.7, scaled)
    nn = (n + 1) ** 2
    a, b = general[4 + nn:4 + 7 * nn], scaled[4 + nn:4 + 7 * nn]
    assert np.count_nonzero(a) > 2 * nn
    np.testing.assert_allclose(b, a, rtol=1e-11, atol=1e-13 * np.abs(a).max())
    field = np.random.default_rng(n).normal(size=nn)
    general[4:4 + nn] = field
    scaled[4:4 + nn] = field
    np.testing.assert_allclose(R._integrate_scaled(scaled, n, r0, ac, True),
                               R._integrate(general, n, r0, ac, rstar, M_DIRECT, True, False),
                               rtol=1e-11, atol=1e-11 * r0 * r0)


def test_thesis_scheme_divergence_is_reported_not_nan():
    """On a coarse grid next to a flattened contact the thesis's non-conservative scheme can
    diverge (a negative coefficient): the solve is counted as not converged and the pair gets
    the closed-form squeeze force of its film, never a non-finite force."""
    from trubal.lubrication.constants import M_THESIS
    state = (10.0, 15.0, -0.0778, -0.0057, -4e-4, 9.2e-3, -3.7e-3, -2e-3, -1e-2, -1.6e-3)
    fz, fx, fy, it, res, st = pair_force(M_THESIS, *state, 1.0, 8, default_params(),
                                         np.zeros(work_size(8)))
    assert st & ST_CAP
    assert not math.isfinite(res)
    assert fz == pytest.approx(squeeze_force(10.0, 15.0, -0.0778, -0.0057, 1.0, 0.1, 1.0, True))
    assert math.isfinite(fx) and math.isfinite(fy)
