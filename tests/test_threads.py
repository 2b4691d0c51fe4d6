"""The threaded contact pass (blocks of spheres, one per thread): the same bits as the serial
pass for any number of threads or blocks."""
import copy
import math

import numba
import numpy as np
import pytest

from trubal.engine import simulation as simmod
from trubal.engine.stepper import STAT_KINETIC, STAT_LOOP, STATUS_UNCARRIED, run_steps
from helpers import lattice


def jiggled_fcc(nx=10):
    # 4 nx^3 spheres of a face-centred cubic lattice with a small overlap, set moving
    a = 2.0
    sim = lattice("fcc", nx, a, radius=(a + 0.01) / 2, kn=1e7, ks=1e7, mu=0.3)
    rng = np.random.default_rng(7)
    s = sim.scene.spheres
    s.velocity[:] = rng.normal(0.0, 1e-3, s.velocity.shape)
    s.angular_velocity[:] = rng.normal(0.0, 1e-3, s.angular_velocity.shape)
    sim.set_time_step_fraction(0.05)
    sim.set_damping(0.3, 1.0, 0, 0)
    return sim


def run(sim, threads, steps=30, targets=None):
    sim = copy.deepcopy(sim)
    old = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        sim.cycle(steps, targets)
    finally:
        numba.set_num_threads(old)
    return sim


@pytest.fixture(scope="module")
def scene():
    sim = jiggled_fcc()
    assert sim.scene.spheres.count >= simmod.THREADED_FROM
    return sim


def pairs_across_blocks(sim):
    """How many listed pairs join spheres of two of the threads' blocks (the pairs whose
    shares one thread computes for another's spheres)."""
    bounds = sim._threaded.bounds
    c = sim.scene.contacts
    return int(np.count_nonzero(np.searchsorted(bounds, c.first, side="right")
                                != np.searchsorted(bounds, c.second, side="right")))


def state(sim):
    s, c = sim.scene.spheres, sim.scene.contacts
    return [s.position, s.velocity, s.angular_velocity, s.force, s.moment, c.shear_force,
            c.normal_force, sim.scene.stress]


