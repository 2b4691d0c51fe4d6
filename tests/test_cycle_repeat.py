"""Cycle in many small commands or one large one gives the same numbers, and a run that goes
unstable leaves the state exactly as it was at the start of the chunk (the per-Cycle set-up of
docs/performance.md keeps its checks and checkpoint in compiled helpers, reused buffers and
cached parses; these tests hold it to the old results)."""
import copy
import io

import numpy as np
import pytest

from trubal.engine.simulation import InstabilityError, Simulation
from trubal.session import Session
from helpers import material, small_deck


def _state(sim):
    sc = sim.scene
    s, c = sc.spheres, sc.contacts
    return [s.position, s.velocity, s.angular_velocity, s.rotation, s.force, s.moment,
            c.start, c.first, c.second, c.shear_force, c.normal_force, c.sliding, c.drift,
            sc.cell.lengths, sc.cell.strain_rate, sc.stress,
            np.array([sc.time, sc.cell.shear_step, sc.cycle, c.strain_since_build])]


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.dtype == y.dtype and x.shape == y.shape
        assert np.array_equal(x, y), (x, y)
        # -0.0 and 0.0, and every bit of every float, alike
        assert x.tobytes() == y.tobytes()


def _session():
    s = Session(out=io.StringIO(), err=io.StringIO())
    for line in small_deck(compaction=300).splitlines():
        s.execute(line)
    return s


@pytest.mark.parametrize("target", ["", " s0=-5e4"])
def test_c1_a_thousand_times_is_c1000_once(target):
    a = _session()
    b = Session(out=io.StringIO(), err=io.StringIO())
    b.sim = copy.deepcopy(a.sim)
    b.commands_done = a.commands_done
    a.execute("c 1000" + target)
    for _ in range(1000):
        b.execute("c 1" + target)
    assert a.sim.scene.cycle == b.sim.scene.cycle == 1300
    _same(_state(a.sim), _state(b.sim))


def test_cycles_in_odd_pieces_match_one_cycle():
    """Pieces that end inside a chunk, between list rebuilds and on chunk boundaries."""
    a = _session()
    b = Session(out=io.StringIO(), err=io.StringIO())
    b.sim = copy.deepcopy(a.sim)
    b.commands_done = a.commands_done
    a.execute("c 400 s0=-5e4")
    for n in (1, 49, 50, 3, 97, 200):
        b.execute(f"c {n} s0=-5e4")
    _same(_state(a.sim), _state(b.sim))


def _collision():
    """Two spheres thrown at each other so fast that the list is rebuilt every step and the
    springs, far too soft, let them overlap beyond the limit about ten steps on; beside them a
    pair at rest in contact, so that the list and the forces are not empty."""
    sim = Simulation([60.0, 60.0, 60.0], 4, 0)
    material(sim, kn=1e3, ks=1e3, mu=0.5, radius=4.0)
    sim.create(10.0, 30.0, 30.0, 1, 1)
    sim.create(30.0, 30.0, 30.0, 1, 1)
    sim.create(45.0, 10.0, 10.0, 1, 1)
    sim.create(45.0, 17.99, 10.0, 1, 1)
    sim.set_time_step_fraction(0.1)
    dt = sim.time_step()
    v = 0.6 / dt
    sim.scene.spheres.velocity[0] = (v, 0.0, 0.0)
    sim.scene.spheres.velocity[1] = (-v, 0.0, 0.0)
    sim.cycle(2)      # a valid list and some history to keep
    return sim


def test_instability_restores_the_chunk_start_exactly():
    sim = _collision()
    before = [a.copy() for a in _state(sim)]
    builds = []
    rebuild = sim.rebuild_contacts

    def counted():
        builds.append(1)
        rebuild()
    sim.rebuild_contacts = counted
    with pytest.raises(InstabilityError, match="overlap"):
        sim.cycle(200, chunk=200)
    assert len(builds) > 3, "the case should rebuild the list before it fails"
    assert before[7].size and np.any(before[10] > 0.0), "a list and forces to restore"
    _same(_state(sim), before)
    # and the run can go on from there as if nothing had happened (the same failure again)
    sim.rebuild_contacts = rebuild
    twin = _collision()
    for run in (sim, twin):
        with pytest.raises(InstabilityError) as e:
            run.cycle(200, chunk=200)
    assert str(e.value)
    _same(_state(sim), _state(twin))


def test_instability_in_a_later_chunk_keeps_that_chunk_start():
    sim = _collision()
    twin = _collision()
    with pytest.raises(InstabilityError, match="overlap") as e:
        sim.cycle(200, chunk=5)
    kept = sim.scene.cycle
    # the run starts at cycle 2; chunks end on whole multiples of 5 in the cycle count
    assert kept > 5 and kept % 5 == 0
    assert f"kept as it was at cycle {kept}" in str(e.value)
    assert f"at cycle {kept} " not in str(e.value), "the case should fail inside a chunk"
    twin.cycle(kept - 2, chunk=5)
    _same(_state(sim), _state(twin))


def test_checks_see_arrays_changed_in_place():
    """Nothing the checks use is cached across commands: a mass or stiffness changed directly
    in the arrays is seen by the next Cycle."""
    sim = _collision()
    dt = sim.time_step()
    sim.scene.materials.normal_stiffness[1, 1] *= 4.0
    assert sim.time_step() < dt
    sim.scene.spheres.mass[1] = 0.0
    with pytest.raises(Exception, match="no density"):
        sim.cycle(1)


def test_instability_restores_the_lubrication_fields_too():
    """The direct method's pressure fields (the next solves' warm starts) go back to the chunk
    start with the spheres, so a run continued after the error is the run from that state."""
    sim = _collision()
    sim.set_lubrication(1e-9, "direct", grid=8)
    sim.cycle(2)
    work = sim._lub_work.copy()
    assert np.any(work[work.size // 2:] != 0.0), "stored fields to restore"
    with pytest.raises(InstabilityError):
        sim.cycle(200, chunk=200)
    np.testing.assert_array_equal(sim._lub_work, work)
