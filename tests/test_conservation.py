"""Conservation laws of a free, undamped pair: an oblique, spinning, frictional collision.

Contact forces are equal and opposite, so the total momentum is conserved to rounding. The
contact moments balance the couple of the pair's forces, so the total angular momentum (the
spheres' orbits about the centre of mass plus their spins) is conserved too, up to the
overlap: TRUBAL applies the shear force at the lever arm R (eq. C.4), while the centres are
R1 + R2 - overlap apart, which leaves a residual of order overlap / R of the angular impulse
the spheres exchange. The same collision with the pair given in either order must give the
same spins, exchanged."""
import math

import numpy as np
import pytest

from trubal.engine.simulation import Simulation
from helpers import material

A = ((50.0, 48.5, 50.0), (0.05, 0.4, 0.3), (0.7, -0.2, 0.5))
B = ((50.3, 50.5, 50.6), (-0.1, -0.4, -0.2), (-0.3, 0.4, 0.1))


def run_until_apart(sim, chunk=1, limit=200000, during=None):
    """Cycle (``chunk`` steps at a time) until the spheres have met and parted again; call
    ``during(contacts)`` after each chunk spent in contact.  True if they met."""
    touched = False
    for _ in range(limit // chunk):
        sim.cycle(chunk)
        c = sim.scene.contacts
        if c.normal_force.max(initial=0.0) > 0.0:
            touched = True
            if during is not None:
                during(c)
        elif touched:
            break
    return touched


def collide(first, second, kn=1e8):
    sim = Simulation([100.0] * 3, 2, 0)
    material(sim, kn, kn, 0.5, 1.0, 1000.0)
    sim.set_time_step_fraction(0.02)
    s = sim.scene.spheres
    for k, (position, velocity, spin) in enumerate((first, second)):
        sim.create(*position, 1, 1)
        s.velocity[k] = velocity
        s.angular_velocity[k] = spin
    before = totals(s)
    spins = s.angular_velocity.copy()
    assert run_until_apart(sim), "the spheres never met"
    impulse = np.abs(s.inertia[:, None] * (s.angular_velocity - spins)).sum()
    return before, totals(s), impulse, s.angular_velocity.copy()


def totals(s):
    m = s.mass[:, None]
    momentum = (m * s.velocity).sum(0)
    centre = (m * s.position).sum(0) / m.sum()
    orbit = (m * np.cross(s.position - centre, s.velocity)).sum(0)
    return momentum, orbit + (s.inertia[:, None] * s.angular_velocity).sum(0)


def test_momentum_and_angular_momentum_of_an_oblique_spinning_collision():
    (p0, l0), (p1, l1), impulse, _ = collide(A, B)
    scale = np.abs(p0).max() + 1.0
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-12 * scale * 1e4)
    assert impulse > 100.0, "the collision must exchange spin for the check to mean anything"
    # the residual is of the order overlap / R (about 4e-3 here) of the exchanged impulse
    assert np.abs(l1 - l0).max() < 0.02 * impulse, (l1 - l0, impulse)


def test_stiffer_contact_leaves_a_smaller_angular_momentum_residual():
    """The residual comes from the overlap alone: ten times the stiffness, about a third of
    the overlap (it goes as 1 / sqrt(kn)) and of the residual."""
    soft = collide(A, B, kn=1e7)
    stiff = collide(A, B, kn=1e9)
    residual = [np.abs(r[1][1] - r[0][1]).max() / r[2] for r in (soft, stiff)]
    assert residual[1] < 0.5 * residual[0], residual


@pytest.mark.parametrize("kn", [1e6, 1e8])
def test_the_pair_in_either_order_gives_the_same_spins(kn):
    one = collide(A, B, kn)[3]
    two = collide(B, A, kn)[3]
    np.testing.assert_allclose(one, two[::-1], rtol=1e-12, atol=1e-14)


