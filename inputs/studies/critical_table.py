"""Table of a large-strain sweep's runs for docs/studies.md (critical-state study).

    .venv/bin/python inputs/studies/critical_table.py sweeps/large-strain-3000 [more sweep folders]

For every finished run it prints, besides the figures of summary.csv: how far the run is from
settling (the deviator's range over the last 5% of axial strain as a fraction of its mean, and
the volumetric strain's range there; the criterion is < 5% and < 0.25%), the residual stress
ratio M = q/p and friction angle (from the sweep's residual, the last 10% of axial strain, and
from the mean of q/p over all the shearing past 15% axial strain), the void ratio at the end,
the coordination 2C/N from the history and, where the run saved `sheared.sav` at the end, the mechanical coordination
Z_m = (2C - N1) / (N - N1 - N0) (Thornton 2000: spheres with 0 or 1 contacts left out) and the
rattler fraction (spheres with fewer than 4 contacts, the usual definition for frictional spheres).
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from trubal.history import read
from trubal.sweep import SETTLE_WINDOW


def window_stats(hist):
    h = read(hist)
    q, ev, ea = -h["deviator"], -h["volumetric_strain"], -h["e33"]
    w = ea >= ea[-1] - SETTLE_WINDOW
    qw, evw = q[w], ev[w]
    # the same window, one before: a trend shows as a change of the window means
    w2 = (ea >= ea[-1] - 2 * SETTLE_WINDOW) & ~w
    return {"dq_rel": (qw.max() - qw.min()) / abs(qw.mean()), "dev": evw.max() - evw.min(),
            "q_trend": (qw.mean() - q[w2].mean()) / abs(qw.mean()) if w2.any() else float("nan"),
            "ev_trend": evw.mean() - ev[w2].mean() if w2.any() else float("nan"),
            "q_std_rel": qw.std() / abs(qw.mean()),
            # the stress ratio averaged over all of the shearing past 15% axial strain (volume
            # steady there in these runs): a steadier estimate than the last 10%
            "M15": float(np.mean(q[ea >= 0.15] / -h["mean_stress"][ea >= 0.15]))}


def mechanical_coordination(sav):
    from trubal.engine.snapshot import load
    scene, _ = load(str(sav))
    c = scene.contacts
    loaded = c.normal_force > 0
    n = scene.spheres.position.shape[0]
    k = np.bincount(c.first[loaded], minlength=n) + np.bincount(c.second[loaded], minlength=n)
    n0, n1 = int((k == 0).sum()), int((k == 1).sum())
    zm = (k.sum() - n1) / (n - n1 - n0)
    return float(zm), float((k < 4).mean()), float(k.mean())


def rows(folder):
    folder = Path(folder)
    def key(d):
        v = dict(kv.split("=") for kv in d.name.split(","))
        return (-float(v.get("P", 0)), float(v.get("VIS", 0)), float(v.get("SEED", 0)))
    for d in sorted((d for d in folder.iterdir() if d.is_dir()), key=key):
        res = d / "result.json"
        if not res.exists():
            continue
        r = json.loads(res.read_text())
        hist = d / "triaxial.history.csv"
        if not hist.exists():
            hist = next(d.glob("triaxial*.history.csv"))
        r |= window_stats(hist)
        sav = d / "sheared.sav"
        r["zm"], r["rattlers"], r["z_all"] = (mechanical_coordination(sav) if sav.exists()
                                              else (float("nan"),) * 3)
        r["M"] = r["residual_deviator"] / r["residual_mean_stress"]
        r["run"] = d.name
        r["sweep"] = folder.name
        yield r


VARIANTS = {  # sweep name -> (N, variant)
    "large-strain": (300, "base (300 spheres)"),
    "large-strain-3000": (3000, "base"),
    "large-strain-3000-long": (3000, "60% strain"),
    "large-strain-3000-halfrate": (3000, "half rate"),
    "large-strain-3000-nodamp": (3000, "no damping"),
    "large-strain-3000-stiff": (3000, "kn = 2e9"),
    "large-strain-3000-n12000": (12000, "12000 spheres"),
}


def phi(m):
    return math.degrees(math.asin(3 * m / (6 + m)))


def main(folders):
    head = ("variant", "N", "P", "VIS", "seed", "peak q", "res. q", "res. p", "M", "phi_cs", "phi (>15%)",
            "e_crit", "Z", "Z_m", "q range %", "ev range %", "settled", "wall s")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for f in folders:
        for r in rows(f):
            n, variant = VARIANTS.get(r["sweep"], ("?", r["sweep"]))
            par = r["parameters"]
            print("| " + " | ".join([
                variant, str(n), str(-int(par["P"])), str(par["VIS"]), str(par.get("SEED", "")),
                f"{r['peak_deviator']:.0f}", f"{r['residual_deviator']:.0f}",
                f"{r['residual_mean_stress']:.0f}", f"{r['M']:.3f}",
                f"{r['friction_angle_residual_deg']:.1f}", f"{phi(r['M15']):.1f}",
                f"{r['void_ratio_end']:.3f}", f"{r['coordination_end']:.2f}",
                "-" if math.isnan(r["zm"]) else f"{r['zm']:.2f}",
                f"{100 * r['dq_rel']:.1f}", f"{100 * r['dev']:.2f}",
                "yes" if r["settled"] else "no", f"{r['wall_s']:.0f}"]) + " |")


if __name__ == "__main__":
    main(sys.argv[1:] or ["sweeps/large-strain-3000"])