def two_thread_state(tmp_path):
    """state() of run(scene, 2) in a process of its own with a pool of two threads (numba's
    pool size is fixed at start), for a machine whose pool has only one."""
    import os
    import subprocess
    import sys
    script = tmp_path / "two.py"
    out = tmp_path / "two.npz"
    script.write_text(
        "import sys, numba, numpy as np\n"
        "import test_threads as t\n"
        "assert numba.get_num_threads() == 2\n"
        "two = t.run(t.jiggled_fcc(), 2)\n"
        "assert two._threaded[0].shape[0] == 3, 'not two blocks'\n"
        "np.savez(sys.argv[1], *t.state(two))\n")
    env = dict(os.environ, NUMBA_NUM_THREADS="2",
               PYTHONPATH=os.pathsep.join([os.path.dirname(__file__),
                                           os.path.dirname(os.path.dirname(__file__))]))
    done = subprocess.run([sys.executable, str(script), str(out)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    with np.load(out) as z:
        return [z[f"arr_{k}"] for k in range(len(z.files))]


def test_threaded_pass_is_used_and_independent_of_threads(scene, tmp_path):
    """One thread runs the serial contact pass over the threaded scene's buffers, two run the
    block pass (in a process of their own where this one has a single thread): the same
    bits, step after step."""
    one = run(scene, 1)
    assert one._threaded is not None and one._threaded[0].shape[0] == 2     # one block
    if numba.config.NUMBA_NUM_THREADS >= 2:
        two = run(scene, 2)
        assert two._threaded[0].shape[0] == 3                               # two blocks
        got = state(two)
    else:
        got = two_thread_state(tmp_path)
    for a, b in zip(state(one), got):
        assert np.array_equal(a, b)


def test_threaded_pass_matches_the_serial_pass(scene, monkeypatch):
    """The block pass sums every force, moment and the stress in the serial pass's order,
    so a scene run wholly serial (as below THREADED_FROM) follows the threaded run bit for
    bit, even over steps enough for the packing's chaos to amplify any rounding."""
    threaded = run(scene, 2)
    monkeypatch.setattr(simmod, "THREADED_FROM", 10 ** 9)
    serial = run(scene, 1)
    assert serial._threaded is None
    for a, b in zip(state(threaded), state(serial)):
        assert np.array_equal(a, b)
    # and the lattice's stress is still p = 2 sqrt(2) k delta / a^2 at the start
    first = run(scene, 2, steps=1)
    p = 2.0 * math.sqrt(2.0) * 1e7 * 0.01 / 4.0
    np.testing.assert_allclose(np.diag(first.scene.stress), -p, rtol=2e-3)


@pytest.mark.parametrize("blocks", [3, 5, 16])
def test_any_number_of_blocks_gives_the_serial_bits(scene, blocks, monkeypatch):
    """The block pass splits the spheres one block per thread; more blocks than this machine
    has cores still run (the blocks queue for the threads) and must give the same bits."""
    serial_scene = copy.deepcopy(scene)
    monkeypatch.setattr(simmod, "_thread_count", lambda: blocks)
    split = run(scene, 2, steps=12)
    assert split._threaded[0].shape[0] == blocks + 1
    assert pairs_across_blocks(split) > 0
    monkeypatch.undo()
    monkeypatch.setattr(simmod, "THREADED_FROM", 10 ** 9)
    serial = run(serial_scene, 1, steps=12)
    for a, b in zip(state(split), state(serial)):
        assert np.array_equal(a, b)


def test_hertz_law_with_dashpots_gives_the_serial_bits(scene, monkeypatch):
    """The Hertz-Mindlin law (its properties looked up per contact, in both copies of the
    per-pair body) and the stiffness-proportional dashpots: blocks and serial agree."""
    hertz = copy.deepcopy(scene)
    hertz.set_hertz(5e7, 0.25, 1)
    hertz.set_damping(0.3, 1.0, 1, 0)         # stiffness-proportional only
    threaded = run(hertz, 2, steps=12)
    assert pairs_across_blocks(threaded) > 0 or threaded._threaded.bounds.shape[0] == 2
    monkeypatch.setattr(simmod, "THREADED_FROM", 10 ** 9)
    serial = run(hertz, 1, steps=12)
    assert serial._threaded is None
    assert serial.scene.contacts.normal_force.max() > 0
    for a, b in zip(state(threaded), state(serial)):
        assert np.array_equal(a, b)
    # the Hertz force differs from the linear springs'
    linear = run(scene, 1, steps=12)
    assert not np.allclose(linear.scene.contacts.normal_force, serial.scene.contacts.normal_force)


def test_rolling_resistance_gives_the_serial_bits(scene, monkeypatch):
    """Rolling moments of the pairs between blocks go through the blocks' buffer to both
    spheres: blocks and serial agree, and the moments are there."""
    rolled = copy.deepcopy(scene)
    rolled.set_pair_parameter("rolling_friction", 0.2, 1, 1)
    threaded = run(rolled, 2, steps=12)
    assert pairs_across_blocks(threaded) > 0 or threaded._threaded.bounds.shape[0] == 2
    monkeypatch.setattr(simmod, "THREADED_FROM", 10 ** 9)
    serial = run(rolled, 1, steps=12)
    assert serial._threaded is None
    assert np.abs(serial.scene.contacts.rolling_moment).max() > 0
    for a, b in zip(state(threaded) + [threaded.scene.contacts.history],
                    state(serial) + [serial.scene.contacts.history]):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("dashpot", ["implicit", "ball", "normal", "increment"])
def test_every_dashpot_variant_gives_the_serial_bits(scene, dashpot, monkeypatch):
    """The dashpot law is inlined into both per-pair bodies: each variant, split into three
    blocks, follows the serial pass bit for bit."""
    damped = copy.deepcopy(scene)
    damped.set_damping(0.05, 1.0, 1, 0, dashpot)   # light enough for the explicit ones
    monkeypatch.setattr(simmod, "_thread_count", lambda: 3)
    split = run(damped, 2, steps=12)
    assert split._threaded[0].shape[0] == 4 and pairs_across_blocks(split) > 0
    monkeypatch.undo()
    monkeypatch.setattr(simmod, "THREADED_FROM", 10 ** 9)
    serial = run(damped, 1, steps=12)
    for a, b in zip(state(split), state(serial)):
        assert np.array_equal(a, b)
    undamped = run(scene, 1, steps=12)
    assert not np.array_equal(undamped.scene.spheres.velocity, serial.scene.spheres.velocity)


@pytest.mark.parametrize("dashpot", ["implicit", "normal"])
def test_only_the_implicit_dashpots_carry_contact_counts(scene, dashpot):
    """Each sphere's contacts are counted only for the implicit dashpots, which use them: the
    run plan hands the step loop no counts otherwise (so its passes compile without
    counting), and the loop refuses counts that disagree with the settings instead of
    running without them."""
    sim = copy.deepcopy(scene)
    sim.set_damping(0.05, 1.0, 1, 0, dashpot)
    sim.cycle(3)
    plan = sim._plan
    if dashpot == "normal":
        assert plan.counts is None
        wrong = np.zeros((2, sim.scene.spheres.count), np.int64)
    else:
        # one row holds the last step's counts: the pairs with a normal force, each sphere's
        c = sim.scene.contacts
        on = c.normal_force > 0.0
        n = sim.scene.spheres.count
        touching = np.bincount(c.first[on], minlength=n) + np.bincount(c.second[on],
                                                                       minlength=n)
        assert touching.sum() > n
        assert any(np.array_equal(row, touching) for row in plan.counts)
        wrong = None
    assert run_steps(1, *plan.args[:-1], wrong) == (0, STATUS_UNCARRIED)


two_threads = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,
                                 reason="needs two threads")


def with_effects(scene):
    """The scene with gravity, two held spheres, mass damping and the servo's targets."""
    sim = copy.deepcopy(scene)
    s = sim.scene.spheres
    sim.set_gravity(0.0, 0.0, -0.05 * 1e7 * 0.01 / s.mass[0])   # 5% of a contact's force
    sim.set_fixity([1, 1, 1, 0, 0, 0], 5)
    sim.set_fixity([0, 0, 0, 1, 1, 1], 600)
    sim.set_damping(0.3, 1.0, 0, 1)          # mass-proportional only
    sim.set_servo_gain(1e-6, 1e-3)
    return sim, {"S0": -2e3}


@two_threads
def test_one_parallel_loop_per_run_gives_the_bits_of_one_per_phase(scene, monkeypatch):
    """With a thread for each block, a whole run is one parallel loop whose threads meet at
    barriers (stepper._run_blocks); told there are fewer threads, the same blocks run a
    parallel loop per phase of each step.  Both, and the serial passes, give the same bits,
    with gravity, held spheres, mass damping and the servo switched on."""
    sim, targets = with_effects(scene)
    one_loop = run(sim, 2, steps=40, targets=targets)
    assert one_loop._threaded[0].shape[0] == 3
    monkeypatch.setattr(simmod, "_threads_now", lambda: 1)
    per_phase = run(sim, 2, steps=40, targets=targets)
    monkeypatch.setattr(simmod, "THREADED_FROM", 10 ** 9)
    serial = run(sim, 1, steps=40, targets=targets)
    assert serial._threaded is None
    for a, b, c in zip(state(one_loop), state(per_phase), state(serial)):
        assert np.array_equal(a, b) and np.array_equal(a, c)
    for got in (one_loop, per_phase):
        assert got.scene.cycle == serial.scene.cycle == 40
        assert got.scene.cell.lengths.tolist() == serial.scene.cell.lengths.tolist()
        assert got.scene.time == serial.scene.time
        # the strain since the list was built, which sets when it is built next: counted
        # with each step's own strain rate, which the servo changes every step
        assert (got.scene.contacts.strain_since_build
                == serial.scene.contacts.strain_since_build)
    # the stats too (the kinetic energy is summed per chunk of spheres in blocks, so only
    # its rounding may differ from the serial sum)
    # (the one-loop run did run as one loop: with a thread for each block it is taken)
    assert one_loop.last_loop == "blocks" and per_phase.last_loop == "phases"
    same = [k for k in range(one_loop._plan.stats.shape[0]) if k != STAT_LOOP]
    assert one_loop._plan.stats[same].tolist() == per_phase._plan.stats[same].tolist()
    kinetic = STAT_KINETIC
    for k in same:
        a, b = one_loop._plan.stats[k], serial._plan.stats[k]
        assert a == b or (k == kinetic and abs(a - b) <= 1e-12 * abs(b)), (k, a, b)
    s = serial.scene.spheres
    held = s.storage_index(5)
    assert np.all(s.velocity[held] == scene.scene.spheres.velocity[scene.scene.spheres
                                                                   .storage_index(5)])
    assert serial.scene.cell.strain_rate[0] != 0.0          # the servo acted


@two_threads
def test_no_single_loop_where_openmp_may_start_fewer_threads(scene, monkeypatch):
    """Barriers need every block's thread running at once: told to adapt its team
    (OMP_DYNAMIC) or capped below the blocks (OMP_THREAD_LIMIT), OpenMP might not start them
    all, so the step loop keeps a parallel loop per phase."""
    run(scene, 2, steps=1)              # a parallel loop has run: numba knows its layer
    if numba.threading_layer() != "omp":
        pytest.skip("OpenMP's settings only")
    old = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        monkeypatch.delenv("OMP_DYNAMIC", raising=False)
        monkeypatch.delenv("OMP_THREAD_LIMIT", raising=False)
        assert simmod._threads_now() == 2
        monkeypatch.setenv("OMP_DYNAMIC", "TRUE")
        assert simmod._threads_now() == 0
        monkeypatch.setenv("OMP_DYNAMIC", "false")
        monkeypatch.setenv("OMP_THREAD_LIMIT", "1")
        assert simmod._threads_now() == 0
        monkeypatch.setenv("OMP_THREAD_LIMIT", "8")
        assert simmod._threads_now() == 2
    finally:
        numba.set_num_threads(old)


def _overflowing(sim):
    # a velocity whose kinetic energy overflows: seen only after motion
    sim.scene.spheres.velocity[17] = (1e308, 1e308, 0.0)


def _overlapping(sim):
    # a sphere moved onto its neighbour: seen by the contact pass's largest overlap
    s = sim.scene.spheres
    s.position[40] = s.position[41] + 0.3 * (s.position[40] - s.position[41])


@two_threads
@pytest.mark.parametrize("spoil", [_overflowing, _overlapping])
def test_an_unstable_run_stops_alike_in_one_parallel_loop(scene, spoil, monkeypatch):
    """A run gone wrong mid-chunk: in one parallel loop it stops where the serial run stops,
    with the same complaint, and both go back to the same state."""
    sim = run(scene, 2, steps=3)
    spoil(sim)
    outcome = []
    for serial in (False, True):
        if serial:
            monkeypatch.setattr(simmod, "THREADED_FROM", 10 ** 9)
        got = copy.deepcopy(sim)
        old = numba.get_num_threads()
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        try:
            with pytest.raises(simmod.InstabilityError) as e:
                got.cycle(20)
        finally:
            numba.set_num_threads(old)
        outcome.append((str(e.value), got.scene.cycle, [a.copy() for a in state(got)]))
    assert outcome[0][0] == outcome[1][0] and outcome[0][1] == outcome[1][1]
    for a, b in zip(outcome[0][2], outcome[1][2]):
        assert np.array_equal(a, b, equal_nan=True)


@two_threads
def test_more_threads_than_cores_still_meet(tmp_path):
    """Four threads on a machine of two cores: the barriers' waits yield the CPU, so the run
    ends, with the serial bits (in a process of its own: numba's pool size is fixed at start)."""
    import os
    import subprocess
    import sys
    script = tmp_path / "four.py"
    script.write_text(
        "import copy, numba, numpy as np\n"
        "import test_threads as t\n"
        "from trubal.engine import simulation as simmod\n"
        "assert numba.get_num_threads() == 4\n"
        "scene = t.jiggled_fcc()\n"
        "four = t.run(scene, 4, steps=20)\n"
        "assert four._threaded[0].shape[0] == 5\n"
        "simmod.THREADED_FROM = 10 ** 9\n"
        "serial = t.run(scene, 1, steps=20)\n"
        "assert all(np.array_equal(a, b) for a, b in zip(t.state(four), t.state(serial)))\n"
        "print('same bits')\n")
    env = dict(os.environ, NUMBA_NUM_THREADS="4",
               PYTHONPATH=os.pathsep.join([os.path.dirname(__file__),
                                           os.path.dirname(os.path.dirname(__file__))]))
    done = subprocess.run([sys.executable, str(script)], env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0 and "same bits" in done.stdout, done.stderr[-2000:]


def test_replay_from_the_checkpoint_gives_the_same_bits_in_blocks(scene, monkeypatch):
    """The recovery of an unstable chunk goes back to the last checkpoint and runs the chunks
    since again: in a threaded, sorted scene that replay ends on the very state it left."""
    monkeypatch.setattr(simmod, "REPLAY_STEPS", 7)
    sim = copy.deepcopy(scene)
    old = numba.get_num_threads()
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    try:
        sim.cycle(3)
        sim.cycle(10, chunk=1, resume=True)
        assert sim._threaded is not None
        rec = sim._recovery
        assert 0 < sim.scene.cycle - rec.cycle < 7 and len(rec.log) >= 2
        now = [a.copy() for a in state(sim)]
        sim._recover()
    finally:
        numba.set_num_threads(old)
    assert sim.scene.cycle == 13
    for a, b in zip(now, state(sim)):
        assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("blocks", [2, 3, 4])
def test_threads_share_the_segments_and_spheres_evenly(scene, blocks):
    """Each segment goes to exactly one thread first, the threads' counts within one of each
    other; the sphere blocks are whole CHUNKs, within one CHUNK of each other."""
    from trubal.engine.contact import CHUNK, block_bounds, chunk_share, segment_count
    n = scene.scene.spheres.count
    n_segments = segment_count(n)
    shares = [chunk_share(b, blocks, n_segments) for b in range(blocks)]
    assert shares[0][0] == 0 and shares[-1][1] == n_segments
    assert all(shares[b][1] == shares[b + 1][0] for b in range(blocks - 1))
    sizes = [hi - lo for lo, hi in shares]
    assert max(sizes) - min(sizes) <= 1
    bounds = block_bounds(n, blocks)
    assert bounds[0] == 0 and bounds[-1] == n and np.all(np.diff(bounds) > 0)
    assert np.all(bounds[:-1] % CHUNK == 0)
    assert np.diff(bounds).max() - np.diff(bounds).min() <= CHUNK


def _uniform_start(n, per=3):
    """A list's start array with ``per`` pairs for every sphere."""
    return np.arange(n + 1, dtype=np.int64) * per


@pytest.mark.parametrize("n", [0, 1, 999, 1000, 2999, 3000, 4000, 30000, 10 ** 6])
def test_segment_count_follows_from_the_sphere_count_alone(n):
    """A power of two of segments, at most MAX_SEGMENTS, of whole CHUNKs but the last: one
    below 2 SEGMENT_MIN (no pair reaches across); with as many pairs for every sphere, each
    about SEGMENT_MIN spheres or more."""
    from trubal.engine.contact import (CHUNK, MAX_SEGMENTS, SEGMENT_MIN, block_bounds,
                                       segment_bounds, segment_count)
    b = segment_bounds(_uniform_start(n))
    k = b.shape[0] - 1
    assert k == segment_count(n) and k & (k - 1) == 0 and 1 <= k <= MAX_SEGMENTS
    assert b[0] == 0 and b[-1] == n and np.all(b[:-1] % CHUNK == 0)
    assert (k == 1) == (n < 2 * SEGMENT_MIN)
    if k > 1:
        assert np.diff(b).min() >= SEGMENT_MIN - CHUNK      # (edges rounded to CHUNKs)
    if n >= MAX_SEGMENTS * SEGMENT_MIN:
        assert k == MAX_SEGMENTS
    # as many pairs for every sphere: the spheres shared evenly, to a CHUNK (a tie between
    # two edges goes to the first); no pairs at all: exactly evenly
    even = block_bounds(n, k)
    assert np.abs(b - even).max() <= CHUNK
    assert np.array_equal(segment_bounds(np.zeros(n + 1, np.int64)), even)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_segments_share_the_pairs_most_evenly(seed):
    """Each inner edge is the CHUNK edge whose pair count lies nearest to its share of the
    list (found here by brute force over every CHUNK edge), for lists with uneven counts of
    pairs per sphere; the segments depend on the list alone."""
    from trubal.engine.contact import CHUNK, segment_bounds, segment_count
    rng = np.random.default_rng(seed)
    n = 4000 + 37 * seed
    per = rng.integers(0, 8, n)
    per[: n // 3] *= 3              # the first third holds most of the pairs
    start = np.concatenate([[0], np.cumsum(per)]).astype(np.int64)
    b = segment_bounds(start)
    k = segment_count(n)
    assert b.shape[0] == k + 1 and b[0] == 0 and b[-1] == n
    assert np.all(np.diff(b) >= 0) and np.all(b[:-1] % CHUNK == 0)
    edges = np.arange(0, n, CHUNK)
    for g in range(1, k):
        target = g * start[n] / k
        best = np.abs(start[edges] - target).min()
        assert abs(start[b[g]] - target) == best
    pairs = np.diff(start[b])
    assert pairs.max() - pairs.min() <= 2 * per.max() * CHUNK
    # spheres shared evenly would leave the first segment far more pairs than the last
    even = np.diff(start[np.linspace(0, n, k + 1).astype(int)])
    assert even[0] > 1.5 * even[-1] and pairs[0] < 1.2 * pairs[-1]
    assert np.array_equal(segment_bounds(start.copy()), b)


def test_cross_rows_are_the_pairs_reaching_into_a_later_segment(scene):
    """The rows the threads keep are for the pairs whose second sphere lies in a later
    segment than their first, and no other (in space order a few in ten of the list),
    numbered in list order, each listed under its second sphere."""
    from trubal.engine.contact import cross_rows, segment_bounds
    sim = copy.deepcopy(scene)
    sim.sort_spheres()
    sim.rebuild_contacts()
    c, n = sim.scene.contacts, sim.scene.spheres.count
    b = segment_bounds(c.start)
    g1 = np.searchsorted(b, c.first, side="right") - 1
    g2 = np.searchsorted(b, c.second, side="right") - 1
    assert np.all(g2 >= g1)
    cross = np.flatnonzero(g2 > g1)          # the cross pairs, in list order: row k is cross[k]
    assert 0.0 < cross.shape[0] / c.first.shape[0] < 0.5
    rows_before, incoming_start, incoming = cross_rows(n, c.first, c.second, b)
    assert rows_before.tolist() == [int(np.count_nonzero(g1[cross] < g)) for g in
                                    range(b.shape[0])]
    for i in range(n):
        rows = incoming[incoming_start[i]:incoming_start[i + 1]]
        assert np.all(np.diff(rows) > 0)
        assert np.array_equal(cross[rows], cross[c.second[cross] == i])
