"""Lattice stresses against closed forms, and Coulomb sliding at exactly mu."""
import math

import numpy as np
import pytest

from trubal.engine.simulation import Simulation
from helpers import lattice, material


@pytest.mark.parametrize("kind,factor", [("sc", 1.0), ("fcc", 2.0 * math.sqrt(2.0))])
def test_lattice_stress_at_uniform_overlap(kind, factor):
    a, delta, k = 2.0, 0.01, 1e7
    sim = lattice(kind, 4, a, radius=(a + delta) / 2.0, kn=k, ks=k)
    sim.set_time_step_fraction(1e-6)
    sim.cycle(1)
    st = sim.scene.stress
    p = factor * k * delta / a ** 2
    # compression is negative in TRUBAL's convention
    np.testing.assert_allclose(np.diag(st), [-p, -p, -p], rtol=1e-9)
    assert np.max(np.abs(st - np.diag(np.diag(st)))) < 1e-9 * p
    per_sphere = 6 if kind == "sc" else 12
    assert sim.measure()["coordination"] == per_sphere


def test_lattice_stress_scales_with_overlap():
    """An oracle that can fail: twice the overlap, twice the stress."""
    a, k = 2.0, 1e7
    s1 = lattice("sc", 3, a, radius=(a + 0.01) / 2, kn=k, ks=k)
    s2 = lattice("sc", 3, a, radius=(a + 0.02) / 2, kn=k, ks=k)
    for s in (s1, s2):
        s.set_time_step_fraction(1e-6)
        s.cycle(1)
    assert s2.scene.stress[0, 0] == pytest.approx(2 * s1.scene.stress[0, 0], rel=1e-9)


def test_block_slides_at_exactly_mu():
    mu, kn, ks, r = 0.4, 1e6, 5e5, 1.0
    sim = Simulation([50.0, 50.0, 50.0], 2, 0)
    material(sim, kn, ks, mu, r)
    overlap = 0.01
    sim.create(20.0, 20.0, 20.0, 1, 1)
    sim.create(20.0 + 2 * r - overlap, 20.0, 20.0, 1, 1)
    s = sim.scene.spheres
    s.fixity[:] = 1                 # both velocities held
    v = 0.05
    s.velocity[1, 1] = v            # sphere 2 dragged along y, sphere 1 held still
    sim.set_time_step_fraction(0.01)
    dt = sim.time_step()
    ratios, shear = [], []
    for _ in range(400):
        sim.cycle(1)
        c = sim.scene.contacts
        fs = np.linalg.norm(c.shear_force[0])
        ratios.append(fs / c.normal_force[0])
        shear.append(fs)
    c = sim.scene.contacts
    # before sliding the shear force grows by ks * v * dt a step
    assert shear[9] == pytest.approx(10 * ks * v * dt, rel=1e-3)
    assert c.sliding[0] == 1
    m = sim.measure()
    assert m["contacts"] == 1 and m["sliding_fraction"] == 1.0
    assert ratios[-1] == pytest.approx(mu, rel=1e-12)
    assert max(ratios) <= mu * (1 + 1e-12)
    # the shear force on the dragged sphere opposes its motion
    assert c.shear_force[0, 1] < 0


def test_carried_shear_force_along_the_normal_is_not_inflated():
    """A carried shear force that (by rounding) lies along the contact normal is dropped, not
    blown back up to its old size in the tangent plane."""
    sim = Simulation([50.0, 50.0, 50.0], 2, 0)
    material(sim, 1e6, 1e6, 0.5, 1.0)
    sim.create(20.0, 20.0, 20.0, 1, 1)
    sim.create(21.99, 20.0, 20.0, 1, 1)
    sim.set_time_step_fraction(1e-6)
    sim.cycle(1)
    c = sim.scene.contacts
    c.shear_force[0] = [1e-11, 1e-27, 0.0]    # almost exactly along the normal (x)
    sim.cycle(1)
    assert np.linalg.norm(c.shear_force[0]) < 1e-20


@pytest.mark.parametrize("kind,solid", [("sc", np.pi / 6.0), ("fcc", np.pi / (3.0 * np.sqrt(2.0)))])
def test_porosity_of_touching_lattices(kind, solid):
    """Simple cubic and face-centred cubic packings of touching spheres have the solid
    fractions pi/6 and pi/(3 sqrt 2): the porosity PRint and the history report."""
    sim = lattice(kind, 3, 3.0, 1.5)      # (not radius 1: r**3 would hide a mistake)
    assert sim.measure()["porosity"] == pytest.approx(1.0 - solid, rel=1e-12)


def test_a_lone_pair_is_unbalanced_by_exactly_its_contact_force():
    """Two spheres with one contact and no other force: each sphere's resultant is the whole
    contact force (normal and shear), so the unbalanced-force ratio (mean resultant over mean
    contact force) is 1."""
    sim = Simulation([50.0, 50.0, 50.0], 2, 0)
    material(sim, 1e6, 5e5, 0.4, 1.0)
    sim.create(20.0, 20.0, 20.0, 1, 1)
    sim.create(20.0, 20.0, 21.99, 1, 1)
    s = sim.scene.spheres
    s.fixity[:] = 1
    s.velocity[1] = (0.03, -0.02, 0.0)      # drag the top sphere across the contact
    sim.set_time_step_fraction(0.01)
    sim.cycle(20)
    c = sim.scene.contacts
    assert abs(c.shear_force[0, 0]) > 0.0 and abs(c.shear_force[0, 1]) > 0.0
    assert sim.measure()["unbalanced_force"] == pytest.approx(1.0, rel=1e-12)


def test_kinetic_energy_is_translation_plus_rotation():
    """PRint Info's and the history's kinetic energy: sum of m v^2 / 2 + I w^2 / 2, each
    component counted once (free spheres, no contact)."""
    sim = Simulation([50.0, 50.0, 50.0], 3, 0)
    material(sim, 1e6, 1e6, 0.4, 1.0)
    for x in (10.0, 20.0, 30.0):
        sim.create(x, 25.0, 25.0, 1, 1)
    s = sim.scene.spheres
    s.velocity[:] = [[3.0, 0.0, 0.0], [0.0, -2.0, 0.5], [1.0, 1.0, 1.0]]
    s.angular_velocity[:] = [[0.0, 0.0, 4.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]]
    want = 0.5 * (s.mass * (s.velocity ** 2).sum(1)).sum() + \
        0.5 * (s.inertia * (s.angular_velocity ** 2).sum(1)).sum()
    sim.set_time_step_fraction(1e-6)
    sim.cycle(1)        # (so that the contact arrays are readable; no force acts)
    assert sim.measure()["kinetic_energy"] == pytest.approx(want, rel=1e-6)
