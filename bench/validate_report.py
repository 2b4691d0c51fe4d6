"""docs/validation.md and its figure, from bench/validate.py's results (see its docstring)."""
from __future__ import annotations

import numpy as np

from .validate import DOC, FIGURE, RATE

WINDOWS = (("before_sliding", "first contact to first sliding"),
           ("sliding_to_400", "first sliding to cycle 400"),
           ("400_to_end", "cycle 400 to the end"))


def figure(res):
    """Mean stress and deviator of trubal and YADE against cycle, and their relative
    differences (and the reference stepper's with YADE's choices) on a log axis."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    c = np.asarray(res["curves"]["cycle"])
    cur = res["curves"]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 7.5), sharex=True)
    for name, style in (("trubal", "-"), ("yade", "--")):
        if name not in cur:
            continue
        top.plot(c, -np.asarray(cur[name]["mean"]), style, label=f"pressure, {name}")
        top.plot(c, np.asarray(cur[name]["deviator"]), style, label=f"deviator, {name}")
    top.set_yscale("symlog", linthresh=1.0)
    top.set_ylabel("stress (Pa)")
    top.legend(fontsize=8)
    top.set_title("the thesis's compaction start, no damping: trubal and YADE")
    base = cur["yade"] if "yade" in cur else cur["trubal"]
    m0 = np.asarray(base["mean"])
    scale = np.maximum(np.abs(m0), 0.01 * np.abs(m0).max())
    for name in ("trubal", "reference, YADE's three", "reference, all five"):
        if name not in cur or "yade" not in cur:
            continue
        diff = np.abs(np.asarray(cur[name]["mean"]) - m0) / scale
        bottom.semilogy(c, np.maximum(diff, 1e-17), lw=0.8, label=f"{name} against YADE")
    for k, label in (("first_contact", "first contact"), ("first_sliding", "first sliding")):
        for ax in (top, bottom):
            ax.axvline(res[k], color="grey", lw=0.5, ls=":")
        bottom.text(res[k], 1e-16, " " + label, fontsize=7, rotation=90, va="bottom")
    bottom.set_ylim(1e-17, 1.0)
    bottom.set_xlabel("cycle")
    bottom.set_ylabel("|mean stress difference| / |mean stress|")
    bottom.legend(fontsize=8)
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=110)
    plt.close(fig)


def _pairs_table(res):
    head = "| records compared | " + " | ".join(w for _, w in WINDOWS) + " |"
    lines = [head, "|---" * (len(WINDOWS) + 1) + "|"]
    for k, row in res["pairs"].items():
        cells = [f"{row[w][0]:.1e} / {row[w][1]:.1e}" for w, _ in WINDOWS]
        lines.append(f"| {k.replace(' | ', ' against ')} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _centres_table(res):
    keys = list(next(iter(res["pairs"].values()))["centres"])
    lines = ["| records compared | " + " | ".join(f"cycle {k}" for k in keys) + " |",
             "|---" * (len(keys) + 1) + "|"]
    for k, row in res["pairs"].items():
        lines.append(f"| {k.replace(' | ', ' against ')} | "
                     + " | ".join(f"{row['centres'][c]:.1e}" for c in keys) + " |")
    return "\n".join(lines)


def _samples_table(res):
    lines = ["| GENerate Seed | pressure, trubal | pressure, YADE | relative difference | "
             "coordination, trubal | coordination, YADE | first sliding, trubal / YADE |",
             "|---|---|---|---|---|---|---|"]
    for s in res["samples"]:
        yp = s.get("yade_pressure")
        lines.append(
            f"| {s['seed']} | {s['trubal_pressure']:.6g} | "
            + (f"{yp:.6g} | {abs(yp - s['trubal_pressure']) / s['trubal_pressure']:.1e} | "
               if yp is not None else "- | - | ")
            + f"{s['trubal_coordination']:.4f} | "
            + (f"{s['yade_coordination']:.4f} | " if yp is not None else "- | ")
            + f"{s['trubal_first_sliding']} / {s.get('yade_first_sliding', '-')} |")
    return "\n".join(lines)


def _code_gap(res):
    gaps = [abs(r["yade_pressure"] - r["trubal_pressure"]) / r["trubal_pressure"]
            for r in res["samples"] if "yade_pressure" in r]
    return f"{100 * min(gaps):.0f} to {100 * max(gaps):.0f}%" if gaps else "-"


def _seed_scatter(res):
    p = np.array([r["trubal_pressure"] for r in res["samples"]])
    return f"{100 * p.std(ddof=1) / p.mean():.0f}% (standard deviation)" if p.size > 1 else "-"


def report(res):
    figure(res)
    y = res["yade"]
    walls = ", ".join(f"{k} {v:.0f} s" for k, v in res["wall_s"].items())
    text = f"""# Validation: trubal against YADE from the same start

