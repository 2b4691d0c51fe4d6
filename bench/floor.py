"""The floor per pair on this CPU: `python -m bench floor`.

What a listed pair and a touching contact of the linear law must do, against what this core can
do, measured here:

- the core's ceilings, each by a small compiled loop: fused multiply-adds per ns (scalar and as
  numba vectorises them), square roots and divisions per ns, and read bandwidth from a working
  set the size of L1, L2, L3 and main memory;
- the work per pair, counted from the source (engine/laws/, engine/periodic.py and the contact
  pass in engine/contact.py; `WORK` below, each line naming what it counts);
- trubal's own time per listed pair and per contact: the lean 3,000- and 24,000-sphere scenes
  of `bench perf` on one thread (bench/results/), with the pairs and contacts counted in them.

It prints the floor of each resource (arithmetic scalar and vectorised, the square roots and
divisions, bytes from the cache level the scene lives in) beside trubal's ns, and the time of
one contact's longest chain of dependent operations (`CRITICAL_PATH`): what a contact costs
when nothing of the next one overlaps it.  It writes
bench/results/floor.json.  docs/performance.md, "The floor", reads it.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numba as nb
import numpy as np

from trubal.engine.contact import add_pair_force, pair_contact

RESULTS = Path(__file__).resolve().parent / "results"

# Work per listed pair and per touching contact (linear law, explicit normal dashpot off, as
# the lean scene), counted from the source; a flop is one add, multiply or compare, an FMA two.
WORK = {
    "listed pair (every pair in the list, touching or not)": {
        "flops": 14,     # branch vector (3 subtractions, ~6 image tests), d.d (5), the reach test
        "sqrt": 0, "div": 0,
        "bytes": 8 + 24 + 8 + 1,   # j's index, j's centre, j's radius, j's surface type
    },
    "contact (touching pair, added to the above)": {
        # distance and unit normal (4); centre velocity with the strain field (10); contact
        # point velocity (21); normal and tangential parts (11); the carried shear force
        # turned into the plane (28); spring increment and Coulomb test (17); total force
        # (6); tangential part, n x Ft and both moments (26); sums into i and j (12) and the
        # six stress sums (12)
        "flops": 4 + 10 + 21 + 11 + 28 + 17 + 6 + 26 + 12 + 12,
        "sqrt": 1, "div": 2,       # |d|; 1/|d| for n and the plane-turn ratio
        # j's velocity and spin (48), the history read and written (5 columns: 80), j's force
        # and moment read and written (96)
        "bytes": 48 + 80 + 96,
    },
}

# The longest chain of dependent operations in a sticking contact, counted from the same
# source: the branch vector, |d|^2, the square root, 1/|d| and n (5 simple operations, a
# square root, a division); then the carried shear force turned into the plane (13 and a
# division), the spring increment and |s|^2 (4), the total force, its tangential part, n x Ft,
# the moment and its sum into j (9); the relative velocity and the Coulomb test run beside it.
# In units of the measured chains: a multiply and an add; a square root, a division and an add.
CRITICAL_PATH = {"mul_add_steps": 16, "sqrt_div_steps": 1.5}


@nb.njit(cache=True, fastmath={"contract"})
def _fma_vector(a, out, reps):
    # one chain of 32 multiply-adds per element, the elements independent: LLVM vectorises
    # the loop over them and fuses each pair into an FMA
    for _ in range(reps):
        for k in range(a.size):
            y = a[k]
            for _ in range(32):
                y = y * 0.999 + 1e-3
            out[k] = y
    return out.sum()


@nb.njit(cache=True)
def _chain_mul_add(reps, c, d):
    # one dependent chain: each step waits for the last (a multiply, then an add); c and d
    # come in as arguments so that the compiler cannot sum the recurrence itself
    y = 1.0
    for _ in range(reps):
        y = y * c + d
    return y


@nb.njit(cache=True, error_model="numpy")
def _chain_sqrt_div(reps):
    # one dependent chain of a square root, a division and an add
    y = 2.0
    for _ in range(reps):
        y = 1.0 + 1.0 / np.sqrt(y)
    return y


@nb.njit(cache=True)
def _fma_scalar(reps):
    # eight independent scalar chains (enough to fill the pipes, too few to vectorise)
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 1.0
    for _ in range(reps):
        a0 = a0 * 0.999 + 1e-3
        a1 = a1 * 0.999 + 2e-3
        a2 = a2 * 0.999 + 3e-3
        a3 = a3 * 0.999 + 4e-3
        a4 = a4 * 0.999 + 5e-3
        a5 = a5 * 0.999 + 6e-3
        a6 = a6 * 0.999 + 7e-3
        a7 = a7 * 0.999 + 8e-3
    return a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7


@nb.njit(cache=True, error_model="numpy")
def _sqrt_div(x, reps):
    # independent square roots and divisions, one of each per element
    t = 0.0
    for _ in range(reps):
        for k in range(x.size):
            t += 1.0 / np.sqrt(x[k])
    return t


@nb.njit(cache=True, fastmath=True)
def _read(a, reps):
    t = 0.0
    for _ in range(reps):
        t += a.sum()
    return t


def _best(f, *args, n=5):
    f(*args)
    best = 1e9
    for _ in range(n):
        t0 = time.perf_counter()
        f(*args)
        best = min(best, time.perf_counter() - t0)
    return best


def ceilings():
    out = {}
    a = np.random.default_rng(1).random(256)
    reps = 20_000
    out["flops_per_ns_vector"] = (2 * 32 * a.size * reps
                                  / _best(_fma_vector, a, np.empty_like(a), reps) / 1e9)
    reps = 50_000_000
    out["flops_per_ns_scalar"] = 2 * 8 * reps / _best(_fma_scalar, reps) / 1e9
    out["ns_per_dependent_mul_add"] = _best(_chain_mul_add, reps, 0.999, 1e-3) / reps * 1e9
    out["ns_per_dependent_sqrt_div_add"] = _best(_chain_sqrt_div, reps // 5) / (reps // 5) * 1e9
    x = 1.0 + np.random.default_rng(2).random(4096)
    reps = 5_000
    out["sqrt_div_per_ns"] = x.size * reps / _best(_sqrt_div, x, reps) / 1e9
    for label, size in (("L1", 16 << 10), ("L2", 256 << 10), ("L3", 8 << 20),
                        ("memory", 512 << 20)):
        arr = np.ones(size // 8)
        reps = max(1, (4 << 30) // size)
        out[f"bytes_per_ns_{label}"] = size * reps / _best(_read, arr, reps, n=3) / 1e9
    return out


def trubal_per_pair(threads=1):
    """ns per listed pair and per contact of the lean scenes (bench perf's), one thread; the
    whole step (motion, about 6% of it, included)."""
    import copy

    from .performance import compacted, measure, settled
    base = compacted(3000)
    rows = []
    for name, sim in (("3000", base), ("24000", settled(base, 2))):
        sim = copy.deepcopy(sim)
        sim.set_damping(0.0, 0.0, 1, 1)
        nb.set_num_threads(threads)
        try:
            # best of three: one window on this shared machine can run 30% slow
            per = min(measure(sim, steps=2000 if name == "3000" else 300, warm=200)[0]
                      for _ in range(3))
        finally:
            nb.set_num_threads(nb.config.NUMBA_NUM_THREADS)
        c = sim.scene.contacts
        n = sim.scene.spheres.count
        listed = c.first.shape[0]
        touching = int(np.count_nonzero(c.normal_force))
        rows.append({"scene": name, "N": n, "ns_per_particle_step": per * 1e9,
                     "listed_per_sphere": listed / n, "contacts_per_sphere": touching / n,
                     "ns_per_listed_pair": per * 1e9 * n / listed,
                     "ns_per_contact": per * 1e9 * n / touching})
    return rows


@nb.njit(error_model="numpy", _nrt=False)
def _one_at_a_time(pos, vel, angvel, radius, st, first, second, h, kl, mass, cp, lengths,
                   shs, sr, dt, force):
    """The law over a list of touching pairs, each contact summed into force at once."""
    for p in range(np.uint64(0), np.uint64(first.shape[0])):
        out = pair_contact(p, pos, vel, angvel, radius, st, first, second, h, kl, 0.0, 0,
                           mass, cp, lengths, shs, sr, dt)
        add_pair_force(force, first[p], second[p], out[1], out[2], out[3])
    return force[0, 0]


@nb.njit(error_model="numpy", _nrt=False)
def _two_at_a_time(pos, vel, angvel, radius, st, first, second, h, kl, mass, cp, lengths,
                   shs, sr, dt, force):
    """The same, two contacts an iteration, both computed before either is summed: does the
    core overlap two contacts when the code puts them side by side?"""
    for q in range(np.uint64(0), np.uint64(first.shape[0] // 2)):
        p = q * np.uint64(2)
        a = pair_contact(p, pos, vel, angvel, radius, st, first, second, h, kl, 0.0, 0,
                         mass, cp, lengths, shs, sr, dt)
        b = pair_contact(p + np.uint64(1), pos, vel, angvel, radius, st, first, second, h, kl,
                         0.0, 0, mass, cp, lengths, shs, sr, dt)
        add_pair_force(force, first[p], second[p], a[1], a[2], a[3])
        add_pair_force(force, first[p + 1], second[p + 1], b[1], b[2], b[3])
    return force[0, 0]


def pass_variants(name="3000"):
    """ns per contact of the serial contact pass on the lean scene's list, on the list cut to
    its touching pairs, and of the law one and two contacts per iteration (best of 5 x 200
    calls, one thread)."""
    import copy

    from trubal.engine import laws
    from trubal.engine.contact import block_buffers, contact_pass, result_columns
    from .performance import compacted, settled
    base = compacted(3000)
    sim = copy.deepcopy(base if name == "3000" else settled(base, 2))
    sim.scene.contacts.valid = False
    sim.set_damping(0.0, 0.0, 1, 1)
    nb.set_num_threads(1)
    try:
        sim.cycle(300, {"S0": -1e5})
    finally:
        nb.set_num_threads(nb.config.NUMBA_NUM_THREADS)
    sc = sim.scene
    s, c, cell = sc.spheres, sc.contacts, sc.cell
    kl = laws.kernel_laws(sc.materials.tables, None)
    n = s.count
    touch = c.normal_force != 0.0
    touching = int(touch.sum())

    def timed(call, reps=200):
        call()
        best = 1e9
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(reps):
                call()
            best = min(best, (time.perf_counter() - t0) / reps)
        return best * 1e9 / touching

    def whole(first, second, history):
        h = history.copy()
        force, moment, stress = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((3, 3))
        start = np.searchsorted(first, np.arange(n + 1))
        # the rows of the pairs between segments, made once as a run makes them at a rebuild
        # (contact_pass without them would make them at every call)
        rows = block_buffers(start, first, second, 1, result_columns(False))
        return lambda: contact_pass(s.position, s.velocity, s.angular_velocity, s.radius,
                                    s.surface_type, start, first, second, h, kl, 0.0, 0, s.mass,
                                    None, None, cell.lengths, cell.shear_step,
                                    cell.strain_rate, 1e-3, force, moment, stress, rows)

    only = [np.ascontiguousarray(a[touch]) for a in (c.first, c.second, c.history)]
    out = {"full list": timed(whole(c.first, c.second, c.history)),
           "touching pairs only": timed(whole(*only))}
    for step, law in ((1, _one_at_a_time), (2, _two_at_a_time)) * 2:
        h = only[2].copy()
        force = np.zeros((n, 3))
        t = timed(lambda: law(s.position, s.velocity, s.angular_velocity,
                                       s.radius, s.surface_type, only[0], only[1], h, kl,
                                       s.mass, None, cell.lengths,
                                       cell.shear_step, cell.strain_rate, 1e-3, force))
        key = f"law, {step} contact(s) an iteration"
        out[key] = min(out.get(key, t), t)
    return out


def floor(ceil, listed_per_contact, level):
    """ns per contact of each resource alone, the listed pairs that do not touch included."""
    lp, ct = WORK["listed pair (every pair in the list, touching or not)"], \
        WORK["contact (touching pair, added to the above)"]
    flops = ct["flops"] + lp["flops"] * listed_per_contact
    nbytes = ct["bytes"] + lp["bytes"] * listed_per_contact
    return {"flops_per_contact": flops, "bytes_per_contact": nbytes,
            "arithmetic, scalar": flops / ceil["flops_per_ns_scalar"],
            "arithmetic, vectorised": flops / ceil["flops_per_ns_vector"],
            "square roots and divisions": (ct["sqrt"] + ct["div"]) / 2 / ceil["sqrt_div_per_ns"],
            f"bytes from {level}": nbytes / ceil[f"bytes_per_ns_{level}"],
            "one contact's dependent chain": (
                CRITICAL_PATH["mul_add_steps"] * ceil["ns_per_dependent_mul_add"]
                + CRITICAL_PATH["sqrt_div_steps"] * ceil["ns_per_dependent_sqrt_div_add"])}


def main():
    ceil = ceilings()
    print("== this core's ceilings (one thread)")
    for k, v in ceil.items():
        print(f"  {k:24s} {v:8.2f}")
    print("== trubal, lean scenes, one thread")
    rows = trubal_per_pair()
    for r in rows:
        print(f"  N = {r['N']:6d}: {r['ns_per_particle_step']:6.1f} ns per particle-step, "
              f"{r['listed_per_sphere']:.2f} listed / {r['contacts_per_sphere']:.2f} touching "
              f"per sphere: {r['ns_per_listed_pair']:5.1f} ns per listed pair, "
              f"{r['ns_per_contact']:5.1f} ns per contact")
    out = {"ceilings": ceil, "work": WORK, "trubal": rows, "floors": {}}
    for r in rows:
        level = "L2" if r["N"] <= 3000 else "L3"
        f = floor(ceil, r["listed_per_sphere"] / r["contacts_per_sphere"], level)
        out["floors"][r["scene"]] = f
        print(f"== floor per contact, N = {r['N']} ({f['flops_per_contact']:.0f} flops, "
              f"{f['bytes_per_contact']:.0f} bytes, the listed pairs that do not touch "
              f"included)")
        for k, v in f.items():
            if k.endswith("contact"):
                continue
            print(f"  {k:28s} {v:6.1f} ns")
        print(f"  {'trubal (whole step)':28s} {r['ns_per_contact']:6.1f} ns")
    out["pass_variants"] = {}
    for name in ("3000", "24000"):
        v = pass_variants(name)
        out["pass_variants"][name] = v
        print(f"== the contact pass, N = {name}, ns per contact (one thread)")
        for k, t in v.items():
            print(f"  {k:34s} {t:6.1f}")
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "floor.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