def test_a_free_spinning_sphere_turns_by_spin_times_time():
    sim = Simulation([100.0] * 3, 1, 0)
    material(sim, 1e8, 1e8, 0.5, 1.0, 1000.0)
    sim.create(50.0, 50.0, 50.0, 1, 1)
    s = sim.scene.spheres
    s.angular_velocity[0] = (0.3, -1.2, 2.5)
    sim.cycle(400)
    elapsed = 400 * sim.time_step()
    np.testing.assert_allclose(s.rotation[0], np.array([0.3, -1.2, 2.5]) * elapsed, rtol=1e-12)
    np.testing.assert_allclose(s.position[0], (50.0, 50.0, 50.0), rtol=0, atol=1e-12)


@pytest.mark.parametrize("direction", [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 2, 3), (-2, 1, 0.5)])
def test_a_head_on_frictional_collision_carries_no_shear_force(direction):
    """Along the line of centres, with friction and no spin, the relative velocity has no
    tangential part: the shear force stays zero, no sphere starts to spin, and the undamped
    spring gives the velocities back exchanged (restitution 1, to the step's resolution).
    Oblique lines of centres check every component of the tangential velocity."""
    n = np.array(direction, float) / np.linalg.norm(direction)
    sim = Simulation([100.0] * 3, 2, 0)
    material(sim, 1e8, 1e8, 0.5, 1.0, 1000.0)
    sim.set_time_step_fraction(0.02)
    for side in (-1.0, 1.0):
        sim.create(*(50.0 + side * 1.05 * n), 1, 1)
    s = sim.scene.spheres
    s.velocity[0], s.velocity[1] = 0.5 * n, -0.5 * n

    def no_shear(c):        # (zero to the rounding of the unit normal)
        assert np.abs(c.shear_force).max() <= 1e-10 * c.normal_force.max(), c.shear_force

    assert run_until_apart(sim, limit=100000, during=no_shear)
    assert np.abs(s.angular_velocity).max() < 1e-10
    assert (s.velocity[1] - s.velocity[0]) @ n == pytest.approx(1.0, rel=1e-3)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_spheres_that_start_far_apart_still_meet(axis):
    """Two spheres many radii apart, approaching along one axis: the neighbour list is
    rebuilt as they travel (their drift outgrows the skin), so they meet and the undamped
    spring sends them back with their speeds exchanged."""
    sim = Simulation([100.0] * 3, 2, 0)
    material(sim, 1e8, 1e8, 0.5, 1.0, 1000.0)
    sim.set_time_step_fraction(0.1)
    for side in (-1.0, 1.0):
        centre = [50.0, 50.0, 50.0]
        centre[axis] += side * 8.0
        sim.create(*centre, 1, 1)
    s = sim.scene.spheres
    s.velocity[0, axis], s.velocity[1, axis] = 2.0, -2.0
    assert run_until_apart(sim, chunk=10, limit=20000), "the spheres passed through each other"
    assert s.velocity[1, axis] - s.velocity[0, axis] == pytest.approx(4.0, rel=1e-2)


def test_mass_damping_decays_a_free_sphere_exponentially():
    """Mass-proportional damping alone on a free sphere: the part alone takes the whole
    fraction, alpha = 2 xi (2 pi freq), and every velocity and spin component decays as
    exp(-alpha t), to the scheme's second order in alpha dt."""
    sim = Simulation([100.0] * 3, 1, 0)
    material(sim, 1e8, 1e8, 0.5, 1.0, 1000.0)
    sim.create(50.0, 50.0, 50.0, 1, 1)
    xi, freq = 0.3, 2.0
    sim.set_damping(xi, freq, 0, 1)          # the stiffness part off
    sim.set_time_step_fraction(0.05)
    s = sim.scene.spheres
    v0 = np.array([1e-3, -2e-3, 3e-3])
    w0 = np.array([4e-3, 5e-3, -6e-3])
    s.velocity[0], s.angular_velocity[0] = v0, w0
    steps = 400
    sim.cycle(steps)
    decay = math.exp(-2.0 * xi * 2.0 * math.pi * freq * steps * sim.time_step())
    assert 0.2 < decay < 0.9, decay          # (enough decay to see, not all of it)
    np.testing.assert_allclose(s.velocity[0], v0 * decay, rtol=1e-4)
    np.testing.assert_allclose(s.angular_velocity[0], w0 * decay, rtol=1e-4)
