"""Trubal against YADE from the same start: `python -m bench validate [--report] [--quick]`.

The start is the thesis's 300 spheres after GENerate (the first lines of
inputs/compaction.dat: radii 10 and 15 in number ratio 2:1 in a 240-wide periodic cell),
with no damping, kn = ks = 2e8, friction 0.3, density 1000 and trubal's own time step
(FRAction 0.05), then isotropic strain at -1e-2 (GRID) for 4,400 cycles.  The same start goes
to YADE (bench/yade_peer.py, run as `yade -n -x`), sphere for sphere, and both record the
stress at every cycle.  Compared:

1. from the first contact to the first sliding contact: the largest relative difference of
   the mean stress and of the deviator, and the largest difference of the centres;
2. the curves to the end (the difference grows once shear forces appear);
3. the end of the stage over several samples (GENerate Seed): pressure and coordination.

YADE's Cundall-Strack law makes three choices that TRUBAL (thesis appendix C.1, eq. C.4) does
not: (a) it scales the translational relative velocity by (r1 + r2) / distance, (b) it
applies the contact moments at the lever arm r - overlap/2, (c) it turns the carried shear
force by half a step's twist about the normal.  bench/reference_stepper.py is a small
standalone stepper of trubal's formulation with switches for these three (and for YADE's
first-order turn of the shear force with the normal); it is first shown to give trubal's
numbers with the switches off, then run with them on against YADE, to show what is left.

Results go to bench/validate_results.json (kept in git); `--report` writes docs/validation.md
and its figure from that file (without running anything when the file is there and
--rerun is not given).  YADE missing: the YADE parts are skipped with a message.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "validate_results.json"
DOC = ROOT / "docs" / "validation.md"
FIGURE = ROOT / "docs" / "figures" / "validation_compaction.png"
PEER = Path(__file__).resolve().parent / "yade_peer.py"

CYCLES = 4400
RATE = -1.0e-2
KN = KS = 2.0e8
MU = 0.3
DENSITY = 1000.0
FRACTION = 0.05
# centres are compared at these cycles
KEEP_CENTRES = (50, 100, 125, 200, 400, 1000, 2000, 4400)
# GENerate Seed n discards n draws: samples this far apart share no candidate centres (a
# generation here draws a few thousand numbers; a shift by a multiple of three draws would
# give nearly the same sample shifted by whole candidates)
SEEDS = (0, 10000, 20000, 30000)
# YADE's per-contact sums run in Python: every cycle up to here, then every DETAIL_EVERY
DETAIL_UNTIL, DETAIL_EVERY = 600, 20


# ----- trubal -----------------------------------------------------------------------------
def start_sample(seed=0):
    """The thesis's compaction start (start 240 240 240 27 305; rad 10 1; rad 15 2;
    gen 100 2 1; gen 200 1 1) with the validation's settings: no damping, kn = ks = 2e8,
    friction 0.3, density 1000, FRAction 0.05, and the isotropic strain rate."""
    from trubal.engine.simulation import Simulation
    sim = Simulation([240.0, 240.0, 240.0], 305, 27)
    sim.set_radius(10.0, 1)
    sim.set_radius(15.0, 2)
    for t in (1, 2):
        sim.set_density(DENSITY, t)
    if seed:
        sim.discard_random(seed)
    sim.generate(100, 2, 1)
    sim.generate(200, 1, 1)
    sim.set_normal_stiffness(KN, 1, 1)
    sim.set_shear_stiffness(KS, 1, 1)
    sim.set_friction(MU, 1, 1)
    sim.set_time_step_fraction(FRACTION)
    sim.set_strain_rate(RATE, RATE, RATE, 0.0)
    return sim


def export_start(sim, cycles=CYCLES, keep=KEEP_CENTRES):
    """The start as plain numbers for the peer codes: cell, centres (in the cell), radii,
    masses, inertias, the time step, the strain rates, kn, ks, mu; and what to record."""
    s = sim.scene.spheres
    mat = sim.scene.materials
    types = sorted(set(s.surface_type.tolist()))
    kn = {float(mat.normal_stiffness[a, b]) for a in types for b in types}
    ks = {float(mat.shear_stiffness[a, b]) for a in types for b in types}
    mu = {float(mat.friction[a, b]) for a in types for b in types}
    if len(kn) != 1 or len(ks) != 1 or len(mu) != 1:
        raise ValueError("the export needs one kn, ks and friction for every pair")
    rate = sim.scene.cell.strain_rate
    if rate[3] != 0.0 or sim.scene.cell.shear_step != 0.0:
        raise ValueError("the export knows only the cell's normal strain rates")
    return {
        "lengths": [float(x) for x in sim.scene.cell.lengths],
        "position": s.position.tolist(), "velocity": s.velocity.tolist(),
        "radius": s.radius.tolist(), "mass": s.mass.tolist(), "inertia": s.inertia.tolist(),
        "dt": float(sim.time_step()), "strain_rate": [float(x) for x in rate[:3]],
        "kn": kn.pop(), "ks": ks.pop(), "mu": mu.pop(),
        "cycles": int(cycles), "keep_centres": [k for k in keep if k <= cycles],
        "detail_until": DETAIL_UNTIL, "detail_every": DETAIL_EVERY,
    }


def run_trubal(sim, cycles, keep=KEEP_CENTRES):
    """Cycle sim, one step a chunk: per cycle the stress (3 x 3), contacts, sliding; the
    centres at the cycles ``keep``."""
    rows = {"stress": [], "contacts": [], "sliding": []}
    centres = {}
    keep = set(keep)

    def record(s):
        sc = s.scene
        rows["stress"].append(sc.stress.tolist())
        m = s.measure()
        rows["contacts"].append(int(m["contacts"]))
        rows["sliding"].append(int(round(m["sliding_fraction"] * m["contacts"])))
        if sc.cycle in keep:
            centres[str(sc.cycle)] = sc.spheres.position.tolist()

    t0 = time.perf_counter()
    sim.cycle(cycles, chunk_callback=record, chunk=1)
    rows["wall_s"] = time.perf_counter() - t0
    rows["centres"] = centres
    return rows


# ----- YADE -------------------------------------------------------------------------------
def yade_command():
    """The yade executable, or None."""
    return shutil.which(os.environ.get("YADE", "yade"))


def run_yade(start):
    """bench/yade_peer.py under `yade -n -x` (batch, one thread) on ``start``; its OUT.json."""
    exe = yade_command()
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "start.json", Path(tmp) / "out.json"
        src.write_text(json.dumps(start))
        t0 = time.perf_counter()
        subprocess.run([exe, "-n", "-j", "1", "-x", str(PEER), str(src), str(out)], cwd=tmp,
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wall = time.perf_counter() - t0
        res = json.loads(out.read_text())
    res["wall_s"] = wall
    return res


# ----- comparison -------------------------------------------------------------------------
def mean_and_deviator(stress):
    """Mean stress and deviator s33 - (s11 + s22)/2 of a list of 3 x 3 stresses."""
    s = np.asarray(stress, float)
    return (np.trace(s, axis1=1, axis2=2) / 3.0,
            s[:, 2, 2] - 0.5 * (s[:, 0, 0] + s[:, 1, 1]))


def relative_difference(a, b, floor):
    """|a - b| / max(|a|, floor): the floor keeps a quantity passing through zero (the
    deviator) from making its relative difference meaningless."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.abs(a - b) / np.maximum(np.abs(a), floor)


