"""Soak run (issue 7, not CI): the 300-sphere sample under servo control for many steps.

    .venv/bin/python -m bench.soak [--steps 1000000] [--chunk 10000] [--workdir DIR]

Needs gencom22m.sav (written by inputs/compaction.dat; built here first when missing).  Reports
the resident memory (VmRSS) at start and end, the drift of the controlled mean stress, the
contact-table size, and that save + restart at the end continues bit-identically.
"""
from __future__ import annotations

import argparse
import io
import os
import shutil
import time

import numpy as np

from trubal.batch import run_deck
from trubal.engine.simulation import Simulation
from trubal.session import Options

TARGET = -1.0e5
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def rss_kib():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


def sample(workdir):
    path = os.path.join(workdir, "gencom22m.sav")
    if not os.path.exists(path):
        shutil.copy(os.path.join(ROOT, "inputs", "compaction.dat"), workdir)
        code = run_deck(os.path.join(workdir, "compaction.dat"),
                        options=Options(workdir=workdir), out=io.StringIO(), err=io.StringIO())
        assert code == 0, "compaction.dat failed"
    return path


def arrays(sim):
    s, c = sim.scene.spheres, sim.scene.contacts
    return [s.position, s.velocity, s.angular_velocity, c.shear_force, c.normal_force,
            sim.scene.cell.lengths, sim.scene.cell.strain_rate, sim.scene.stress]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--chunk", type=int, default=10_000)
    ap.add_argument("--workdir", default=os.path.join(ROOT, "bench", "results", "soak"))
    a = ap.parse_args(argv)
    os.makedirs(a.workdir, exist_ok=True)
    sim, _ = Simulation.from_snapshot(sample(a.workdir))
    sim.set_servo_gain(5e-8, 3e-3)
    targets = {"S0": TARGET}
    sim.cycle(a.chunk, targets)        # compile and settle before the first reading
    rss0 = rss_kib()
    t0 = time.time()
    stress, contacts, rss = [], [], []
    done = 0
    while done < a.steps:
        n = min(a.chunk, a.steps - done)
        sim.cycle(n, targets)
        done += n
        m = sim.measure()
        stress.append(m["mean_stress"])
        contacts.append(sim.scene.contacts.first.shape[0])
        rss.append(rss_kib())
    wall = time.time() - t0
    rss1 = rss_kib()
    s = np.array(stress)
    half = len(s) // 2
    # save + restart continues exactly
    snap = os.path.join(a.workdir, "soak-end.sav")
    sim.save(snap)
    other, _ = Simulation.from_snapshot(snap)
    sim.cycle(2000, targets)
    other.cycle(2000, targets)
    exact = all(np.array_equal(x, y) for x, y in zip(arrays(sim), arrays(other)))
    print(f"steps {a.steps} in {wall:.1f} s ({a.steps / wall:.0f} steps/s), "
          f"{sim.scene.spheres.count} spheres")
    print(f"RSS start {rss0 / 1024:.1f} MiB, end {rss1 / 1024:.1f} MiB, "
          f"max {max(rss) / 1024:.1f} MiB")
    print(f"contact table: min {min(contacts)}, max {max(contacts)}, end {contacts[-1]}")
    print(f"mean stress target {TARGET:g}: first-half mean {s[:half].mean():.6g}, "
          f"second-half mean {s[half:].mean():.6g}, drift {(s[half:].mean() - s[:half].mean()) / abs(TARGET):.3e} of target, "
          f"max |error| {np.abs(s - TARGET).max() / abs(TARGET):.3e}")
    print(f"save + restart continues bit-identically: {exact}")
    return 0 if exact else 1


if __name__ == "__main__":
    raise SystemExit(main())
