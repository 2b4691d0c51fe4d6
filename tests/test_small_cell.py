"""A cell only a little wider than twice the interaction range (the thesis's 20-sphere sample):
the Verlet skin shrinks to fit, the list still holds every pair in range, and below the limit
the run stops with a message instead of using a wrong periodic image."""
import numpy as np
import pytest

from helpers import material
from trubal.engine.simulation import SKIN, EngineError, Simulation


def _min_image_gaps(sim):
    s, L = sim.scene.spheres, sim.scene.cell.lengths
    d = s.position[None, :, :] - s.position[:, None, :]
    d -= L * np.round(d / L)
    return np.sqrt((d ** 2).sum(-1)) - (s.radius[:, None] + s.radius[None, :])


USUAL = SKIN * 10.0            # the usual skin of radius-10 spheres
WIDTH = 2.0 * (21.0 + USUAL)   # the narrowest cell that takes it with the fluid's range


def _sample(width=WIDTH):
    sim = Simulation([width] * 3, 8, 0, seed=7)
    material(sim, kn=1e7, ks=1e7, mu=0.3, radius=10.0)
    sim.generate(8, 1, 1)
    sim.set_time_step_fraction(0.1)
    sim.set_lubrication(0.1, "closed")
    return sim


def test_small_cell_runs_with_a_smaller_skin_and_lists_every_pair_in_range():
    sim = _sample()
    # 2 x (2 R + hmax + the usual skin) is not below the width: the skin must shrink
    sim.set_strain_rate(-2e-3, -2e-3, -2e-3, 0.0)
    while sim.scene.cell.lengths.min() > 42.3:
        sim.cycle(20)
        c = sim.scene.contacts
        assert c.skin < USUAL
        assert 2.0 * (20.0 + 1.0 + c.skin) < sim.scene.cell.lengths.min()
    # every pair within the lubrication range (gap <= hmax) at its minimum image is listed
    gaps = _min_image_gaps(sim)
    c = sim.scene.contacts
    listed = set(zip(c.first.tolist(), c.second.tolist()))
    near = {(i, j) for i, j in zip(*np.nonzero(gaps <= 1.0)) if i < j}
    assert near and near <= listed


def test_cell_below_twice_the_range_stops_with_a_message():
    sim = _sample()
    sim.set_strain_rate(-2e-3, -2e-3, -2e-3, 0.0)
    with pytest.raises(EngineError, match="twice the interaction range"):
        for _ in range(2000):
            sim.cycle(20)
    assert sim.scene.cell.lengths.min() > 41.0     # stopped near 42 = 2 (2 R + hmax)
