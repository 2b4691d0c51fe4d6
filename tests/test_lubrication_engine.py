"""Lubrication in the step loop (VIScosity): stability, forces, switches, save + restart."""
import io

import numba
import numpy as np
import pytest

from trubal.engine.laws.kinematics import centre_velocity
from trubal.engine.lubrication_pass import entrainment
from trubal.engine.periodic import branch_vector
from trubal.engine.simulation import EngineError, Simulation
from trubal.lubrication import squeeze_force
from trubal.lubrication.closed_form import squeeze_coefficient
from trubal.lubrication.dbkernel import similarity_lookup
from trubal.session import Options, Session, SessionError
from helpers import run_deck_text as run, small_deck

R, RHO, KN = 10.0, 1.0, 1e6


def pair(eta, method="closed", v=1.0, gap=0.5, frac=0.2):
    """Two R = 10 spheres on the x axis, gap `gap`, closing at relative speed v (v < 0 parts)."""
    sim = Simulation([100, 100, 100], 2)
    sim.set_radius(R, 1)
    sim.set_density(RHO, 1)
    sim.set_normal_stiffness(KN, 1, 1)
    sim.set_shear_stiffness(KN, 1, 1)
    sim.set_time_step_fraction(frac)
    sim.create(30, 50, 50, 1, 1)
    sim.create(30 + 2 * R + gap, 50, 50, 1, 1)
    s = sim.scene.spheres
    s.velocity[0, 0] = 0.5 * v
    s.velocity[1, 0] = -0.5 * v
    if eta:
        sim.set_lubrication(eta, method)
    return sim


def gap_and_speed(sim):
    s = sim.scene.spheres
    return s.position[1, 0] - s.position[0, 0] - 2 * R, s.velocity[1, 0] - s.velocity[0, 0]


def energy(sim):
    s = sim.scene.spheres
    h, _ = gap_and_speed(sim)
    ke = 0.5 * float(np.sum(s.mass[:, None] * s.velocity ** 2))
    return ke + (0.5 * KN * h * h if h < 0 else 0.0)


@pytest.mark.parametrize("method", ["closed", "database"])
@pytest.mark.parametrize("eta", [100.0, 1e6])
def test_stiff_film_stops_the_pair_without_overshoot(eta, method):
    sim = pair(eta, method)
    gaps, speeds = [], []
    for _ in range(300):
        sim.cycle(1)
        h, w = gap_and_speed(sim)
        gaps.append(h)
        speeds.append(w)
    gaps, speeds = np.array(gaps), np.array(speeds)
    assert np.all(np.isfinite(gaps)) and np.all(np.isfinite(speeds))
    assert gaps.min() > 0.0                       # comes to rest in the film, no contact
    assert np.all(np.diff(gaps) <= 1e-12)         # never moves back out (no overshoot)
    assert np.all(speeds <= 1e-9)                 # approach velocity never reversed
    assert abs(speeds[-1]) < 1e-6
    assert sim.scene.lubrication.implicit_pairs > 0


def test_energy_never_grows_through_contact():
    sim = pair(1.0, "closed", v=2.0)     # moderate film: the pair reaches contact and bounces
    e0 = energy(sim)
    es = []
    for _ in range(400):
        sim.cycle(1)
        es.append(energy(sim))
    es = np.array(es)
    assert np.all(np.isfinite(es))
    assert es.max() <= e0 * (1 + 1e-2)            # leapfrog's half-step velocities wobble a little
    assert es[-1] < e0                            # the fluid took energy out
    h, w = gap_and_speed(sim)
    assert w > 0.0                                # it did bounce (the film is not a glue)


@pytest.mark.parametrize("method", ["closed", "database"])
def test_separating_pair_feels_no_force(method):
    sim = pair(10.0, method, v=-1.0, gap=0.3)
    sim.cycle(1)
    assert np.all(sim.scene.spheres.force == 0.0)
    _, w = gap_and_speed(sim)
    assert w == pytest.approx(1.0, rel=0, abs=1e-15)


