"""What the pore fluid costs on the thesis's long triaxial test: `python -m bench lubricated`.

Runs inputs/triaxial-long.dat (25,000 cycles from the compacted 300-sphere sample of
inputs/compaction.dat) dry and with VIScosity 1 by each method, through the deck runner in this
process (kernels compiled or loaded by a short warm-up run of each method first, so the figures
are the runs' own, without the interpreter's start-up), and prints wall time, cycles per second
and the ratio to the dry run.  Issue goals: the database method within 2x of the dry
run, the direct method (20 x 20 grid) under 15 minutes.

The methods run in --rounds rounds, interleaved (dry, database, ... then again), and each is
reported by its shortest run, as `bench peers` does: this machine has periods of tens of
seconds in which every run is slower by up to 2x, and a ratio of one dry run to one run taken
a minute later measured those periods more than the fluid.  Every round's ratios are printed
too.

    python -m bench lubricated [--methods dry,database,closed,direct] [--cycles N] [--rounds R]

--cycles runs only the first N cycles of the deck (in blocks of 250) and gives the full-length
time as an extrapolation (scaled to 25,000 cycles), marked so in the table.
"""
from __future__ import annotations

import argparse
import csv
import io
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DECK = ROOT / "inputs" / "triaxial-long.dat"
FULL_CYCLES = 25000


def _deck(method, cycles):
    """triaxial-long.dat with `vis 1 method M` after its set-up lines, cut to `cycles`."""
    lines = DECK.read_text().splitlines()
    out, done = [], 0
    for line in lines:
        if line.startswith("c ") and done >= cycles:
            break
        out.append(line)
        if line.lower().startswith("frac") and method != "dry":
            out.append(f"vis 1 method {method}")
        if line.startswith("c "):
            done += int(line.split()[1])
    return "\n".join(out) + "\n", done


def run(method, cycles, folder):
    from trubal.batch import run_deck
    from trubal.session import Options
    text, done = _deck(method, cycles)
    deck = Path(folder) / f"lub-{method}.dat"
    deck.write_text(text)
    t0 = time.perf_counter()
    code = run_deck(str(deck), options=Options(workdir=str(folder)), out=io.StringIO(),
                    err=io.StringIO())
    wall = time.perf_counter() - t0
    if code:
        raise SystemExit(f"{method}: the run failed (exit {code})")
    return wall, done


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bench lubricated")
    ap.add_argument("--methods", default="dry,database,closed,direct")
    ap.add_argument("--cycles", type=int, default=FULL_CYCLES)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args(argv)
    methods = a.methods.split(",")
    walls = {m: [] for m in methods}
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "trubal.cli", "run", "--quiet",
                        str(ROOT / "inputs" / "compaction.dat")], cwd=tmp, check=True,
                       stderr=subprocess.DEVNULL)
        for m in methods:
            run(m, 250, tmp)                     # compile or load this method's kernels
        for k in range(max(1, a.rounds)):
            for m in methods:
                wall, done = run(m, a.cycles, tmp)
                walls[m].append(wall)
            line = "  ".join(f"{m} {walls[m][-1]:.2f} s" for m in methods)
            if "dry" in walls:
                line += "  (" + ", ".join(f"{m} x{walls[m][-1] / walls['dry'][-1]:.2f}"
                                          for m in methods if m != "dry") + " of dry)"
            print(f"round {k + 1}: {line}", flush=True)
    rows = []
    dry = min(walls["dry"]) * FULL_CYCLES / done if "dry" in walls else None
    for m in methods:
        wall = min(walls[m])
        full = wall * FULL_CYCLES / done
        rows.append({"method": m, "cycles": done, "wall_s": round(wall, 2),
                     "cycles_per_s": round(done / wall, 1),
                     "full_run_s": round(full, 1), "extrapolated": done < FULL_CYCLES,
                     "ratio_to_dry": round(full / dry, 2) if dry and m != "dry" else "",
                     "rounds_s": " ".join(f"{w:.2f}" for w in walls[m])})
        r = rows[-1]
        print(f"{m:10s} {done:6d} cycles {wall:9.2f} s {r['cycles_per_s']:9.1f} cycles/s  "
              f"full run {full:8.1f} s{' (extrapolated)' if r['extrapolated'] else ''}"
              f"{'  x%.2f of dry' % (full / dry) if dry and m != 'dry' else ''}"
              f"  (shortest of {len(walls[m])})", flush=True)
    results = ROOT / "bench" / "results"
    results.mkdir(parents=True, exist_ok=True)
    with open(results / "lubricated.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return rows


if __name__ == "__main__":
    main()