def centre_difference(a, b, lengths):
    """Largest distance between the centres (nearest images: one code may have wrapped a
    centre across a face the other has not)."""
    d = np.asarray(a) - np.asarray(b)
    d -= np.asarray(lengths) * np.round(d / np.asarray(lengths))
    return float(np.sqrt((d ** 2).sum(axis=1)).max())


def first_cycle(counts):
    """The first cycle (1-based) with a non-zero count, or None."""
    k = np.flatnonzero(np.asarray(counts) > 0)
    return int(k[0]) + 1 if k.size else None


def compare(a, b, lo, hi):
    """Largest relative differences of the mean stress and of the deviator of records a and
    b over cycles lo..hi (1-based, inclusive).  The mean stress is taken relative to itself
    (with a floor of 1% of its largest size in the window, for the cycles where it passes
    near zero between the first collisions); the deviator relative to the mean stress."""
    ma, da = mean_and_deviator(a["stress"][lo - 1:hi])
    mb, db = mean_and_deviator(b["stress"][lo - 1:hi])
    scale = np.maximum(np.abs(ma), 0.01 * np.abs(ma).max())
    return float((np.abs(ma - mb) / scale).max()), float((np.abs(da - db) / scale).max())


def cell_at(start, cycle):
    """The cell's widths at a cycle (the strain rates are fixed)."""
    return np.array(start["lengths"]) * (1.0 + np.array(start["strain_rate"])
                                         * start["dt"]) ** cycle


