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
