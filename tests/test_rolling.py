"""Rolling resistance (ROLling): the rolling spring and its cap against closed forms, its
objectivity, and that it changes nothing when off."""
import copy
import io

import numpy as np
import pytest

from trubal.engine.laws.rolling import rolling_moment
from trubal.engine.simulation import Simulation
from trubal.session import Options, Session, SessionError

from helpers import material, random_assembly

KN = 1e6
R = 1.0
OVERLAP = 0.1
RSTAR = R * R / (R + R)
FN = KN * OVERLAP


def k_rolling(mu_r, kn=KN, rstar=RSTAR):
    return 2.25 * kn * mu_r ** 2 * rstar ** 2


def held_pair(mu_r, axis=0):
    """Two equal spheres overlapping by OVERLAP along ``axis``, every velocity held, no
    friction (so no shear force and no moment but the rolling one)."""
    sim = Simulation([100.0, 100.0, 100.0], 2, 0)
    material(sim, KN, KN, 0.0, R)
    sim.set_pair_parameter("rolling_friction", mu_r, 1, 1)
    a = np.full(3, 50.0)
    b = a.copy()
    a[axis] -= R - OVERLAP / 2
    b[axis] += R - OVERLAP / 2
    sim.create(*a, 1, 1)
    sim.create(*b, 1, 1)
    sim.set_fixity([1] * 6)
    return sim


def test_rolling_spring_loads_at_kr_then_stays_at_the_cap():
    mu_r = 0.1
    sim = held_pair(mu_r)
    w = 1e-3
    sim.scene.spheres.angular_velocity[1] = [0.0, w, 0.0]
    dt = sim.time_step()
    cap = mu_r * RSTAR * FN
    kr = k_rolling(mu_r)
    steps_to_cap = cap / (kr * w * dt)
    n = int(steps_to_cap / 3)
    sim.cycle(n)
    m = sim.scene.spheres.moment
    # below the cap: the spring's moment k_r * (relative rotation), on j against its spin
    assert m[1, 1] == pytest.approx(-kr * w * dt * n, rel=1e-9)     # (n sums of rounding)
    assert np.array_equal(m[0], -m[1])            # equal and opposite
    assert abs(m[1, 0]) + abs(m[1, 2]) == 0.0
    assert sim.scene.contacts.rolling_moment[0, 1] == m[1, 1]
    sim.cycle(int(2 * steps_to_cap))
    m = sim.scene.spheres.moment
    assert m[1, 1] == pytest.approx(-cap, rel=1e-12)      # fully mobilised: the cap
    sim.cycle(10)
    assert sim.scene.spheres.moment[1, 1] == pytest.approx(-cap, rel=1e-12)


def test_rolling_moment_under_a_constant_torque_reaches_the_static_rotation():
    """One sphere turning against the rolling spring under a constant torque T, with viscous
    damping: it comes to rest where the spring holds T, at the rotation T / k_r, whatever the
    time step (the law alone, stepped here)."""
    mu_r, kn, rstar = 0.2, 3e7, 0.8
    kr = k_rolling(mu_r, kn, rstar)
    fn = 1e5
    torque = 0.4 * mu_r * rstar * fn                  # below the cap
    inertia = 2.0
    for dt in (2e-4, 5e-4):
        m = np.zeros(3)
        w = 0.0
        theta = 0.0
        damping = 2.0 * np.sqrt(kr * inertia)         # critical
        for _ in range(int(0.5 / dt)):
            m[:] = rolling_moment(m[0], m[1], m[2], 1.0, 0.0, 0.0, 0.0, w, 0.0, kn, mu_r, rstar,
                                  fn, dt)
            w += (torque + m[1] - damping * w) / inertia * dt
            theta += w * dt
        assert m[1] == pytest.approx(-torque, rel=1e-6)
        assert theta == pytest.approx(torque / kr, rel=1e-3)
    # above the cap the moment stays at mu_r R* Fn and the sphere keeps turning
    m = rolling_moment(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 10.0, 0.0, kn, mu_r, rstar, fn, 1.0)
    assert np.hypot(m[1], m[2]) == pytest.approx(mu_r * rstar * fn, rel=1e-14)


