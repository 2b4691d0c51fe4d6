"""What each lubrication method's accuracy costs in time on a whole triaxial run.

`python bench/lubrication_triaxial.py [--cycles N] [--viscosity ETA]` restarts the thesis's
compacted 300-sphere sample (made with inputs/compaction.dat if needed), shears it as
inputs/triaxial-long.dat does for N cycles with the pore fluid on, once per method, and compares
each deviator-strain curve with the reference (direct method, finest grid): the largest
difference over the curve, relative to the reference's largest deviator, against wall time.
It rewrites the section "Whole triaxial run" of docs/accuracy.md and docs/accuracy_triaxial.png.

The viscosity is raised above the thesis's (default 100) so that the fluid carries about 1% of
the deviator and the methods' differences are not lost in rounding; at the thesis's viscosity
they are ~100 times smaller still.
"""
from __future__ import annotations

import argparse
import io
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
METHODS = [("closed", "method closed"), ("database", "method database"),
           ("thesis 20", "method thesis grid 20"), ("direct 10", "method direct grid 10"),
           ("direct 20", "method direct grid 20"), ("direct 40 (reference)",
                                                   "method direct grid 40")]


def compacted(folder):
    sav = Path(folder) / "gencom22m.sav"
    if not sav.exists():
        subprocess.run([sys.executable, "-m", "trubal.cli", "run", "--quiet",
                        str(ROOT / "inputs" / "compaction.dat")], cwd=folder, check=True,
                       stderr=subprocess.DEVNULL)
    return sav


def run(folder, method, eta, cycles):
    from trubal.batch import run_deck
    from trubal.history import read
    from trubal.session import Options
    blocks = "".join("c 250 S1MS2=-1.0e5\n" for _ in range(cycles // 250))
    deck = Path(folder) / "lubtri.dat"
    deck.write_text(f"restart gencom22m.sav\ngain 1.0e-8 1e-3\nfrac 0.05\nvis {eta} {method}\n"
                    f"grid 0 0 -5e-4 0 0 0\n{blocks}")
    t0 = time.perf_counter()
    code = run_deck(str(deck), options=Options(workdir=str(folder), history_every=50),
                    out=io.StringIO(), err=io.StringIO())
    wall = time.perf_counter() - t0
    if code:
        raise SystemExit(f"{method}: the run failed (exit {code})")
    h = read(str(Path(folder) / "lubtri.history.csv"))
    keep = np.array([s == "cycle" for s in h["source"]])
    return -h["e33"][keep], -h["deviator"][keep], wall


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--viscosity", type=float, default=100.0)
    a = ap.parse_args()
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        compacted(tmp)
        run(tmp, "method closed", a.viscosity, 250)          # compile and warm the caches
        for name, method in METHODS:
            results[name] = run(tmp, method, a.viscosity, a.cycles)
            print(f"{name:24s} {results[name][2]:8.1f} s", flush=True)
        dry = run(tmp, "", 0.0, a.cycles)
    ref_name = METHODS[-1][0]
    _, q_ref, _ = results[ref_name]
    scale = float(np.abs(q_ref).max())
    rows = []
    for name, (ea, q, wall) in results.items():
        dev = float(np.abs(q - q_ref).max()) / scale
        rows.append((name, wall, a.cycles / wall, dev))
    fluid = float(np.abs(dry[1] - q_ref).max()) / scale
    table = ["| method | wall s | cycles/s | largest deviator difference from the reference |",
             "|---|---|---|---|"]
    for name, wall, cps, dev in rows:
        table.append(f"| {name} | {wall:.1f} | {cps:.1f} | {dev:.2e} |")
    table.append(f"| dry (no fluid) | {dry[2]:.1f} | {a.cycles / dry[2]:.0f} | {fluid:.2e} |")
    section = (
        "## Whole triaxial run: deviator curve against wall time\n\n"
        f"Regenerate with `python bench/lubrication_triaxial.py --cycles {a.cycles} "
        f"--viscosity {a.viscosity:g}`.  The compacted 300-sphere sample of the thesis's "
        f"deck, sheared as `inputs/triaxial-long.dat` for {a.cycles} cycles "
        f"({a.cycles * 0.0102 * 5e-4 * 100:.2f}% axial strain) with viscosity "
        f"{a.viscosity:g} (at the thesis's 1-10 the fluid moves the deviator about 100x less: "
        "bench/lubrication_forces.py).  Difference: the largest |q - q_ref| over the "
        "history rows, relative to the reference's largest q; the reference is the direct "
        "method on a 40 x 40 grid.  The last row is how much the fluid itself moves the curve: "
        "a method's error matters only against it.  Differences also grow with the chaos of a "
        "granular run, so they measure force error and divergence together.\n\n"
        + "\n".join(table) + "\n\n![deviator difference against wall time]"
        "(accuracy_triaxial.png)\n")
    doc = ROOT / "docs" / "accuracy.md"
    text = doc.read_text()
    pattern = re.compile(r"## Whole triaxial run.*?(?=\n## |\Z)", re.S)
    text = pattern.sub(section.rstrip("\n"), text) if pattern.search(text) else (
        text.rstrip("\n") + "\n\n" + section)
    doc.write_text(text)
    from matplotlib.figure import Figure
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot(1, 1, 1)
    for name, wall, cps, dev in rows:
        if dev > 0:
            ax.loglog(wall, dev, "o")
            ax.annotate(name, (wall, dev), textcoords="offset points", xytext=(4, 4),
                        fontsize=8)
    ax.axhline(fluid, ls="--", color="grey")
    ax.annotate("effect of the fluid itself", (min(r[1] for r in rows), fluid), fontsize=8,
                textcoords="offset points", xytext=(2, 4))
    ax.set_xlabel("wall time of the run (s)")
    ax.set_ylabel("largest deviator difference from reference")
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "accuracy_triaxial.png", dpi=110)
    print("\n".join(table))


if __name__ == "__main__":
    main()