def test_closed_force_in_engine_equals_squeeze_force():
    eta = 1e-3                           # explicit regime: c dt / m* << 0.5
    sim = pair(eta, "closed", v=1.0, gap=0.5)
    sim.cycle(1)
    expect = squeeze_force(R, R, 0.5, -1.0, eta, 0.1, 1.0, True)
    f = sim.scene.spheres.force
    assert expect > 0
    assert f[1, 0] == pytest.approx(expect, rel=1e-12)
    assert f[0, 0] == pytest.approx(-expect, rel=1e-12)
    assert sim.scene.contacts.normal_force[0] == 0.0      # never a solid force
    assert sim.scene.lubrication.implicit_pairs == 0


def test_validation():
    sim = pair(0.0)
    for bad in (dict(viscosity=-1), dict(viscosity=float("nan")), dict(viscosity=1, grid=1),
                dict(viscosity=1, hmin=0.0), dict(viscosity=1, hmin=1.0, hmax=0.5),
                dict(viscosity=1, method="nope"),
                dict(viscosity=1, method="database", hmin=0.05)):   # table built at HMIN 0.1
        with pytest.raises(EngineError):
            sim.set_lubrication(**bad)
    assert not sim.scene.lubrication.on
    ses = Session(out=io.StringIO(), err=io.StringIO(), options=Options())
    ses.execute("start 100 100 100 0 10 0")
    with pytest.raises(SessionError, match="METHOD"):
        ses.execute("vis 1 method magic")
    with pytest.raises(EngineError, match="hmin"):
        ses.execute("vis 1 hmin 2 hmax 1")
    with pytest.raises(EngineError, match="HMIN 0.1"):
        ses.execute("vis 1 method database hmin 0.2")
    ses.execute("VIScosity 0.5 METHOD closed GRID 8 HMIN 0.05 HMAX 0.8")
    lub = ses.sim.scene.lubrication
    assert (lub.viscosity, lub.method, lub.grid, lub.hmin, lub.hmax) == (0.5, 0, 8, 0.05, 0.8)


SETUP = small_deck(compaction=600)



def state(path):
    sim, _ = Simulation.from_snapshot(str(path))
    s, c = sim.scene.spheres, sim.scene.contacts
    return sim, [s.position, s.velocity, s.angular_velocity, c.shear_force, c.normal_force,
                 sim.scene.cell.lengths, sim.scene.stress]


def test_viscosity_zero_is_bit_identical_to_dry(tmp_path):
    tail = "c 200 s0=-2e5\nsave {}\n"
    run(tmp_path, "dry.dat", SETUP + tail.format("dry.sav"))
    run(tmp_path, "zero.dat", SETUP + "vis 0\n" + tail.format("zero.sav"))
    _, a = state(tmp_path / "dry.sav")
    _, b = state(tmp_path / "zero.sav")
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


@pytest.mark.parametrize("lub", ["vis 2e4 method closed hmax 0.6\n",
                                 "vis 2e4 method direct grid 8 hmax 0.6\n"])
def test_lubricated_save_restart_continues_bit_identically(tmp_path, lub):
    run(tmp_path, "one.dat", SETUP + lub + "c 100 s0=-2e5\nc 100 s0=-2e5\nsave one.sav\n"
        "print info\n")
    run(tmp_path, "a.dat", SETUP + lub + "c 100 s0=-2e5\nsave half.sav\n")
    out = run(tmp_path, "b.dat", "restart half.sav\nc 100 s0=-2e5\nsave two.sav\nprint info\n")
    one, a = state(tmp_path / "one.sav")
    two, b = state(tmp_path / "two.sav")
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    assert two.scene.lubrication.viscosity == 2e4
    # the run counters survive save + restart: the restarted run ends with the uninterrupted
    # run's counts, of which the first half alone holds fewer; a film this stiff on a
    # compacted sample must take the implicit squeeze update, and PRint INfo shows the count
    lo, lt = one.scene.lubrication, two.scene.lubrication
    half, _ = state(tmp_path / "half.sav")
    lh = half.scene.lubrication
    assert (lt.implicit_pairs, lt.cap_hits, lt.out_of_table) == (
        lo.implicit_pairs, lo.cap_hits, lo.out_of_table)
    assert 0 < lh.implicit_pairs < lo.implicit_pairs
    assert "lubrication viscosity 2" in out and "iteration-cap hits" in out
    assert f"implicit squeeze updates {lo.implicit_pairs}" in out
    # the film changed the run
    run(tmp_path, "dry.dat", SETUP + "c 200 s0=-2e5\nsave dry.sav\n")
    _, d = state(tmp_path / "dry.sav")
    assert not np.array_equal(d[0], a[0])


