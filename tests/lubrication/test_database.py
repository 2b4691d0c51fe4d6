"""Database method: exact at nodes, bounded between nodes, scaling, cache."""
import numba as nb
import numpy as np
import pytest

from trubal.engine.lanes import WIDTH, from_tuple, lane, lanes_from, take
from trubal.lubrication import (M_DATABASE, ST_OUT_OF_TABLE, default_params,
                                pair_force, solve_pair)
from trubal.lubrication import database as dbm
from trubal.lubrication.closed_form import squeeze_coefficient
from trubal.lubrication.dbkernel import similarity_lookup


def test_table_shape_and_no_capped_solves(lub_db):
    # default: the thesis's spacing in h0, extended to the whole active range (HMAX 1.0)
    assert lub_db.values.shape == (17, 16, 11, 11)
    assert lub_db.values.size == 32912
    assert lub_db.spec.h_range == (-1.0, 1.0)
    assert dbm.THESIS_SPEC.size == 21296 and dbm.THESIS_SPEC.h_range == (-1.0, 0.25)
    assert lub_db.n_capped == 0
    assert np.all(lub_db.values >= 0.0)


def test_exact_at_nodes(lub_db):
    # the look-up turns the pair's frame about the line of centres so that its entrainment
    # velocity lies along one table axis: states on that axis hit the nodes exactly
    hs, ws, txs, _ = lub_db.axes()
    rng = np.random.default_rng(7)
    for _ in range(25):
        i, j, k = (rng.integers(len(a)) for a in (hs, ws, txs))
        direct = solve_pair(h0=hs[i], w=ws[j], wx2=txs[k], grid=20).fz
        got, st = lub_db.lookup(10.0, 10.0, hs[i], ws[j], wx2=txs[k])
        assert st == 0
        assert got == pytest.approx(direct, rel=1e-9, abs=1e-9)


def test_lookup_does_not_depend_on_the_frame_about_the_line_of_centres(lub_db):
    """The film is axisymmetric: the force depends on the entrainment speed, not on its
    direction.  The look-up gives the same number for any turn of the frame (to rounding),
    and the direct solver agrees with it to its Cartesian grid's orientation error (up to
    4.5 % at 20 x 20 for the lift of a rolling pair, nothing for pure squeeze)."""
    hs, ws, txs, _ = lub_db.axes()
    rng = np.random.default_rng(8)
    for _ in range(12):
        i, j, k = rng.integers(len(hs)), rng.integers(len(ws)), rng.integers(1, len(txs))
        on_axis, _ = lub_db.lookup(10.0, 10.0, hs[i], ws[j], wx2=txs[k])
        for angle in rng.uniform(0.0, 2.0 * np.pi, 3):
            wx, wy = txs[k] * np.cos(angle), txs[k] * np.sin(angle)
            turned, st = lub_db.lookup(10.0, 10.0, hs[i], ws[j], wx2=wx, wy2=wy)
            assert st == 0
            assert turned == pytest.approx(on_axis, rel=1e-12, abs=1e-12)
            direct = solve_pair(h0=hs[i], w=ws[j], wx2=wx, wy2=wy, grid=20).fz
            # (the 20 x 20 solve of a turned lift state differs by up to 4.5 %)
            assert turned == pytest.approx(direct, rel=6e-2, abs=1e-2)
        # a sliding centre (unequal radii) turns the same way
        a, _ = lub_db.lookup(10.0, 15.0, hs[i], ws[j], ux=0.1, wx2=txs[k])
        c, s = np.cos(1.0), np.sin(1.0)
        b, _ = lub_db.lookup(10.0, 15.0, hs[i], ws[j], ux=0.1 * c, uy=0.1 * s,
                             wx2=txs[k] * c, wy2=txs[k] * s)
        assert b == pytest.approx(a, rel=1e-12, abs=1e-12)


def test_exact_along_w_for_pure_squeeze(lub_db):
    # F is linear in w for approach without rotation: interpolation is exact
    hs, ws, _, _ = lub_db.axes()
    w = 0.5 * (ws[2] + ws[3])
    got, _ = lub_db.lookup(10.0, 10.0, hs[9], w)
    assert got == pytest.approx(solve_pair(h0=hs[9], w=w, grid=20).fz,
                                rel=1e-7)