def test_a_spin_both_spheres_share_changes_no_rolling_moment():
    sim = held_pair(0.1)
    s = sim.scene.spheres
    s.angular_velocity[1] = [0.0, 1e-3, 0.0]
    sim.cycle(20)
    loaded = s.moment[1].copy()
    assert loaded[1] < 0.0
    # the whole pair spins alike (a rotation of the assembly): the moment stays as it was
    s.angular_velocity[0] = s.angular_velocity[1] = [0.3, -0.2, 0.5]
    sim.cycle(50)
    assert np.array_equal(s.moment[1], loaded)
    # spin about the line of centres (twist) is not resisted either
    s.angular_velocity[0] = [0.0, 0.0, 0.0]
    s.angular_velocity[1] = [2e-3, 0.0, 0.0]
    sim.cycle(50)
    assert np.array_equal(s.moment[1], loaded)


def test_the_rolling_moment_turns_with_the_frame():
    """The same pair along x spinning about y, and along y spinning about z (the axes relabelled
    x->y->z, a rotation): the moments are the same vector, relabelled."""
    a = held_pair(0.1, axis=0)
    a.scene.spheres.angular_velocity[1] = [0.0, 1e-3, 0.0]
    b = held_pair(0.1, axis=1)
    b.scene.spheres.angular_velocity[1] = [0.0, 0.0, 1e-3]
    a.cycle(30)
    b.cycle(30)
    ma, mb = a.scene.spheres.moment, b.scene.spheres.moment
    assert np.abs(ma).max() > 0.0
    np.testing.assert_allclose(np.roll(ma, 1, axis=1), mb, rtol=1e-12, atol=0.0)


@pytest.fixture(scope="module")
def assembly():
    sim = random_assembly(n=60, cycles=1450)
    assert sim.scene.contacts.normal_force.max() > 0.0
    return sim


def arrays(sim):
    s, c = sim.scene.spheres, sim.scene.contacts
    return [s.position, s.velocity, s.angular_velocity, s.force, s.moment, c.history,
            sim.scene.stress, sim.scene.cell.lengths]


def test_rolling_zero_is_bit_for_bit_the_run_without_it(assembly, tmp_path):
    plain = copy.deepcopy(assembly)
    zero = copy.deepcopy(assembly)
    zero.set_pair_parameter("rolling_friction", 0.0, 1, 1)
    for sim in (plain, zero):
        sim.set_strain_rate(0.0, 0.0, -0.05, 0.0)
        sim.cycle(300)
    for x, y in zip(arrays(plain), arrays(zero)):
        assert np.array_equal(x, y)
    plain.save(str(tmp_path / "plain.sav"))
    zero.save(str(tmp_path / "zero.sav"))
    assert (tmp_path / "plain.sav").read_bytes() == (tmp_path / "zero.sav").read_bytes()
    # and it acts when on: the same run with rolling resistance differs
    rolled = copy.deepcopy(assembly)
    rolled.set_pair_parameter("rolling_friction", 0.1, 1, 1)
    rolled.set_strain_rate(0.0, 0.0, -0.05, 0.0)
    rolled.cycle(300)
    assert np.abs(rolled.scene.contacts.rolling_moment).max() > 0.0
    assert not np.array_equal(rolled.scene.spheres.angular_velocity,
                              plain.scene.spheres.angular_velocity)


def test_rolling_resistance_saves_and_restarts_bit_for_bit(assembly, tmp_path):
    sim = copy.deepcopy(assembly)
    sim.set_pair_parameter("rolling_friction", 0.1, 1, 1)
    sim.set_strain_rate(0.0, 0.0, -0.05, 0.0)
    sim.cycle(150)
    path = str(tmp_path / "rolled.sav")
    sim.save(path)
    sim.cycle(200)
    again = Simulation.from_snapshot(path)[0]
    assert np.array_equal(again.scene.materials.rolling_friction,
                          sim.scene.materials.rolling_friction)
    again.cycle(200)
    for x, y in zip(arrays(sim), arrays(again)):
        assert np.array_equal(x, y)
    assert np.abs(again.scene.contacts.rolling_moment).max() > 0.0


def test_rolling_command_sets_the_table_and_refuses_a_negative_coefficient(tmp_path):
    out = io.StringIO()
    ses = Session(out=out, err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    ses.execute("start 60 60 60 27 40 0")
    ses.execute("rol 0.15 1 2")
    t = ses.sim.scene.materials.rolling_friction
    assert t[1, 2] == t[2, 1] == 0.15 and t[1, 1] == 0.0
    ses.execute("pr i")
    assert "rolling resistance: mu_r up to 0.15" in out.getvalue()
    with pytest.raises(SessionError) as e:
        ses.execute("rol -0.1 1 1")
    assert "not negative" in str(e.value)
    assert t[1, 1] == 0.0