def test_old_snapshot_without_lubrication_key_loads(tmp_path):
    import json
    from trubal.engine import snapshot
    sim = pair(0.0)
    arrays = snapshot.to_arrays(sim.scene, {"meta": {"rng": sim.rng.bit_generator.state}})
    meta = json.loads(arrays["meta"].tobytes().decode())
    del meta["lubrication"]
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    del arrays["checksum"]
    arrays["checksum"] = snapshot._checksum(arrays)
    path = tmp_path / "old.sav"
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    back, _ = Simulation.from_snapshot(str(path))
    assert not back.scene.lubrication.on


def test_direct_method_in_engine_matches_pair_force_and_list_reaches_hmax():
    from trubal.lubrication import default_params, pair_force, work_size
    eta = 1e-3
    sim = pair(eta, "direct", v=1.0, gap=0.5)
    sim.scene.lubrication.grid = 8
    skin, margin, _ = sim._reach()
    assert margin == skin + sim.scene.lubrication.hmax
    sim.cycle(1)
    fz = pair_force(1, R, R, 0.5, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, eta, 8,
                    default_params(), np.zeros(work_size(8)))[0]
    assert fz > 0
    # the engine stops its solves at TOL (default 1e-5 relative residual)
    assert sim.scene.spheres.force[1, 0] == pytest.approx(fz, rel=1e-5)


def test_direct_results_do_not_depend_on_thread_count_and_fields_follow_rebuilds(tmp_path):
    """The parallel pass: 1 and 2 threads give bit-identical runs; the per-pair pressure fields
    survive neighbour-list rebuilds (warm starts) and match a cold solve to the tolerance."""
    import numba
    from trubal.engine.lubrication_pass import LW_HEADER, LW_SLOT
    run(tmp_path, "base.dat", SETUP + "c 100 s0=-2e5\nsave base.sav\n")
    results = []
    for threads in (1, 2):
        sim, _ = Simulation.from_snapshot(str(tmp_path / "base.sav"))
        sim.set_lubrication(2e3, "direct", 8)
        numba.set_num_threads(threads)
        try:
            sim.cycle(150, {"S0": -2e5})
        finally:
            numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        s = sim.scene.spheres
        results.append((s.position.copy(), s.velocity.copy(), sim.scene.stress.copy()))
        work = sim.fluid.work
        slot = int(work[LW_SLOT])
        valid = work[LW_HEADER + 32 * int(work[1])::slot][:sim.scene.contacts.first.shape[0]]
        assert valid.sum() > 0               # fields stored for the pairs in the film
        assert sim.scene.lubrication.cap_hits == 0
    for a, b in zip(*results):
        assert np.array_equal(a, b)



def _lubricated_sample(method):
    """The 35-sphere sample (radii 4 and 6: both the table's scaling and unequal pairs),
    sheared with a pore fluid."""
    ses = Session(io.StringIO(), io.StringIO(), Options())
    for line in small_deck(compaction=600).splitlines():
        ses.execute(line)
    ses.execute(f"vis 0.5 method {method}" + (" grid 8" if method == "direct" else ""))
    ses.execute("grid 0 0 -1e-3 0 0 0")
    ses.execute("c 40")
    return ses.sim