def test_between_nodes_error_distribution(lub_db):
    """Random in-range states: stated bounds on the relative error of the
    thesis interpolation (eq. 4.27) vs the direct solver (see accuracy.md)."""
    rng = np.random.default_rng(11)
    n = 600
    h = rng.uniform(-1.0, 1.0, n)
    w = rng.uniform(-0.05, 0.03, n)
    tx = rng.uniform(0.0, 0.02, n)
    ty = rng.uniform(0.0, 0.02, n)
    ref = np.array([solve_pair(h0=h[i], w=w[i], wx2=tx[i], wy2=ty[i],
                               grid=20).fz for i in range(n)])
    got = np.array([lub_db.lookup(10.0, 10.0, h[i], w[i], wx2=tx[i],
                                  wy2=ty[i])[0] for i in range(n)])
    big = ref > 0.05 * ref.max()
    rel = np.abs(got[big] - ref[big]) / ref[big]
    assert np.median(rel) < 0.06
    assert np.percentile(rel, 90) < 0.25
    # everywhere: the absolute error is a small fraction of the table scale
    assert np.abs(got - ref).max() < 0.05 * ref.max()


def test_beyond_the_table(lub_db):
    from trubal.lubrication import squeeze_force
    # a gap above the table (HMAX raised beyond it): closed-form squeeze, flagged
    f, st = lub_db.lookup(10.0, 10.0, 1.2, -0.01, hmax=1.5)
    assert st & ST_OUT_OF_TABLE
    assert f == pytest.approx(squeeze_force(10., 10., 1.2, -0.01, 1., 0.1, 1.5, True))
    # in the default table up to HMAX = 1.0 (the thesis's stopped at 0.25)
    f, st = lub_db.lookup(10.0, 10.0, 0.6, -0.01)
    assert st == 0 and f > 0
    # velocities beyond the table: exact by homogeneity (F(l v) = l F(v)), not flagged
    # (at a node of the table, where the look-up is exact)
    f4, st = lub_db.lookup(10.0, 10.0, 0.25, -0.2, wx2=0.04)
    f1, _ = lub_db.lookup(10.0, 10.0, 0.25, -0.05, wx2=0.01)
    assert st == 0 and f4 == pytest.approx(4.0 * f1, rel=1e-12)
    direct = solve_pair(h0=0.25, w=-0.2, wx2=0.04, grid=20).fz
    assert f4 == pytest.approx(direct, rel=1e-6)
    r = pair_force(M_DATABASE, 10., 10., 0.2, -0.01, 0., 0., 0., 0., 0., 0.,
                   1., 20, default_params(), lub_db.packed())
    assert r[5] == 0 and r[0] > 0


def test_thesis_table_out_of_range_gap_is_flagged():
    spec = dbm.DatabaseSpec(h_range=(-1.0, 0.25), nh=3, nw=3, ntx=2, nty=2, grid=8)
    db = dbm.build(spec)
    f, st = db.lookup(10.0, 10.0, 0.6, -0.01)
    assert st & ST_OUT_OF_TABLE and f > 0


def test_similarity_scaling_is_exact_for_equal_radii(lub_db):
    # R = 15 equal: table at (h0/s, w, s*theta) times s, compared with the
    # direct solver at R = 15 at a state that maps onto table nodes
    hs, ws, txs, tys = lub_db.axes()
    s = 1.5
    h_ref, w_ref, t_ref = hs[10], ws[3], txs[4]      # h = 0.25
    direct = solve_pair(r1=15.0, r2=15.0, h0=h_ref * s, w=w_ref,
                        wx2=t_ref / s, grid=20).fz
    got, st = lub_db.lookup(15.0, 15.0, h_ref * s, w_ref, wx2=t_ref / s)
    assert got == pytest.approx(direct, rel=1e-6)
    thesis, _ = lub_db.lookup(15.0, 15.0, h_ref * s, w_ref, wx2=t_ref / s,
                              radius_scaling="thesis")
    assert abs(thesis / direct - 1.0) > 0.05     # eq. 4.28 is only a fit


def test_viscosity_linear(lub_db):
    a, _ = lub_db.lookup(10., 10., 0.1, -0.02, wx2=0.01)
    b, _ = lub_db.lookup(10., 10., 0.1, -0.02, wx2=0.01, eta=4.0)
    assert b == pytest.approx(4.0 * a)


