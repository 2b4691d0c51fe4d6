"""Summary figures of history files: `python -m trubal.summary HISTORY.csv [...]`."""
from __future__ import annotations

import sys

import numpy as np

from .history import read


AXIAL_STRAIN = 1e-6   # a history whose shear strain never exceeds this was not sheared


def summarize(path: str) -> dict:
    """The figures that mean something for this history: the deviator's peak and the strains
    at it only for a run that was loaded axially (a compaction has no peak deviator)."""
    h = read(path)
    dev = h["deviator"]
    if not dev.size:
        return {"file": path, "rows": 0, "cycles": 0}
    axial = bool(np.max(np.abs(h["shear_strain"])) > AXIAL_STRAIN)
    k = int(np.argmin(dev))   # most compressive deviator
    lateral = 0.5 * (h["s11"] + h["s22"])
    out = {
        "file": path, "rows": int(dev.size), "cycles": int(h["cycle"][-1]),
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
    if not axial:
        for key in ("peak_deviator", "axial_strain_at_peak", "final_deviator",
                    "final_axial_strain", "lateral_stress_range"):
            del out[key]
        out["loading"] = "isotropic: no axial strain, so no deviator figures"
    return out


def main(argv=None):
    for path in (argv if argv is not None else sys.argv[1:]):
        s = summarize(path)
        print(f"== {path}")
        for k, v in s.items():
            if k != "file":
                print(f"  {k:26s} {v}")


if __name__ == "__main__":
    main()