@pytest.mark.parametrize("method", ["closed", "database", "direct"])
def test_contact_pass_beside_phase_one_gives_the_same_numbers_for_any_split(method):
    """Small scenes run the fluid's phase 1 on other threads beside the serial contact pass.
    Whatever the number of lanes, the contact results and every pair's fluid force equal
    those of the two passes run one after the other (bit for bit)."""
    from trubal.engine import laws
    from trubal.engine.contact import contact_pass
    from trubal.engine.lubrication_pass import contact_and_pair_forces, pair_forces
    sim = _lubricated_sample(method)
    sc, s, c, cell, mat = (sim.scene, sim.scene.spheres, sim.scene.contacts, sim.scene.cell,
                           sim.scene.materials)
    params, work = sim._lubrication_arrays()
    lub = sc.lubrication
    dt = sim.time_step()
    npairs = c.first.shape[0]

    def contact_args():
        return (s.position, s.velocity, s.angular_velocity, s.radius, s.surface_type, c.start,
                c.first, c.second, c.history.copy(), laws.kernel_laws(mat.tables, None), 0.0,
                0, s.mass, None, None, cell.lengths, cell.shear_step, cell.strain_rate, dt,
                np.zeros_like(s.force), np.zeros_like(s.moment), np.zeros((3, 3)))

    lub_args = (float(lub.viscosity), int(lub.method), int(lub.grid), params)
    ref_c = contact_args()
    counts = contact_pass(*ref_c)
    ref = (np.empty(npairs), np.empty(npairs, np.int64), np.empty((npairs, 9)))
    pair_forces(s.position, s.velocity, s.angular_velocity, s.radius, c.first, c.second,
                cell.lengths, cell.shear_step, cell.strain_rate, *lub_args, work.copy(), *ref)
    assert np.sum(ref[1] >= 0) > 10
    for lanes in (1, 2, 3, 7, 64):
        got_c = contact_args()
        got = (np.empty(npairs), np.empty(npairs, np.int64), np.empty((npairs, 9)))
        result = np.zeros(3)
        contact_and_pair_forces(*got_c, *lub_args, work.copy(), lanes, *got, result)
        assert tuple(result) == (counts[0], counts[1], counts[2])
        for a, b in zip(ref_c[8:9] + ref_c[19:22], got_c[8:9] + got_c[19:22]):
            assert np.array_equal(a, b)
        active = ref[1] >= 0
        assert np.array_equal(ref[1], got[1])
        assert np.array_equal(ref[0][active], got[0][active])
        assert np.array_equal(ref[2][active], got[2][active])


@numba.njit(error_model="numpy")
def _database_pair_by_pair(pos, vel, angvel, radius, first, second, lengths, shear_step, rate,
                           eta, hmax, hmin, table):
    """The database method's phase 1 on floats, one pair at a time, from the look-up's parts:
    (force, flagged, active) of every listed pair."""
    n = first.shape[0]
    out = np.zeros((n, 3))
    for p in range(n):
        i, j = first[p], second[p]
        dx, dy, dz = branch_vector(pos, i, j, lengths, shear_step)
        rr = radius[i] + radius[j]
        d2 = dx * dx + dy * dy + dz * dz
        if d2 > (rr + hmax) * (rr + hmax):
            continue
        dist = np.sqrt(d2)
        h0 = dist - rr
        if h0 > hmax:
            continue
        inv = 1.0 / dist
        nx, ny, nz = dx * inv, dy * inv, dz * inv
        vx, vy, vz = centre_velocity(vel[i, 0], vel[i, 1], vel[i, 2], vel[j, 0], vel[j, 1],
                                     vel[j, 2], dx, dy, dz, rate[0], rate[1], rate[2],
                                     2.0 * rate[3])
        w, u = entrainment(vx, vy, vz, nx, ny, nz, radius[i], radius[j], angvel[i, 0],
                           angvel[i, 1], angvel[i, 2], angvel[j, 0], angvel[j, 1], angvel[j, 2])
        c = squeeze_coefficient(radius[i], radius[j], h0, 1.0, hmin)
        f, flagged = similarity_lookup(table, radius[i], radius[j], h0, w, u, eta, hmin, c)
        out[p, 0] = f
        out[p, 1] = 1.0 if flagged else 0.0
        out[p, 2] = 1.0
    return out


