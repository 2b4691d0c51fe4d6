"""Performance figures (issue: performance): throughput against N, the thesis's triaxial deck
through `trubal run` beside the internal scene, cost of each effect, the per-Cycle overhead,
and start-up time.  `python -m bench perf [--large]`.

Scenes: the dense periodic assembly of the thesis (radii 10 and 15 in number ratio 2:1,
kn = ks = 2e8, friction 0.3, compacted under servo to a mean stress of 1e5); 300 and 3,000
spheres are compacted from a random gas, larger ones are periodic tilings of the 3,000-sphere
cell (same solid fraction and contacts; tiling keeps neighbours close in memory, a best case for
caches), settled for 1000 cycles under the servo.  Scenes are kept in bench/results/ so a
second run skips compaction and settling.  Each measurement runs at least 500 cycles, so that
the list rebuilds fall in it at their steady rate.
"""
from __future__ import annotations

import copy
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


def _kept(name, make):
    """The scene bench/results/<name>.sav, made by make() and saved the first time."""
    from trubal.engine.simulation import Simulation
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.sav"
    if path.exists():
        try:
            sim = Simulation.from_snapshot(str(path))[0]
            # the list is built again with the present settings (the skin), not the saved ones
            sim.scene.contacts.valid = False
            return sim
        except Exception:
            pass
    sim = make()
    sim.save(str(path))
    return sim


def compacted(n):
    from .__main__ import dense_scene
    return _kept(f"scene_{n}", lambda: dense_scene(n))


def tiled(base, k):
    """k x k x k periodic copies of a scene (contact history starts afresh)."""
    from trubal.engine.simulation import Simulation
    sc = base.scene
    L = sc.cell.lengths
    n = sc.spheres.count
    sim = Simulation(L * k, n * k ** 3, 0)
    sim.scene.materials = copy.deepcopy(sc.materials)
    sim.scene.damping = copy.deepcopy(sc.damping)
    sim.scene.servo = copy.deepcopy(sc.servo)
    sim.scene.time_step_fraction = sc.time_step_fraction
    shifts = np.array([[a, b, c] for a in range(k) for b in range(k) for c in range(k)], float) * L
    s = sc.spheres
    pos = (s.position[None, :, :] + shifts[:, None, :]).reshape(-1, 3)
    t = sim.scene.spheres
    for name in ("velocity", "angular_velocity", "rotation", "radius", "mass", "inertia",
                 "size_type", "surface_type", "fixity", "force", "moment"):
        a = getattr(s, name)
        setattr(t, name, np.concatenate([a] * k ** 3))
    t.position = pos
    return sim


SETTLE = 1000      # cycles a tiled scene runs before it is timed (and kept)


def settled(base, k):
    """tiled(base, k) after SETTLE cycles under the servo, kept in bench/results/.  A fresh
    tiling starts every contact without its shear force; the first few hundred cycles then
    relax it (more list rebuilds, slower steps), which is no steady state to time."""
    def make():
        sim = tiled(base, k)
        sim.cycle(SETTLE, {"S0": -1e5})
        return sim
    return _kept(f"scene_3000x{k}", make)


def _steps_for(n):
    # long enough to hold the list rebuilds at their steady rate (one every few hundred
    # cycles in these scenes), so a rebuild more or less in the window moves little
    return max(500, int(6e6 / n))


def measure(sim, steps=None, targets=None, warm=50):
    """Wall seconds per particle-step of `steps` cycles after `warm` cycles of warm-up."""
    targets = targets if targets is not None else {"S0": -1e5}
    sim.cycle(warm, targets)
    steps = steps or _steps_for(sim.scene.spheres.count)
    t0 = time.perf_counter()
    sim.cycle(steps, targets)
    wall = time.perf_counter() - t0
    return wall / (steps * sim.scene.spheres.count), steps / wall


def nbytes_per_sphere(sim):
    s, c = sim.scene.spheres, sim.scene.contacts
    total = sum(getattr(s, f).nbytes for f in vars(s)) + sum(
        v.nbytes for v in vars(c).values() if hasattr(v, "nbytes"))
    return total / s.count