def yade_record(y):
    """YADE's record in run_trubal's form (its stress from utils.getStress, taken before the
    motion; contacts and sliding from its per-contact cycles, so some are missing later)."""
    return {"stress": y["get_stress"], "centres": y["centres"]}


def centres_table(a, b, start):
    return {k: centre_difference(a["centres"][k], b["centres"][k], cell_at(start, int(k)))
            for k in a["centres"] if k in b["centres"]}


def thin(values, every=10, until=600):
    """Every cycle up to ``until``, then every ``every``-th: the curves kept in the JSON."""
    return [v for c, v in enumerate(values, 1) if c <= until or c % every == 0]


def thin_cycles(n, every=10, until=600):
    return [c for c in range(1, n + 1) if c <= until or c % every == 0]


def run_all(cycles=CYCLES, seeds=SEEDS):
    """Everything the tables need; returns the results dict (saved to RESULTS)."""
    from . import reference_stepper as ref
    have_yade = yade_command() is not None
    if not have_yade:
        print("yade is not installed (no `yade` on PATH, or $YADE): only trubal against the "
              "reference stepper is run; install Debian's yade for the comparison")
    res = {"cycles": cycles, "seeds": list(seeds), "yade": None, "pairs": {}, "curves": {},
           "samples": [], "wall_s": {}}
    sim = start_sample(seeds[0])
    start = export_start(sim, cycles)
    res["dt"] = start["dt"]
    tr = run_trubal(sim, cycles)
    res["wall_s"]["trubal"] = tr["wall_s"]
    t0 = time.perf_counter()
    ref.run(start, 0, cycles=1)                        # compile (or load) the stepper
    records = {"trubal": tr}
    for name, sw in (("reference", 0), ("reference, YADE's three", ref.YADE_THREE),
                     ("reference, all five", ref.YADE_ALL)):
        t0 = time.perf_counter()
        records[name] = ref.run(start, sw)
        res["wall_s"][name] = time.perf_counter() - t0
    if have_yade:
        y = run_yade(start)
        res["yade"] = {"version": y["version"], "stiffness": y["stiffness"]}
        res["wall_s"]["yade"] = y["wall_s"]
        records["yade"] = yade_record(y)
        # YADE's getStress against trubal's sum over its contacts, where both were taken
        own = np.asarray(y["stress"])
        got = np.asarray(y["get_stress"])[np.asarray(y["detail_cycle"]) - 1]
        sym = 0.5 * (got + got.transpose(0, 2, 1))
        res["yade"]["get_stress_vs_own_sum"] = float(
            np.abs(sym - own).max() / max(np.abs(own).max(), 1e-300))
    first = first_cycle(tr["contacts"])
    sliding = first_cycle(tr["sliding"])
    res["first_contact"], res["first_sliding"] = first, sliding
    pairs = [("trubal", "reference")]
    if have_yade:
        pairs += [("trubal", "yade"), ("reference, YADE's three", "yade"),
                  ("reference, all five", "yade")]
    for a, b in pairs:
        ra, rb = records[a], records[b]
        row = {"before_sliding": compare(ra, rb, first, sliding - 1),
               "sliding_to_400": compare(ra, rb, sliding, min(400, cycles)),
               "400_to_end": compare(ra, rb, min(400, cycles), cycles),
               "centres": centres_table(ra, rb, start)}
        res["pairs"][f"{a} | {b}"] = row
    res["curves"]["cycle"] = thin_cycles(cycles)
    for name, r in records.items():
        m, d = mean_and_deviator(r["stress"])
        res["curves"][name] = {"mean": thin(m.tolist()), "deviator": thin(d.tolist())}
    # the end of the stage, sample by sample
    for seed in seeds:
        if seed == seeds[0]:
            s_tr, s_start = tr, start
        else:
            s_sim = start_sample(seed)
            s_start = export_start(s_sim, cycles, keep=(cycles,))
            s_tr = run_trubal(s_sim, cycles, keep=(cycles,))
        m, _ = mean_and_deviator(s_tr["stress"][-1:])
        n = len(s_start["radius"])
        row = {"seed": seed, "trubal_pressure": float(-m[0]),
               "trubal_coordination": 2.0 * s_tr["contacts"][cycles - 1] / n,
               "trubal_first_sliding": first_cycle(s_tr["sliding"])}
        if have_yade:
            y = y if seed == seeds[0] else run_yade(s_start)
            my, _ = mean_and_deviator(y["get_stress"][-1:])
            last = y["detail_cycle"].index(cycles)
            row.update(yade_pressure=float(-my[0]),
                       yade_coordination=2.0 * y["contacts"][last] / n,
                       yade_first_sliding=first_cycle(y["sliding"][:DETAIL_UNTIL]),
                       yade_wall_s=y["wall_s"])
        res["samples"].append(row)
        print(f"seed {seed}: done")
    return res


