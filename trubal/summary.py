"""Summary figures of history files: `python -m trubal.summary HISTORY.csv [...]`."""
from __future__ import annotations

import sys

import numpy as np

from .history import read


def summarize(path: str) -> dict:
    h = read(path)
    dev = h["deviator"]
    k = int(np.argmin(dev)) if dev.size else 0   # most compressive deviator
    lateral = 0.5 * (h["s11"] + h["s22"])
    return {
        "file": path, "rows": int(dev.size), "cycles": int(h["cycle"][-1]) if dev.size else 0,
        "final_mean_stress": float(h["mean_stress"][-1]),
        "final_porosity": float(h["porosity"][-1]),
        "final_unbalanced_force": float(h["unbalanced_force"][-1]),
        "coordination_start": float(h["coordination"][0]),
        "coordination_end": float(h["coordination"][-1]),
        "peak_deviator": float(dev[k]), "axial_strain_at_peak": float(h["e33"][k]),
        "final_deviator": float(dev[-1]), "final_axial_strain": float(h["e33"][-1]),
        "final_volumetric_strain": float(h["volumetric_strain"][-1]),
        "lateral_stress_range": (float(lateral.min()), float(lateral.max())),
    }


def main(argv=None):
    for path in (argv if argv is not None else sys.argv[1:]):
        s = summarize(path)
        print(f"== {path}")
        for k, v in s.items():
            if k != "file":
                print(f"  {k:26s} {v}")


if __name__ == "__main__":
    main()