def throughput(large=False):
    base3k = compacted(3000)
    scenes = [("300", compacted(300)), ("3000", base3k)]
    for k in ((2, 3) if not large else (2, 3, 4, 5)):
        scenes.append((f"3000x{k}^3", settled(base3k, k)))
    import numba
    from trubal.engine.simulation import THREADED_FROM
    rows = []
    print(f"{'scene':>12s} {'N':>8s} {'threads':>7s} {'cycles/s':>10s} {'p-steps/s':>12s} "
          f"{'ns/p-step':>10s} {'B/sphere':>9s} {'contacts/sphere':>16s}")
    most = numba.config.NUMBA_NUM_THREADS
    for name, base in scenes:
        n = base.scene.spheres.count
        for threads in ([1, min(2, most)] if n >= THREADED_FROM and most > 1 else [1]):
            sim = copy.deepcopy(base)
            numba.set_num_threads(threads)
            try:
                per, cps = measure(sim)
            finally:
                numba.set_num_threads(most)
            m = sim.measure()
            rows.append({"scene": name, "N": n, "threads": threads, "cycles_per_s":
                         round(cps, 1), "particle_steps_per_s": round(1 / per),
                         "ns_per_particle_step": round(per * 1e9, 1),
                         "bytes_per_sphere": round(nbytes_per_sphere(sim)),
                         "contacts_per_sphere": round(m["contacts"] / n, 2)})
            r = rows[-1]
            print(f"{name:>12s} {n:8d} {threads:7d} {r['cycles_per_s']:10.1f} "
                  f"{r['particle_steps_per_s']:12d} {r['ns_per_particle_step']:10.1f} "
                  f"{r['bytes_per_sphere']:9d} {r['contacts_per_sphere']:16.2f}")
    one = [r for r in rows if r["threads"] == 1]
    ns = np.array([r["N"] for r in one], float)
    t = np.array([r["ns_per_particle_step"] * r["N"] for r in one])
    expo = float(np.polyfit(np.log(ns), np.log(t), 1)[0])
    print(f"time per step ~ N^{expo:.3f} (goal <= 1.05)")
    return rows, expo


def effect_costs():
    """ns per particle-step of the 3,000-sphere scene with one effect switched on at a time."""
    base = compacted(3000)
    base.set_damping(0.0, 0.0, 1, 1)

    def variant(name):
        sim = copy.deepcopy(base)
        if name == "mass damping":
            sim.set_damping(0.5, 0.25, 0, 1)
        elif name == "stiffness damping":
            sim.set_damping(0.5, 0.25, 1, 0)
        elif name == "gravity":
            sim.scene.gravity[:] = [0.0, 0.0, -1e-3]
        elif name == "fixity (one sphere)":
            sim.scene.spheres.fixity[0, :] = 1
        elif name.startswith("lubrication"):
            method = name.split()[-1]
            sim.set_lubrication(1.0, method)
        elif name == "hertz":
            # a shear modulus whose Hertz stiffness at this stress is near the linear 2e8
            sim.set_hertz(2e7, 0.2, 1)
            sim.set_hertz(2e7, 0.2, 2)
        return sim

    names = ["lean", "mass damping", "stiffness damping", "gravity", "fixity (one sphere)",
             "hertz", "lubrication closed", "lubrication database"]
    import numba
    most = numba.get_num_threads()
    numba.set_num_threads(1)          # one core, as the throughput figures (lubrication would
    try:                              # otherwise run part of its pass on a second thread)
        # the lean scene is timed first and last, its faster run taken as the base
        times = {}
        for name in ["lean"] + names[1:] + ["lean"]:
            try:
                sim = variant(name)
            except (AttributeError, TypeError) as e:
                print(f"  {name:24s} not measured ({e})")
                continue
            # (after 500 cycles: an effect that changes the forces, Hertz above all, first
            # lets the packing settle to them, which is not the effect's cost per step)
            per, _ = measure(sim, steps=300, warm=500)
            times[name] = min(times.get(name, per), per)
    finally:
        numba.set_num_threads(most)
    lean = times["lean"] * 1e9
    rows = []
    for name in names:
        if name not in times:
            continue
        ns = times[name] * 1e9
        rows.append({"effect": name, "ns_per_particle_step": round(ns, 1),
                     "extra_ns": round(ns - lean, 1)})
        print(f"  {name:24s} {ns:8.1f} ns/p-step  ({ns - lean:+.1f} over lean)")
    return rows


