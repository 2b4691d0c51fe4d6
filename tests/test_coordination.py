"""The coordination numbers beside 2 C / N: the mechanical one (rattlers removed, repeatedly)
and the count of contacts above a fraction of the mean force, on graphs counted by hand, a
lattice, and a random packing."""
import io

import numpy as np
import pytest

from trubal.engine.measure import LOADED_FRACTION, coordination_measures
from trubal.history import read
from trubal.session import Options, Session

from helpers import lattice, random_assembly, small_deck


def measures(pairs, forces, n, fraction=LOADED_FRACTION):
    first = np.array([p[0] for p in pairs], np.int64)
    second = np.array([p[1] for p in pairs], np.int64)
    return coordination_measures(first, second, np.array(forces, float), n, fraction)


def test_a_dangling_chain_is_removed_link_by_link():
    """Triangle 0-1-2, chain 0-3-4, sphere 5 alone: 4 has one contact, then 3 has one: both
    go, and 5 with none; the triangle is left, 3 contacts among 3 spheres."""
    pairs = [(0, 1), (1, 2), (0, 2), (0, 3), (3, 4)]
    mechanical, loaded, rattlers = measures(pairs, [1.0] * 5, 6)
    assert rattlers == 3
    assert mechanical == pytest.approx(2.0)
    assert loaded == pytest.approx(2 * 5 / 6)


def test_pairs_out_of_contact_and_weak_contacts():
    """A listed pair without force is no contact; a contact below the fraction of the mean
    normal force is not loaded."""
    pairs = [(0, 1), (1, 2), (0, 2), (2, 3)]
    forces = [1.0, 1.0, 1.0, 0.0]        # (2, 3) is listed, not touching
    mechanical, loaded, rattlers = measures(pairs, forces, 4)
    assert (mechanical, rattlers) == (pytest.approx(2.0), 1)
    # mean of (1, 1, 0.01) is 0.67: 0.01 lies below 5% of it, 1 above
    mechanical, loaded, rattlers = measures(pairs[:3], [1.0, 1.0, 0.01], 3)
    assert loaded == pytest.approx(2 * 2 / 3)
    assert (mechanical, rattlers) == (pytest.approx(2.0), 0)


def test_nothing_in_contact():
    assert measures([(0, 1)], [0.0], 2) == (0.0, 0.0, 2)


def test_a_chain_vanishes_whole():
    """An open chain has two ends of one contact: peeled from both ends, nothing is left."""
    pairs = [(k, k + 1) for k in range(9)]
    assert measures(pairs, [1.0] * 9, 10) == (0.0, pytest.approx(1.8), 10)


def test_compressed_fcc_lattice_all_twelve():
    """Every sphere of a squeezed fcc lattice touches 12 equally loaded neighbours."""
    sim = lattice("fcc", 3, spacing=1.99, radius=1.0)
    sim.cycle(1)
    m = sim.measure()
    assert m["coordination"] == pytest.approx(12.0)
    assert m["coordination_mechanical"] == pytest.approx(12.0)
    assert m["coordination_loaded"] == pytest.approx(12.0)
    assert m["rattlers"] == 0


def test_random_packing_orders_the_three_and_history_records_them(tmp_path):
    """Removing spheres of fewer than two contacts cannot lower a coordination of at least 2;
    the loaded contacts are a subset of all; the history file has the columns."""
    sim = random_assembly()
    m = sim.measure()
    assert m["coordination"] >= 2.0
    assert m["rattlers"] > 0
    assert m["coordination_mechanical"] > m["coordination"]
    assert m["coordination_loaded"] < m["coordination"]
    # the definition, counted again in numpy
    c = sim.scene.contacts
    touching = c.normal_force > 0
    first, second = c.first[touching], c.second[touching]
    alive = np.ones(sim.scene.spheres.count, bool)
    while True:
        keep = alive[first] & alive[second]
        degree = np.bincount(first[keep], minlength=alive.size) + \
            np.bincount(second[keep], minlength=alive.size)
        weak = alive & (degree < 2)
        if not weak.any():
            break
        alive &= ~weak
    assert m["rattlers"] == int((~alive).sum())
    assert m["coordination_mechanical"] == pytest.approx(2 * keep.sum() / alive.sum())
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)),
                history_name="h.history.csv")
    for line in small_deck().splitlines() + ["c 100 s0=-1e5", "pr i"]:
        s.execute(line)
    s.close()
    h = read(str(tmp_path / "h.history.csv"))
    assert h["coordination_mechanical"][-1] >= h["coordination"][-1] > 0
    assert "coordination without" in s.out.getvalue()
