"""Cycle in many small commands or one large one gives the same numbers, and a run that goes
unstable leaves the state exactly as it was at the start of the chunk, by a replay from a
checkpoint up to REPLAY_STEPS steps back (the per-Cycle set-up of
docs/performance.md keeps its checks and checkpoint in compiled helpers, reused buffers and
cached parses; these tests hold it to the old results)."""
import copy
import inspect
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
    with pytest.raises(Exception, match="zero mass although their density is set"):
        sim.cycle(1)


def test_instability_restores_the_lubrication_fields_too():
    """The direct method's pressure fields (the next solves' warm starts) go back to the chunk
    start with the spheres, so a run continued after the error is the run from that state."""
    sim = _collision()
    sim.set_lubrication(1e-9, "direct", grid=8)
    sim.cycle(2)
    work = sim.fluid.work.copy()
    assert np.any(work[work.size // 2:] != 0.0), "stored fields to restore"
    with pytest.raises(InstabilityError):
        sim.cycle(200, chunk=200)
    np.testing.assert_array_equal(sim.fluid.work, work)


def test_unstable_c1_after_many_goes_back_to_that_command_start(monkeypatch):
    """`c 1` given again and again keeps one checkpoint for REPLAY_STEPS steps; the failing
    step still goes back exactly to its own start, by a replay from the checkpoint across the
    list rebuilds in between (here a checkpoint every 5 steps, a rebuild every step)."""
    from trubal.engine import simulation
    monkeypatch.setattr(simulation, "REPLAY_STEPS", 5)
    sim = _collision()
    copies = []
    take = sim._checkpoint

    def counted():
        copies.append(sim.scene.cycle)
        return take()
    sim._checkpoint = counted
    with pytest.raises(InstabilityError, match="overlap") as e:
        for _ in range(200):
            start = sim.scene.cycle
            sim.cycle(1, resume=True)
    kept = sim.scene.cycle
    assert kept == start
    assert f"kept as it was at cycle {kept}" in str(e.value)
    assert kept - copies[-1] >= 1 and len(copies) < kept - 2, \
        "the case should replay steps and copy fewer checkpoints than commands"
    twin = _collision()
    twin.cycle(kept - 2)
    _same(_state(sim), _state(twin))


def test_unstable_step_of_a_run_in_one_step_chunks_replays_to_its_start(monkeypatch):
    from trubal.engine import simulation
    monkeypatch.setattr(simulation, "REPLAY_STEPS", 4)
    sim = _collision()
    sim.set_lubrication(1e-9, "direct", grid=8)
    twin = _collision()
    twin.set_lubrication(1e-9, "direct", grid=8)
    with pytest.raises(InstabilityError) as e:
        sim.cycle(200, chunk=1)
    kept = sim.scene.cycle
    # (an overlap shows in the forces at the failing step's start, before anything moves)
    assert f"at cycle {kept} " in str(e.value), "kept: the start of the failing step"
    assert kept % 4 != 2, "the case should fail some steps after a checkpoint"
    twin.cycle(kept - 2)
    _same(_state(sim), _state(twin))
    np.testing.assert_array_equal(sim.fluid.work, twin.fluid.work)
    # and the run goes on from there as the twin does
    for run in (sim, twin):
        with pytest.raises(InstabilityError):
            run.cycle(200, chunk=1)
    _same(_state(sim), _state(twin))


def test_session_continues_only_a_cycle_left_untouched(monkeypatch):
    """The session tells the engine a Cycle continues the last one (skipping its checks)
    only when no command that can change the problem came between."""
    s = _session()
    told = []
    cycle = s.sim.cycle

    def recorded(*args, **kw):
        told.append(inspect.signature(cycle).bind(*args, **kw).arguments.get("resume", False))
        return cycle(*args, **kw)
    monkeypatch.setattr(s.sim, "cycle", recorded)
    for line in ("c 1", "c 1", "pr s", "c 1", "zero", "c 1", "no 4e8 1 1", "c 1",
                 "c 1 s0=-5e4", "c 1 s0=-5e4"):
        s.execute(line)
    assert told == [False, True, True, False, False, True, True]


def test_a_changed_stiffness_between_cycles_is_seen():
    a = _session()
    b = copy.deepcopy(a.sim)
    for line in ("c 5", "no 4e8 1 1", "c 5"):
        a.execute(line)
    b.cycle(5)
    b.set_normal_stiffness(4e8, 1, 1)
    b.cycle(5)
    _same(_state(a.sim), _state(b))


def test_a_continued_cycle_keeps_its_plan_only_for_the_same_targets():
    s = _session()
    s.execute("c 1 s0=-5e4")
    plan = s.sim._plan
    s.execute("c 1 s0=-5e4")
    assert s.sim._plan is plan
    s.execute("c 1 s0=-6e4")
    assert s.sim._plan is not plan


def test_the_plan_calls_the_overload_numbas_dispatcher_would(monkeypatch):
    """A plan types run_steps' arguments once and calls that compiled function directly: it
    must be the very overload the dispatcher picks for them (also after the arguments change
    kind: lubrication switched on), and give the dispatcher's bits."""
    from trubal.engine import simulation as engine
    from trubal.engine.stepper import run_steps

    def dispatchers_own(plan):
        sig = tuple(run_steps.typeof_pyval(a) for a in (0,) + plan.args)
        return run_steps.overloads[sig].entry_point

    s = _session()
    twin = copy.deepcopy(s.sim)
    s.execute("c 3 s0=-5e4")
    plan = s.sim._plan
    assert plan.entry is not run_steps and plan.entry is dispatchers_own(plan)
    for _ in range(20):
        s.execute("c 1 s0=-5e4")
    s.execute("visc 1e-3 method closed")
    s.execute("c 2 s0=-5e4")
    lubricated = s.sim._plan
    assert lubricated.lubrication is not None
    assert lubricated.entry is dispatchers_own(lubricated) and lubricated.entry is not plan.entry
    # the same run, every call through the dispatcher
    monkeypatch.setattr(engine, "_step_entry", lambda args, called: run_steps)
    twin.cycle(3, {"S0": -5e4})
    for _ in range(20):
        twin.cycle(1, {"S0": -5e4}, resume=True)
    twin.set_lubrication(1e-3, "closed")
    twin.cycle(2, {"S0": -5e4})
    assert twin._plan.entry is run_steps
    _same(_state(s.sim), _state(twin))


def test_a_whole_float_count_runs_as_its_integer_and_others_are_refused():
    """The count goes to the compiled loop as an integer (its entry is typed for one)."""
    from trubal.engine.simulation import EngineError
    a = _session()
    b = copy.deepcopy(a.sim)
    a.sim.cycle(7)
    b.cycle(7.0)
    _same(_state(a.sim), _state(b))
    before = _state(b)
    before = [x.copy() for x in before]
    for bad in (2.5, -1, float("nan")):
        with pytest.raises(EngineError, match="whole number"):
            b.cycle(bad)
    _same(before, _state(b))