def print_tables(res):
    print(f"start: the thesis's 300 spheres, dt {res['dt']:.6g}, {res['cycles']} cycles at "
          f"strain rate {RATE:g}; first contact at cycle {res['first_contact']}, first "
          f"sliding contact at cycle {res['first_sliding']} (trubal)")
    if res["yade"]:
        print(f"YADE {res['yade']['version']}: every contact's kn, ks, tan(phi) = "
              f"{res['yade']['stiffness']}; getStress against the sum over its contacts "
              f"{res['yade']['get_stress_vs_own_sum']:.1e}")
    print("\nlargest relative difference of mean stress | deviator (relative to the mean "
          "stress)")
    print(f"{'records compared':42s} {'contact to sliding':>22s} {'sliding to 400':>22s} "
          f"{'400 to end':>22s}")
    for k, row in res["pairs"].items():
        cells = [f"{row[w][0]:.1e} | {row[w][1]:.1e}" for w in
                 ("before_sliding", "sliding_to_400", "400_to_end")]
        print(f"{k:42s} " + " ".join(f"{c:>22s}" for c in cells))
    print("\nlargest centre difference at cycle")
    keys = list(next(iter(res["pairs"].values()))["centres"])
    print(f"{'records compared':42s} " + " ".join(f"{k:>8s}" for k in keys))
    for k, row in res["pairs"].items():
        print(f"{k:42s} " + " ".join(f"{row['centres'][c]:8.1e}" for c in keys))
    print(f"\nend of the stage (cycle {res['cycles']}), sample by sample")
    print(f"{'seed':>6s} {'p trubal':>12s} {'p YADE':>12s} {'rel diff':>9s} {'Z trubal':>9s} "
          f"{'Z YADE':>9s} {'1st slide':>10s}")
    for s in res["samples"]:
        yp = s.get("yade_pressure")
        print(f"{s['seed']:6d} {s['trubal_pressure']:12.6g} "
              + (f"{yp:12.6g} {abs(yp - s['trubal_pressure']) / s['trubal_pressure']:9.1e} "
                 if yp is not None else f"{'-':>12s} {'-':>9s} ")
              + f"{s['trubal_coordination']:9.4f} "
              + (f"{s['yade_coordination']:9.4f} " if yp is not None else f"{'-':>9s} ")
              + f"{s['trubal_first_sliding']!s:>4s}/{s.get('yade_first_sliding', '-')!s:<5s}")
    print("\nrun times (s): " + ", ".join(f"{k} {v:.1f}" for k, v in res["wall_s"].items()))


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bench validate", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--report", action="store_true",
                    help="write docs/validation.md and its figure (from the saved results "
                         "unless --rerun)")
    ap.add_argument("--rerun", action="store_true", help="run again even with --report")
    ap.add_argument("--quick", action="store_true",
                    help="600 cycles and one sample, results not saved (a smoke run)")
    a = ap.parse_args(argv)
    if a.report and not a.rerun and RESULTS.exists():
        res = json.loads(RESULTS.read_text())
    else:
        res = run_all(600, SEEDS[:1]) if a.quick else run_all()
        if not a.quick:
            RESULTS.write_text(json.dumps(res, indent=1) + "\n")
    print_tables(res)
    if a.report:
        from .validate_report import report
        report(res)
    return 0