def test_cache_roundtrip_and_checksum(tmp_path):
    spec = dbm.DatabaseSpec(nh=3, nw=3, ntx=2, nty=2, grid=10)
    db = dbm.build(spec)
    path = str(tmp_path / "t.npz")
    dbm.save(db, path)
    back = dbm.load(path, spec)
    assert back is not None and np.array_equal(back.values, db.values)
    assert dbm.load(path, dbm.DatabaseSpec()) is None      # other spec
    with np.load(path, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    data["values"] = data["values"] * 1.01
    np.savez(path, **data)
    assert dbm.load(path, spec) is None                    # bad checksum


def test_interpolation_is_the_thesis_first_order_rule(lub_db):
    """Eq. 4.27, written out here in numpy: the value at the nearest node plus, along each
    axis, the slope towards the other end of the interval times the distance from the node."""
    from trubal.lubrication.dbkernel import table_interp
    axes = lub_db.axes()
    values = lub_db.values
    rng = np.random.default_rng(3)
    for _ in range(200):
        state = [rng.uniform(a[0], a[-1]) for a in axes]
        near, other = [], []
        for v, a in zip(state, axes):
            k = int(np.argmin(np.abs(a - v)))
            m = k + 1 if (v >= a[k] and k + 1 < len(a)) or k == 0 else k - 1
            near.append(k)
            other.append(m)
        f1 = values[tuple(near)]
        expect = f1
        for ax, (v, a) in enumerate(zip(state, axes)):
            idx = list(near)
            idx[ax] = other[ax]
            expect += (values[tuple(idx)] - f1) * (v - a[near[ax]]) / (a[other[ax]] - a[near[ax]])
        got, clamped = table_interp(lub_db.packed(), *state)
        assert not clamped
        assert got == pytest.approx(expect, rel=1e-12, abs=1e-12 * np.abs(values).max())


def test_thesis_scaling_beyond_its_table_is_the_closed_form_squeeze():
    """The thesis's table stops at h0 = 0.25; with its radius scaling, a wider gap gets the
    closed-form squeeze force (eq. 4.28's factor does not apply there) at the pair's
    viscosity, flagged."""
    from trubal.lubrication import squeeze_force
    spec = dbm.DatabaseSpec(h_range=(-1.0, 0.25), nh=3, nw=3, ntx=2, nty=2, grid=8)
    db = dbm.build(spec)
    eta, w = 3.0, -0.02
    f, st = db.lookup(10.0, 10.0, 0.6, w, eta=eta, radius_scaling="thesis")
    assert st & ST_OUT_OF_TABLE
    assert f == pytest.approx(squeeze_force(10., 10., 0.6, w, eta, 0.1, 1.0, True), rel=1e-12)


@pytest.mark.parametrize("r1,r2", [(8.0, 12.0), (6.0, 6.0), (15.0, 25.0)])
def test_similarity_scaling_follows_the_closed_form_coefficients(lub_db, r1, r2):
    """Another pair of spherical films is the table's pair at the mapped gap, times the ratio
    of the two pairs' closed-form squeeze coefficients (the similarity rule, checked against
    the closed form rather than the look-up's own shortcut for that ratio)."""
    from trubal.lubrication.closed_form import squeeze_coefficient
    hmin, rref = lub_db.spec.hmin, lub_db.spec.radius
    for h0, w, spin in ((0.3, -0.02, 0.0), (0.6, -0.01, 0.005)):
        hq = h0 * 0.5 * rref * (r1 + r2) / (r1 * r2)      # the gap scaled to R*_ref
        # the reference pair at hq with the same entrainment speed |U| = R2 wx2
        ref, st_ref = lub_db.lookup(rref, rref, hq, w, wx2=spin * r2 / rref)
        got, st = lub_db.lookup(r1, r2, h0, w, wx2=spin)
        ratio = (squeeze_coefficient(r1, r2, h0, 1.0, hmin)
                 / squeeze_coefficient(rref, rref, hq, 1.0, hmin))
        assert st == st_ref == 0
        assert got == pytest.approx(ref * ratio, rel=1e-9)


def test_a_table_without_separating_velocities_gives_a_separating_pair_no_force():
    """A table built for approach only (w up to 0) cannot scale a separating pair into its
    range; the pair is clamped to the w = 0 nodes, where a film with no spin carries no
    pressure at all, and flagged."""
    spec = dbm.DatabaseSpec(h_range=(-0.5, 0.5), nh=3, w_range=(-0.05, 0.0), nw=3,
                            ntx=2, nty=2, grid=8)
    db = dbm.build(spec)
    f, st = db.lookup(10.0, 10.0, 0.2, 0.01)
    assert st & ST_OUT_OF_TABLE
    assert f == 0.0
    f, st = db.lookup(10.0, 10.0, 0.2, -0.01)      # and an approaching one still works
    assert st == 0 and f > 0.0


@pytest.mark.parametrize("r", [10.0, 15.0, 7.0])
def test_thesis_radius_scaling_is_its_eq_4_28_factor(lub_db, r):
    """The thesis's scaling looks the state up as it is and multiplies by eq. 4.28's
    2.60041 (R1 + R2)/20 - 1.60041: exactly 1 for its own pair of radius 10."""
    h0, w = 0.3, -0.02
    ref, _ = lub_db.lookup(10.0, 10.0, h0, w, radius_scaling="thesis")
    got, st = lub_db.lookup(r, r, h0, w, radius_scaling="thesis")
    assert st == 0
    assert got == pytest.approx((2.60041 * 2.0 * r / 20.0 - 1.60041) * ref, rel=1e-12)
    assert ref == pytest.approx(lub_db.lookup(10.0, 10.0, h0, w)[0], rel=1e-12)


def test_thesis_scaling_beyond_the_tables_rotation_range_is_homogeneous(lub_db):
    """The thesis's look-up takes the relative rotation rates about both frame axes as they
    are: a rate beyond the table's range is scaled into it exactly (F(l v) = l F(v)), about
    either axis, and not flagged."""
    h0 = 0.25
    for axis in ("wx2", "wy2"):
        fast, st = lub_db.lookup(10.0, 10.0, h0, -0.05, radius_scaling="thesis",
                                 **{axis: 0.04})
        slow, _ = lub_db.lookup(10.0, 10.0, h0, -0.025, radius_scaling="thesis",
                                **{axis: 0.02})
        assert st == 0, axis
        assert fast == pytest.approx(2.0 * slow, rel=1e-12), axis


# ----- the look-up four pairs at a time (engine/lanes.py) --------------------------------

@nb.njit(error_model="numpy")
def _lookups_in_lanes(t, r1, r2, h0, w, u, eta, hmin):
    n = r1.shape[0]
    fz = np.empty(n)
    flagged = np.empty(n, np.bool_)
    for p in range(0, n, WIDTH):
        idx = lanes_from(p)
        a, b = from_tuple(take(r1, idx)), from_tuple(take(r2, idx))
        h = from_tuple(take(h0, idx))
        c = squeeze_coefficient(a, b, h, 1.0, hmin)
        f, fl = similarity_lookup(t, a, b, h, from_tuple(take(w, idx)),
                                  from_tuple(take(u, idx)), eta, hmin, c)
        for k in range(WIDTH):
            fz[p + k] = lane(f, k)
            flagged[p + k] = lane(fl, k)
    return fz, flagged


@nb.njit(error_model="numpy")
def _lookups_alone(t, r1, r2, h0, w, u, eta, hmin):
    n = r1.shape[0]
    fz = np.empty(n)
    flagged = np.empty(n, np.bool_)
    for p in range(n):
        c = squeeze_coefficient(r1[p], r2[p], h0[p], 1.0, hmin)
        fz[p], flagged[p] = similarity_lookup(t, r1[p], r2[p], h0[p], w[p], u[p], eta, hmin, c)
    return fz, flagged


def test_four_look_ups_at_once_give_each_the_bits_it_gets_alone(lub_db):
    """The engine looks up four pairs at a time in vector lanes, every case computed and the
    one that applies picked; each lane must hold the bits of the same look-up on floats.  The
    states cover what picks a case: the table's own radius and others, spherical and
    flattened films, gaps beyond both ends of the table, velocities inside the table and
    beyond it in some lanes only (scaled by homogeneity), a separating pair, NaNs."""
    t = lub_db.packed()
    rng = np.random.default_rng(11)
    n = 4000
    r1 = rng.choice([10.0, 15.0, 4.0, 6.5], n)
    r2 = rng.choice([10.0, 15.0, 4.0], n)
    h0 = rng.uniform(-2.5, 1.3, n)
    h0[rng.random(n) < 0.05] = 0.1          # hmin itself
    h0[rng.random(n) < 0.02] = 0.0
    w = rng.normal(0.0, 0.03, n) * np.where(rng.random(n) < 0.2, 20.0, 1.0)
    u = np.abs(rng.normal(0.0, 0.2, n)) * np.where(rng.random(n) < 0.2, 20.0, 1.0)
    for a in (h0, w, u):
        a[rng.random(n) < 0.01] = np.nan
    got = _lookups_in_lanes(t, r1, r2, h0, w, u, 0.7, 0.1)
    ref = _lookups_alone(t, r1, r2, h0, w, u, 0.7, 0.1)
    assert np.array_equal(got[0], ref[0], equal_nan=True)
    assert np.array_equal(got[1], ref[1])
    # the states do reach every case
    hq = h0 * 0.5 * 10.0 * (r1 + r2) / (r1 * r2)
    assert (hq < t[5]).sum() > 100 and (hq > t[6]).sum() > 100 and got[1].sum() < n
    assert ((w < t[7]) | (w > t[8])).sum() > 100
    assert np.sum(np.isfinite(ref[0]) & (ref[0] > 0)) > n // 4


def test_a_state_that_is_not_a_number_reads_inside_the_table(lub_db):
    """A NaN gap or velocity is clamped to the table's first node along its axis (and
    flagged), so the look-up never reads outside the table, whatever the state: it gets a
    value of the table (the step loop stops on the NaN velocity itself)."""
    from trubal.lubrication.dbkernel import table_interp
    t = lub_db.packed()
    for state in ((np.nan, 0.0, 0.0, 0.0), (0.3, np.nan, 0.0, 0.0), (0.3, 0.0, np.nan, 0.0)):
        f, clamped = table_interp(t, *state)
        assert clamped and np.isfinite(f)
    f, clamped = table_interp(t, 0.3, 0.0, 0.0, 0.0)
    assert not clamped and np.isfinite(f)