def cycle_overhead(passes=3):
    """`c 1` given 1000 times against `c 1000` once, through the command interpreter; the
    two alternate, and each keeps its best of ``passes`` (a single pass of either can lose a
    few percent to whatever else the machine does)."""
    from trubal.session import Session
    import io
    sim = compacted(300)
    s = Session(out=io.StringIO(), err=io.StringIO())
    s.sim = copy.deepcopy(sim)
    s.commands_done = 1
    s.execute("c 10 s0=-1e5")
    times = {}
    for _ in range(passes):
        for label, lines in (("c 1000 once", ["c 1000 s0=-1e5"]),
                             ("c 1 x 1000", ["c 1 s0=-1e5"] * 1000)):
            t0 = time.perf_counter()
            for line in lines:
                s.execute(line)
            took = (time.perf_counter() - t0) / 1000
            times[label] = min(times.get(label, took), took)
    for label, took in times.items():
        print(f"  {label:12s} {took * 1e6:8.1f} us per cycle (best of {passes})")
    ratio = times["c 1 x 1000"] / times["c 1000 once"]
    print(f"  ratio {ratio:.3f} (goal: within 1.2)")
    return times, ratio


def startup():
    """Seconds from command to the end of a one-cycle deck: cold (empty kernel cache) and warm."""
    deck = ("start 240 240 240 27 305 0\nrad 10 1\ngen 50 1 1\nno 2e8 1 1\nsh 2e8 1 1\n"
            "dens 1000 1\nc 1\n")
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "one.dat"
        d.write_text(deck)
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"))
        for label in ("cold", "warm"):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "trubal.cli", "run", "--quiet", str(d)],
                           cwd=tmp, env=env, check=True, capture_output=True)
            out[label] = time.perf_counter() - t0
            print(f"  {label} start to first cycle done: {out[label]:.2f} s")
    return out


def deck_runs(scene_rows=(), rounds=2, warm=1000, steps=4000):
    """What users run: the thesis's triaxial deck on the 3,000-sphere sample through
    `trubal run` (restart, the deck's damping, servo, a history row every 50 cycles; the
    workload of `bench peers`), on one and two threads, interleaved, best of ``rounds``; timed
    as the difference of warm + steps and warm cycles, so start-up cancels.  Beside each, the
    internal 3,000-sphere scene's figure from ``scene_rows``, so that a gap between the deck
    and the kernels (two threads that do not help a deck, say) shows in this table."""
    import numba
    from . import peers
    sav = peers.sample(3000)
    most = numba.config.NUMBA_NUM_THREADS
    counts = [1, 2] if most > 1 else [1]
    for t in counts:
        peers.prime_trubal(sav, t)
    best = {}
    for _ in range(rounds):
        for t in counts:
            r = peers.run_trubal(sav, warm, steps, t)
            rate = steps * 3000 / r["seconds"]
            best[t] = max(best.get(t, 0.0), rate)
    scene = {r["threads"]: r["particle_steps_per_s"] for r in scene_rows if r["N"] == 3000}
    rows = []
    print(f"{'threads':>7s} {'deck p-steps/s':>15s} {'scene p-steps/s':>16s} {'deck/scene':>11s}")
    for t in counts:
        sc = scene.get(t)
        rows.append({"threads": t, "deck_particle_steps_per_s": round(best[t]),
                     "scene_particle_steps_per_s": sc,
                     "deck_over_scene": round(best[t] / sc, 3) if sc else None})
        print(f"{t:7d} {best[t]:15.0f} {sc or float('nan'):16.0f} "
              f"{rows[-1]['deck_over_scene'] or float('nan'):11.3f}")
    if len(counts) > 1:
        print(f"  two threads / one on the deck: {best[2] / best[1]:.2f} "
              f"(goal >= 1.8, issue 18)")
    return rows


def main(large=False):
    from .__main__ import _save
    print("== throughput (one and two threads)")
    rows, expo = throughput(large)
    _save("throughput.csv", rows)
    print("== the thesis's triaxial deck through `trubal run` (3,000 spheres)")
    _save("deck_runs.csv", deck_runs(rows))
    print("== cost of each effect alone (N = 3000)")
    _save("effects.csv", effect_costs())
    print("== per-Cycle overhead (N = 300)")
    times, ratio = cycle_overhead()
    print("== start-up")
    start = startup()
    _save("overhead.csv", [
        {"figure": "c 1000 once, us per cycle", "value": round(times["c 1000 once"] * 1e6, 2)},
        {"figure": "c 1 x 1000, us per cycle", "value": round(times["c 1 x 1000"] * 1e6, 2)},
        {"figure": "per-Cycle ratio (goal <= 1.2)", "value": round(ratio, 3)},
        {"figure": "exponent of time per step in N (goal <= 1.05)", "value": round(expo, 3)},
        {"figure": "cold start to first cycle done, s", "value": round(start["cold"], 2)},
        {"figure": "warm start to first cycle done, s", "value": round(start["warm"], 2)}])


if __name__ == "__main__":
    main("--large" in sys.argv)