Written by `python -m bench validate --report` (bench/validate.py, bench/yade_peer.py,
bench/reference_stepper.py) from bench/validate_results.json; `python -m bench validate`
runs everything again (a few minutes; the YADE parts need Debian's `yade`).

## The test

The start is the thesis's 300 spheres after GENerate (the first lines of
inputs/compaction.dat: `start 240 240 240 27 305`, radii 10 and 15, `gen 100 2 1`,
`gen 200 1 1`), with no damping, kn = ks = 2e8, friction 0.3, density 1000, trubal's own time
step (FRAction 0.05: dt = {res['dt']:.6g}), then `grid {RATE:g} {RATE:g} {RATE:g}` for
{res['cycles']:,} cycles.  The same spheres go to YADE{' ' + y['version'] if y else ''}
(`yade -n -x bench/yade_peer.py`): a periodic cell of the same size, the same centres,
radii, masses and inertias (set on each body), a FrictMat per radius with young = kn / R
and poisson = ks / kn, so that Ip2_FrictMat_FrictMat_FrictPhys gives every contact
Kn = 2 E1 R1 E2 R2 / (E1 R1 + E2 R2) = kn and Ks = Kn poisson = ks (YADE's own numbers for
a contact: kn, ks, tan(phi) = {y['stiffness'] if y else '-'}), frictionAngle = atan(0.3),
Law2_ScGeom_FrictPhys_CundallStrack, NewtonIntegrator(damping=0) without gravity,
Cell.velGrad = diag({RATE:g}) with homoDeform = 3, O.dt = trubal's dt.

Two points of the set-up matter at the level of rounding:

- YADE's stress is read between the contact law and the motion (a PyRunner in the engine
  list): read after a step, utils.getStress takes the branch vectors from the centres
  already moved and differs from the forces' own stress by about 1e-3.  Read there, it
  agrees with trubal's sum -(1/V) sym(sum F (x) d) over YADE's contacts to
  {y['get_stress_vs_own_sum'] if y else float('nan'):.0e} (same sign: tension positive,
  divided by the volume).
- YADE integrates the cell at the start of a step with the previous step's velocity
  gradient (none in the first step), so the forces of cycle k see the cell of cycle k with
  the centres of cycle k, as in trubal's step: the two cells need no offset.

First contact: cycle {res['first_contact']}; first sliding contact: cycle
{res['first_sliding']} (trubal; YADE the same in every sample below).

## Stress, from the same start

Largest relative difference of the mean stress / of the deviator (the deviator's relative
to the mean stress; the mean stress's floor is 1% of its largest size in the window, for
the cycles where it passes near zero between the first collisions):

{_pairs_table(res)}

Largest distance between the two records' centres (nearest images):

{_centres_table(res)}

- *trubal against reference*: bench/reference_stepper.py with its switches off is trubal's
  formulation written again (every pair tested every step, no neighbour list, no threads):
  it gives trubal's numbers to the last bit or two, so its switches measure YADE's
  choices on trubal's own dynamics.
- *trubal against YADE*: while the forces are purely normal (before the first sliding
  contact the shear forces stay tiny: the field's relative velocity is along the branch
  vector) the two agree to rounding; the first difference (about 1e-10) is at the very
  first contact, whose overlap is tiny (about 7e-4) and carries the rounding of its
  centres, which lie a cell width apart (the contact crosses a face).
  Once shear forces matter the records drift apart (a dense assembly is chaotic: any
  difference grows).
- *YADE's three choices* that TRUBAL's eq. C.4 (thesis appendix C.1) does not make: (a) the
  translational relative velocity times (r1 + r2) / distance (Ig2_Sphere_Sphere_ScGeom's
  avoidGranularRatcheting, on by default), (b) the contact moments at the lever arm
  r - overlap/2 (the periodic branch of the Cundall-Strack law), (c) the carried shear
  force turned by half a step's twist about the normal (ScGeom::rotate with the twist axis
  of ScGeom::precompute).  With the three switched on in the reference stepper the
  centres come much closer to YADE's, but the stress difference after the first sliding
  contact hardly falls: the three do not close it.
- *all five*: two more differences close it: (d) YADE turns the shear force with the
  normal to first order, s -= s x (n_old x n), where trubal projects it into the new plane
  and restores its size (alone, this one changes almost nothing here), and (e) YADE's
  velocity is absolute, and with homoDeform = 3 a body carries the field's velocity at its
  centre *before* its last move (NewtonIntegrator adds dVelGrad pos and the convective
  term velGrad vel dt before moving the body), so the field's relative velocity at a
  contact is that of the branch vector of the step before; trubal's (velocities relative
  to the field) is that of the current branch vector.  The difference is (strain rate) x dt
  of the relative motion in a step: second order, but tangential, and it is what the three
  choices leave.  With all five, what is left grows from rounding at the dense packing's
  chaotic rate (compare trubal against its own reference stepper, whose records part only
  by the order of the sums).

None of these is a trubal option: the switches live only in the reference stepper.

![trubal and YADE](figures/{FIGURE.name})

## End of the stage, sample by sample

Pressure (minus the mean stress, Pa) and coordination (2 contacts / spheres) at cycle
{res['cycles']:,}, for samples made with `gen seed n` before the two `gen` lines (the draws
discarded are far enough apart that the samples share no candidate centres):

{_samples_table(res)}

Both codes (YADE with its own choices) reach the same first sliding cycle in every
sample; the end-of-stage pressures of the two codes differ by {_code_gap(res)}, against a
scatter of {_seed_scatter(res)} between the samples of one code (trubal's): after 4,400
chaotic cycles the two codes end each sample in a different state of the same statistics.

Run times on this machine (one thread each): {walls}.  The reference stepper tests all
pairs every step; YADE's time includes the per-contact sums this comparison takes in
Python.

## What is not covered

Damping (trubal's mass and stiffness-proportional damping has no YADE counterpart set here),
the servo, gravity, shear strain rates and the Lees-Edwards shift, the Hertz law and
lubrication.  LAMMPS (gran/hooke/history) is not compared.
"""
    DOC.write_text(text)
    print(f"wrote {DOC.relative_to(DOC.parent.parent)} and "
          f"{FIGURE.relative_to(DOC.parent.parent)}")
