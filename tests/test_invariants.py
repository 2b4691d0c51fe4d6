"""Energy conservation, periodic-shift invariance and the neighbour list."""
import copy

import numpy as np
import pytest

from trubal.engine import neighbors
from trubal.engine.periodic import wrap_positions
from helpers import random_assembly


def total_energy(sim):
    s, c = sim.scene.spheres, sim.scene.contacts
    ke = 0.5 * np.sum(s.mass[:, None] * s.velocity ** 2) + 0.5 * np.sum(
        s.inertia[:, None] * s.angular_velocity ** 2)
    kn = sim.scene.materials.normal_stiffness[1, 1]
    pe = 0.5 * np.sum(c.normal_force ** 2) / kn
    return ke, pe


def _energy_wobble(fraction, packed):
    sim = copy.deepcopy(packed)
    s = sim.scene.spheres
    s.velocity[:] = np.random.default_rng(0).normal(0.0, 0.05, s.velocity.shape)
    sim.set_time_step_fraction(fraction)
    energies = []
    per = int(round(25 * 0.02 / fraction))
    for _ in range(40):
        sim.cycle(per)
        ke, pe = total_energy(sim)
        energies.append(ke + pe)
    e = np.array(energies)
    assert pe > 0.05 * ke
    return (e.max() - e.min()) / e.mean()


def test_energy_is_conserved_without_damping_or_friction():
    """Leapfrog: no drift, only a wobble that shrinks with the step (kinetic energy is taken
    from half-step velocities, so the wobble is first order in dt)."""
    packed = random_assembly(mu=0.0)
    coarse = _energy_wobble(0.02, packed)
    fine = _energy_wobble(0.01, packed)
    assert coarse < 0.02, coarse
    assert fine < 0.6 * coarse, (coarse, fine)


def test_energy_falls_with_friction_and_damping():
    """The same check can fail: with damping the energy must drop."""
    sim = random_assembly(mu=0.3)
    s = sim.scene.spheres
    s.velocity[:] = np.random.default_rng(1).normal(0.0, 0.05, s.velocity.shape)
    # (implicit: this packing's small spheres are past the explicit dashpots' limit)
    sim.set_damping(0.3, 0.5, 0, 0, "implicit")
    e0 = sum(total_energy(sim))
    sim.cycle(500)
    assert sum(total_energy(sim)) < 0.8 * e0


@pytest.mark.parametrize("shear_step", [0.0, 13.7])
def test_periodic_shift_changes_no_force(shear_step):
    base = random_assembly(shear_step=shear_step)
    base.scene.spheres.velocity[:] = 0.0
    base.scene.spheres.angular_velocity[:] = 0.0
    shifted = copy.deepcopy(base)
    shifted.scene.spheres.position += np.array([17.3, 29.1, -11.9])
    cell = shifted.scene.cell
    wrap_positions(shifted.scene.spheres.position, cell.lengths, cell.shear_step)
    assert (shear_step == 0.0) == (cell.shear_step == 0.0)
    for sim in (base, shifted):
        sim.scene.contacts = type(sim.scene.contacts)()
        sim.set_time_step_fraction(1e-6)
        sim.cycle(1)
    assert base.scene.contacts.normal_force.max() > 0
    np.testing.assert_allclose(shifted.scene.spheres.force, base.scene.spheres.force,
                               rtol=1e-7, atol=1e-9 * np.abs(base.scene.spheres.force).max())
    np.testing.assert_allclose(shifted.scene.stress, base.scene.stress, rtol=1e-9)


@pytest.mark.parametrize("shear_step", [0.0, 9.5])
def test_neighbor_list_matches_brute_force(shear_step):
    rng = np.random.default_rng(5)
    L = np.array([50.0, 40.0, 45.0])
    pos = rng.random((400, 3)) * L
    rad = rng.uniform(1.0, 2.0, 400)
    margin = 0.7
    layout, _ = neighbors.box_layout(L, 2 * 2.0 + margin, 400, 0)
    start, first, second = neighbors.build_neighbor_list(pos, rad, L, shear_step, layout, margin)
    got = set(zip(first.tolist(), second.tolist()))
    want = set()
    for i in range(400):
        d = pos - pos[i]
        dy = d[:, 1]
        up, down = dy > L[1] / 2, dy < -L[1] / 2
        d[up, 1] -= L[1]
        d[up, 0] -= shear_step
        d[down, 1] += L[1]
        d[down, 0] += shear_step
        d[:, 0] -= L[0] * np.round(d[:, 0] / L[0])
        d[:, 2] -= L[2] * np.round(d[:, 2] / L[2])
        r = np.sqrt((d ** 2).sum(1))
        for j in np.nonzero((r < rad + rad[i] + margin))[0]:
            if j > i:
                want.add((i, int(j)))
    assert got == want
    # each sphere's list is sorted, so history can be merged
    for i in range(400):
        seg = second[start[i]:start[i + 1]]
        assert np.all(np.diff(seg) > 0)
    # scanned in parallel ranges (large scenes), with too little room made for the rows (a
    # second scan) or plenty: the very same list
    for lanes, expected in ((1, 0.5), (2, 8.0), (3, 0.1), (7, 8.0)):
        again = neighbors.build_neighbor_list(pos, rad, L, shear_step, layout, margin, lanes,
                                              expected)
        for a, b in zip((start, first, second), again):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("boxes", [(1, 1, 1), (2, 1, 3), (3, 2, 1), (2, 3, 2), (4, 4, 4)])
