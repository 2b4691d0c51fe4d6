"""engine/sync.py: atomic counting and the barrier the threaded step loop meets at."""
import numba
import numpy as np
import pytest

from trubal.engine.sync import N_BARRIER, atomic_add, atomic_load, atomic_store, barrier

threads = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two threads")


@numba.njit(parallel=True)
def _tickets(counter, parts, each, got):
    # each thread draws numbered tickets from one counter
    for t in numba.prange(parts):
        for k in range(each):
            got[t * each + k] = atomic_add(counter, 0, 1)


@numba.njit(parallel=True)
def _rounds(sync, parties, rounds, board, wrong):
    # each round one thread writes the round's number, all meet, all must read it, all meet
    for t in numba.prange(parties):
        for r in range(rounds):
            if t == r % parties:
                board[0] = r
            barrier(sync, parties)
            if board[0] != r:
                wrong[t] += 1
            barrier(sync, parties)


@numba.njit
def _publish(cell):
    atomic_store(cell, 1, 7)
    return atomic_load(cell, 1), atomic_add(cell, 1, -2), cell[1]


def test_store_load_and_add_on_one_thread():
    cell = np.zeros(2, np.int64)
    assert _publish(cell) == (7, 7, 5)


@threads
def test_atomic_add_hands_out_each_ticket_once():
    """Two threads drawing at once: every number 0 .. 399,999 drawn exactly once (a plain
    read, add and write, timed here, handed out 200,000 numbers twice)."""
    counter = np.zeros(1, np.int64)
    got = np.zeros(400_000, np.int64)
    _tickets(counter, 2, 200_000, got)
    assert counter[0] == 400_000
    assert np.array_equal(np.sort(got), np.arange(400_000))


@threads
@pytest.mark.parametrize("parties", [2])
def test_everything_before_a_barrier_is_seen_after_it(parties):
    sync = np.zeros(N_BARRIER, np.int64)
    board = np.zeros(1, np.int64)
    wrong = np.zeros(parties, np.int64)
    _rounds(sync, parties, 20_000, board, wrong)
    assert wrong.tolist() == [0] * parties
    assert sync[0] == 0 and sync[1] == 2 * 20_000     # no arrival left over, every round ran


def _spinner():
    from trubal.engine.sync import _spin_pause

    def spin(n):
        for _ in range(n):
            _spin_pause()
        return n
    return numba.njit(spin)


@pytest.mark.parametrize("hint", ["machine", None])
def test_the_spin_wait_compiles_with_and_without_the_cpu_hint(monkeypatch, hint):
    """The wait loop's hint is the machine's own where LLVM names one (x86 PAUSE), and
    nothing elsewhere: an x86 intrinsic in the code would not compile for an ARM machine."""
    import platform

    from trubal.engine import sync
    if hint is None:
        monkeypatch.setattr(sync, "SPIN_HINT", None)
    spin = _spinner()
    assert spin(3) == 3
    asm = spin.inspect_asm(spin.signatures[0])
    x86 = platform.machine().lower() in ("x86_64", "amd64")
    assert ("pause" in asm) == (x86 and hint is not None)
