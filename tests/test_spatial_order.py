"""Large scenes are stored in space order (Simulation.sort_spheres): the same physics, the
same sphere numbers for the user, and the same bits however a run is cut into commands or
restarted.  The scenes here are small, with SORT_FROM lowered so that they sort."""
import copy

import numpy as np
import pytest

from trubal.engine import simulation as simmod
from trubal.engine.simulation import Simulation
from helpers import random_assembly

EVERY = 40


@pytest.fixture(scope="module")
def packed():
    sim = random_assembly(n=60, cycles=1450)
    sim.set_strain_rate(0.0, 0.0, -0.02, 0.0)       # sheared on, so contacts slide and turn
    sim.scene.cycle = 0                              # sorts fall on 0, 40, 80, ...
    sim.scene.sorted_at = -1
    return sim


@pytest.fixture
def sorting(monkeypatch):
    monkeypatch.setattr(simmod, "SORT_FROM", 10)
    monkeypatch.setattr(simmod, "SORT_EVERY", EVERY)


def by_number(sim):
    """The per-sphere state in the order of the spheres' numbers."""
    s = sim.scene.spheres
    order = np.argsort(s.numbers())
    return [a[order] for a in (s.position, s.velocity, s.angular_velocity, s.force, s.fixity)]


def snapshot(sim):
    s, c = sim.scene.spheres, sim.scene.contacts
    return [s.position, s.velocity, s.angular_velocity, s.rotation, s.force, s.moment,
            s.ident, c.first, c.second, c.shear_force, c.normal_force, sim.scene.stress]


def test_sorting_changes_the_storage_not_the_physics(packed, sorting, monkeypatch):
    sim = copy.deepcopy(packed)
    sim.cycle(2 * EVERY + 7)
    assert sim.scene.sorted_at == 2 * EVERY
    s = sim.scene.spheres
    assert not np.array_equal(s.numbers(), np.arange(s.count))      # it did reorder
    assert np.array_equal(np.sort(s.numbers()), np.arange(s.count))
    monkeypatch.setattr(simmod, "SORT_FROM", 10 ** 9)
    plain = copy.deepcopy(packed)
    plain.cycle(2 * EVERY + 7)
    assert np.array_equal(plain.scene.spheres.numbers(), np.arange(s.count))
    # only the order of the sums differs: the same state to rounding, sphere by sphere
    for a, b in zip(by_number(sim), by_number(plain)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * max(np.abs(b).max(), 1e-300))
    np.testing.assert_allclose(sim.scene.stress, plain.scene.stress, rtol=1e-9)
    # every contact carried its shear force across the sorts (to the pair's new orientation)
    m_sorted = sim.measure()
    m_plain = plain.measure()
    assert m_sorted["contacts"] == m_plain["contacts"] > 20
    assert m_sorted["sliding_fraction"] == m_plain["sliding_fraction"]


def test_commands_and_reports_speak_of_sphere_numbers(packed, sorting):
    sim = copy.deepcopy(packed)
    sim.cycle(1)
    s = sim.scene.spheres
    number = int(s.numbers()[0])          # the sphere stored first is not sphere 1
    assert number != 0
    sim.set_fixity([1, 1, 1, 0, 0, 0], number)
    assert s.fixity[0].tolist() == [1, 1, 1, 0, 0, 0]
    assert s.fixity[1:].sum() == 0
    from trubal import report
    text = report.balls(sim, sim.measure())
    rows = [line.split() for line in text.splitlines()[2:]]
    assert [int(r[0]) for r in rows] == list(range(1, s.count + 1))
    k = s.storage_index(5)
    row = rows[5]
    assert float(row[3]) == pytest.approx(s.position[k, 0], rel=1e-5)
    # a new sphere gets the next number wherever the sorted ones are stored
    sim.scene.max_spheres += 1
    sim.create(0.5, 0.5, 0.5, 1, 1)
    s = sim.scene.spheres
    assert s.numbers()[-1] == s.count - 1
    assert np.array_equal(np.sort(s.numbers()), np.arange(s.count))


def test_cut_into_commands_or_restarted_the_run_gives_the_same_bits(packed, sorting, tmp_path):
    whole = copy.deepcopy(packed)
    whole.cycle(3 * EVERY + 5)
    pieces = copy.deepcopy(packed)
    for n in [1] * (EVERY + 3) + [EVERY - 3, 7, EVERY - 7, 5]:
        pieces.cycle(n)
    assert pieces.scene.cycle == whole.scene.cycle
    for a, b in zip(snapshot(whole), snapshot(pieces)):
        assert np.array_equal(a, b)
    # saved on a sort's cycle (before it is made) and after one, then restarted
    for stop in (2 * EVERY, 2 * EVERY + 3):
        first = copy.deepcopy(packed)
        first.cycle(stop)
        path = str(tmp_path / f"at{stop}.sav")
        first.save(path)
        again = Simulation.from_snapshot(path)[0]
        again.cycle(3 * EVERY + 5 - stop)
        for a, b in zip(snapshot(whole), snapshot(again)):
            assert np.array_equal(a, b)


def test_a_scene_never_sorted_sorts_at_once_whatever_its_cycle(packed, sorting):
    # a fresh or old scene at an odd cycle does not wait for the next multiple of SORT_EVERY
    # (its threads' blocks would not be slabs until then), and commands of any size agree
    start = copy.deepcopy(packed)
    start.scene.cycle = 13
    whole = copy.deepcopy(start)
    whole.cycle(EVERY + 2)
    assert whole.scene.sorted_at == EVERY      # sorted at 13, then again on the multiple
    first = copy.deepcopy(start)
    first.cycle(1)
    assert first.scene.sorted_at == 13
    assert not np.array_equal(first.scene.spheres.numbers(), np.arange(60))
    pieces = copy.deepcopy(start)
    for n in [1, 1, EVERY - 15, 3, 12]:
        pieces.cycle(n)
    assert pieces.scene.cycle == whole.scene.cycle
    for a, b in zip(snapshot(whole), snapshot(pieces)):
        assert np.array_equal(a, b)


def test_a_file_without_sphere_numbers_loads_in_storage_order(packed, tmp_path):
    from trubal.engine import snapshot as snap
    path = str(tmp_path / "x.sav")
    packed.save(path)
    data = dict(np.load(path))
    del data["spheres.ident"]
    data["checksum"] = snap._checksum({k: v for k, v in data.items() if k != "checksum"})
    np.savez(path, **data)
    sim = Simulation.from_snapshot(path)[0]
    assert np.array_equal(sim.scene.spheres.numbers(), np.arange(sim.scene.spheres.count))