@pytest.mark.parametrize("shear_step", [0.0, 3.1, 11.7])
def test_neighbor_list_with_few_boxes(boxes, shear_step):
    # few boxes along a direction: the reach then spans the cell, rows of boxes come twice
    # (once through a face), and each pair must still be listed once
    rng = np.random.default_rng(11)
    L = np.array([14.0, 12.0, 13.0])
    n = 60
    pos = rng.random((n, 3)) * L
    rad = rng.uniform(1.0, 2.0, n)
    margin = 0.5
    layout = np.array(boxes, np.int64)
    start, first, second = neighbors.build_neighbor_list(pos, rad, L, shear_step, layout, margin)
    want = set()
    for i in range(n):
        for j in range(i + 1, n):
            d = pos[j] - pos[i]
            if d[1] > L[1] / 2:
                d[1] -= L[1]
                d[0] -= shear_step
            elif d[1] < -L[1] / 2:
                d[1] += L[1]
                d[0] += shear_step
            d[0] -= L[0] * np.round(d[0] / L[0])
            d[2] -= L[2] * np.round(d[2] / L[2])
            if np.sqrt((d ** 2).sum()) < rad[i] + rad[j] + margin:
                want.add((i, j))
    got = list(zip(first.tolist(), second.tolist()))
    assert len(got) == len(set(got))
    assert set(got) == want


def test_a_free_sphere_crosses_each_face_of_a_box_shaped_cell():
    """In a cell whose three widths differ, a free sphere moving along each axis leaves
    through one face and comes back through the opposite one: its centre is the straight
    path folded into the cell, axis by axis, with each axis's own width."""
    from trubal.engine.simulation import Simulation
    from helpers import material
    lengths = np.array([30.0, 50.0, 70.0])
    sim = Simulation(list(lengths), 1, 0)
    material(sim, 1e8, 1e8, 0.5, 1.0, 1000.0)
    start = np.array([29.0, 1.5, 69.0])
    sim.create(*start, 1, 1)
    s = sim.scene.spheres
    v = np.array([40.0, -30.0, 25.0])
    s.velocity[0] = v
    steps = 0
    while steps * sim.time_step() < 1.5:
        sim.cycle(200)
        steps += 200
    t = steps * sim.time_step()
    np.testing.assert_allclose(s.position[0], np.mod(start + v * t, lengths), rtol=0,
                               atol=1e-9 * lengths.max())


def test_lees_edwards_images_slide_at_twice_ed12_times_the_height():
    """Simple shear by ed12 slides the image above the top y face by 2 ed12 Ly per unit
    time (kept within one cell width in x), in a cell whose widths all differ."""
    from trubal.engine.simulation import Simulation
    from helpers import material
    lengths = [30.0, 50.0, 70.0]
    sim = Simulation(lengths, 1, 0)
    material(sim, 1e8, 1e8, 0.5, 1.0, 1000.0)
    sim.create(15.0, 25.0, 35.0, 1, 1)
    ed12 = 0.3
    sim.set_strain_rate(0.0, 0.0, 0.0, ed12)
    sim.cycle(3000)
    t = 3000 * sim.time_step()
    slid = 2.0 * ed12 * lengths[1] * t
    assert slid > lengths[0], "the test should wrap the shear step at least once"
    assert sim.scene.cell.shear_step == pytest.approx(np.mod(slid, lengths[0]), rel=1e-9)
    np.testing.assert_allclose(sim.scene.cell.lengths, lengths, rtol=0, atol=0)


@pytest.mark.parametrize("shear_step", [0.0, 9.5])
def test_a_centre_on_a_far_face_folds_to_the_near_one(shear_step):
    """The cell is the half-open box [0, L): a centre exactly on a far face is the image of
    one on the near face, in each axis (crossing the y face also moves x by the shear
    step)."""
    L = np.array([50.0, 40.0, 45.0])
    pos = np.array([[50.0, 7.0, 9.0], [3.0, 7.0, 45.0], [50.0, 7.0, 45.0],
                    [-50.0, 7.0, 90.0], [3.0, 40.0, 9.0]])
    want = np.array([[0.0, 7.0, 9.0], [3.0, 7.0, 0.0], [0.0, 7.0, 0.0],
                     [0.0, 7.0, 0.0], [(3.0 - shear_step) % 50.0, 0.0, 9.0]])
    wrap_positions(pos, L, shear_step)
    np.testing.assert_array_equal(pos, want)
    assert np.all((pos >= 0.0) & (pos < L))
    # a centre a rounding error below a near face folds to L - tiny, which rounds to L: it
    # must land on the near face again, not on the far one or anywhere else
    tiny = np.array([[-1e-17, 7.0, 9.0], [3.0, 7.0, -1e-17], [3.0, -1e-17, 9.0]])
    wrap_positions(tiny, L, 0.0)
    np.testing.assert_array_equal(tiny, [[0.0, 7.0, 9.0], [3.0, 7.0, 0.0], [3.0, 0.0, 9.0]])