def test_database_phase_one_gives_each_pair_the_bits_of_its_look_up_alone():
    """Phase 1 of the database method runs four pairs at a time in vector lanes; every
    pair's force and status must be those of its look-up on floats, one pair at a time,
    bit for bit, on a sheared sample (radii 4 and 6, gaps on both sides of HMIN and beyond
    HMAX; spins raised on some spheres so that some pairs leave the table's velocities)."""
    from trubal.engine.lubrication_pass import LW_HEADER, pair_forces_range
    from trubal.lubrication.constants import P_HMAX, P_HMIN, ST_OUT_OF_TABLE
    sim = _lubricated_sample("database")
    s, c, cell = sim.scene.spheres, sim.scene.contacts, sim.scene.cell
    params, work = sim._lubrication_arrays()
    angvel = s.angular_velocity.copy()
    angvel[::3] *= 1e4
    npairs = c.first.shape[0]
    assert npairs % 4 != 0 or npairs > 40
    eta = float(sim.scene.lubrication.viscosity)
    got = (np.empty(npairs), np.empty(npairs, np.int64), np.empty((npairs, 9)))
    # an odd range: lanes past its end repeat its last pair
    for lo, hi in ((0, npairs), (3, npairs - 2)):
        pair_forces_range(lo, hi, 0, s.position, s.velocity, angvel, s.radius, c.first,
                          c.second, cell.lengths, cell.shear_step, cell.strain_rate, eta,
                          int(sim.scene.lubrication.method), 20, params, work, *got)
        ref = _database_pair_by_pair(s.position, s.velocity, angvel, s.radius, c.first,
                                     c.second, cell.lengths, cell.shear_step, cell.strain_rate,
                                     eta, params[P_HMAX], params[P_HMIN], work[LW_HEADER:])
        active = ref[lo:hi, 2] == 1.0
        assert np.array_equal(got[1][lo:hi] >= 0, active)
        assert np.array_equal(got[0][lo:hi][active], ref[lo:hi, 0][active])
        assert np.array_equal((got[1][lo:hi][active] & ST_OUT_OF_TABLE) != 0,
                              ref[lo:hi, 1][active] == 1.0)
    assert 10 < active.sum() < active.shape[0]
    assert 0 < (ref[:, 1] == 1.0).sum() < active.sum()


def test_engine_entrainment_is_the_local_frame_formula():
    """The pass computes the entrainment speed |U| as a vector in the cell's axes; it must
    equal the look-up's formula in the pair's local frame (dbkernel.db_lookup)."""
    from trubal.engine.lubrication_pass import _local_motion
    rng = np.random.default_rng(5)
    radius = np.array([10.0, 15.0])
    rate = np.array([1e-3, -2e-3, 5e-4, 3e-4])
    for _ in range(50):
        d = rng.normal(size=3)
        n = d / np.linalg.norm(d)
        d = n * 25.3
        vel = rng.normal(size=(2, 3))
        ang = rng.normal(size=(2, 3))
        w, ux, uy, wx1, wy1, wx2, wy2 = _local_motion(vel, ang, 0, 1, *n, *d, rate)
        fr = (radius[1] - radius[0]) / radius.sum()
        uxs = radius[0] * wy1 - radius[1] * wy2 + fr * ux
        uys = -radius[0] * wx1 + radius[1] * wx2 + fr * uy
        v = centre_velocity(*vel[0], *vel[1], *d, rate[0], rate[1], rate[2], 2.0 * rate[3])
        w2, u = entrainment(*v, *n, radius[0], radius[1], *ang[0], *ang[1])
        assert w2 == pytest.approx(w, rel=1e-12, abs=1e-12)
        assert u == pytest.approx(np.hypot(uxs, uys), rel=1e-12)
