"""Rolling resistance on the thesis's triaxial test: `python -m bench rolling`.

Runs, through `trubal run` as a user does, the thesis's compaction deck and triaxial-long.dat
three ways: as they are; with `rol 0.1 1 1` after the compaction's `fric 0.3 1 1` (rolling
resistance from there on, the packing made with it); and with it switched on only for the
triaxial (inputs/studies/rolling/).  Prints and saves (bench/rolling_results.json) the peak
deviator, the axial strain at it, the peak and residual friction angles
(sin phi = (s1 - s3) / (s1 + s3), residual: the mean over the last fifth of the test) and the
volume change.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "inputs" / "studies" / "rolling"
RESULTS = ROOT / "bench" / "rolling_results.json"
RUNS = {
    "thesis decks": [ROOT / "inputs" / "compaction.dat", ROOT / "inputs" / "triaxial-long.dat"],
    "rol 0.1 from the end of compaction": [STUDY / "compaction-rolling.dat",
                                           ROOT / "inputs" / "triaxial-long.dat"],
    "rol 0.1 in the triaxial only": [ROOT / "inputs" / "compaction.dat",
                                     STUDY / "triaxial-long-rolling.dat"],
}


def figures(history):
    from trubal.history import read
    h = read(str(history))
    s1 = -h["s33"]                       # compression positive
    s3 = -0.5 * (h["s11"] + h["s22"])
    q = s1 - s3
    phi = np.degrees(np.arcsin(np.clip(q / (s1 + s3), -1.0, 1.0)))
    k = int(np.argmax(q))
    tail = slice(int(0.8 * q.size), None)
    return {"peak_deviator_kPa": float(q[k] / 1e3), "axial_strain_at_peak": float(-h["e33"][k]),
            "peak_friction_angle_deg": float(phi[k]),
            "residual_friction_angle_deg": float(phi[tail].mean()),
            "residual_deviator_kPa": float(q[tail].mean() / 1e3),
            "final_axial_strain": float(-h["e33"][-1]),
            "final_volumetric_strain": float(h["volumetric_strain"][-1]),
            "porosity_before_shear": float(h["porosity"][0]),
            "coordination_before_shear": float(h["coordination"][0])}


def main():
    rows = {}
    for name, decks in RUNS.items():
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "trubal.cli", "run", "--quiet"]
                           + [str(d) for d in decks], cwd=tmp, check=True,
                           stdout=subprocess.DEVNULL)
            wall = time.perf_counter() - t0
            rows[name] = dict(figures(Path(tmp) / (decks[1].stem + ".history.csv")),
                              wall_s=round(wall, 1))
        print(name, json.dumps(rows[name]), flush=True)
    RESULTS.write_text(json.dumps(rows, indent=1) + "\n")
    print(f"{'run':36s} {'peak q kPa':>10s} {'at e33':>7s} {'phi peak':>8s} {'phi res':>8s} "
          f"{'ev end':>8s} {'n0':>7s}")
    for name, r in rows.items():
        print(f"{name:36s} {r['peak_deviator_kPa']:10.1f} {r['axial_strain_at_peak']:7.3f} "
              f"{r['peak_friction_angle_deg']:8.2f} {r['residual_friction_angle_deg']:8.2f} "
              f"{r['final_volumetric_strain']:8.4f} {r['porosity_before_shear']:7.4f}")


if __name__ == "__main__":
    main()
