"""What accuracy costs in time for the whole triaxial result: `python -m bench whole-test`.

The thesis's drained triaxial test (confining stress 1e5, axial strain rate -5e-4, FRAction
0.05, damping 0.5 at 0.25, 300 spheres) to 12.8% axial strain, with one setting ("knob") at a
time moved away from the thesis's value, against a converged reference.  Outcomes (as
`trubal sweep` summarises a run): peak deviator, axial strain at the peak, friction angle from
the last 10% of the strain, porosity at the end.

Every run of a knob is paired with the reference run of the same random sample (seed), so the
error of a setting is the mean over the seeds of (setting - reference); its error bar is the
standard error of those paired differences (what is left of the samples' chaos after
pairing).  The seed scatter (standard deviation over the samples of one setting) is reported
apart: it is the statistical error of a single run, and only a larger sample (the N knob)
brings it down.

Runs are resumable: each leaves bench/results/whole-test/runs/<name>/result.json, and a
compacted sample is made once per (N, seed); at the end every result is gathered into
bench/whole_test_results.json (kept in git).  `--report` only rewrites the section "The whole
test" of docs/accuracy.md and its figures, from the runs folder or that file.
"""
from __future__ import annotations

import argparse
import io
import json
import math
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "bench" / "results" / "whole-test"
DOC = ROOT / "docs" / "accuracy.md"
FIGURES = ROOT / "docs" / "figures"

STRAIN = 0.128                     # axial strain at the end (inputs/triaxial-long.dat's length)
CONFINING = -1.0e5
THESIS = dict(frac=0.05, rate=5e-4, n=300, damp=(0.5, 0.25, 0, 0), vis=0.0, method="")
COMPACTION = {300: "inputs/studies/compaction.dat", 1000: "inputs/studies/compaction-1000.dat",
              3000: "inputs/studies/compaction-3000.dat"}
ROWS = 1000                        # history rows per run, whatever its length

# the reference: a quarter of the thesis's rate and half its time step; "halving either
# changes nothing beyond the seed scatter" is checked by the two runs after it
REFERENCE = dict(THESIS, frac=0.025, rate=1.25e-4)
CHECKS = {"reference, half the time step": dict(REFERENCE, frac=0.0125),
          "reference, half the rate": dict(REFERENCE, rate=6.25e-5)}

# knob -> [(label, settings)], each from the thesis's value toward the reference
KNOBS = {
    "FRAction": [(f"frac {f:g}", dict(THESIS, frac=f)) for f in (0.1, 0.05, 0.025, 0.0125)],
    "axial rate": [(f"rate {r:g}", dict(THESIS, rate=r))
                   for r in (1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5)],
    "damping": [("damp 0.5 (mass+stiffness)", THESIS),
                ("damp 0.5 mass only", dict(THESIS, damp=(0.5, 0.25, 0, 1))),
                ("damp 0.5 stiffness only", dict(THESIS, damp=(0.5, 0.25, 1, 0))),
                ("damp 0.2", dict(THESIS, damp=(0.2, 0.25, 0, 0))),
                ("damp 0.05", dict(THESIS, damp=(0.05, 0.25, 0, 0))),
                ("damp 0.5, implicit dashpots", dict(THESIS, dashpot="implicit"))],
    "lubrication method (vis 1)": [(f"vis 1 {m}", dict(THESIS, vis=1.0, method=m))
                                   for m in ("closed", "database", "direct grid 10")],
    "N": [(f"N {n}", dict(THESIS, n=n)) for n in (300, 1000, 3000)],
}
# the wet test's own reference and time-step check (viscosity 1 by the database method)
WET_REFERENCE = dict(REFERENCE, vis=1.0, method="database")
WET_CHECKS = {"vis 1 database, reference's time step and rate - dry reference":
              (WET_REFERENCE, REFERENCE),
              "vis 1 database, half the thesis's time step - at the thesis's":
              (dict(THESIS, frac=0.025, vis=1.0, method="database"),
               dict(THESIS, vis=1.0, method="database"))}
SEEDS = {300: 6, 1000: 4, 3000: 3}
WET_SEEDS = 3                      # the fluid runs cost 10-40 times a dry one
OUTCOMES = [("peak_deviator", "peak deviator", "Pa"),
            ("axial_strain_at_peak", "axial strain at peak", ""),
            ("friction_angle_residual_deg", "friction angle (last tenth of the strain)", "deg"),
            ("porosity_end", "porosity at the end", "")]


def cycles(s):
    """Cycles to reach STRAIN: the thesis's 25,000 at FRAction 0.05 and rate 5e-4 (the time
    step is proportional to FRAction)."""
    return int(round(25000 * (0.05 / s["frac"]) * (5e-4 / s["rate"]) * STRAIN / 0.128))


def name_of(s, seed):
    d = "-".join(f"{v:g}" for v in s["damp"])
    m = s["method"].replace(" ", "") if s["vis"] else "dry"
    v = f"-{s['dashpot']}" if s.get("dashpot") else ""
    return f"n{s['n']}-f{s['frac']:g}-r{s['rate']:g}-d{d}{v}-v{s['vis']:g}{m}-s{seed}"


def seeds_for(s):
    return range(1, (WET_SEEDS if s["vis"] else SEEDS[s["n"]]) + 1)


def all_runs():
    points = {}
    wet = [(label, a) for label, (a, _) in WET_CHECKS.items()]
    for label, s in [("reference", REFERENCE), *CHECKS.items()] + wet + [
            x for knob in KNOBS.values() for x in knob]:
        for seed in seeds_for(s):
            points[name_of(s, seed)] = (s, seed)
    # every fluid run and every N is compared with the thesis's own setting as well
    return points


def _worker_init():
    import numba
    numba.set_num_threads(1)


def compact(n, seed):
    """The compacted sample of the thesis's compaction deck for (n, seed)."""
    folder = OUT / "samples" / f"n{n}-s{seed}"
    sav = folder / "compacted.sav"
    if sav.exists():
        return str(sav)
    from trubal.batch import run_deck
    from trubal.session import Options
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    log = io.StringIO()
    t0 = time.perf_counter()
    code = run_deck(str(ROOT / COMPACTION[n]), options=Options(workdir=str(folder)), out=log,
                    err=log, parameters={"P": str(CONFINING), "SEED": str(seed)})
    if code:
        raise RuntimeError(f"compaction n={n} seed={seed} failed:\n{log.getvalue()[-2000:]}")
    (folder / "wall_s").write_text(f"{time.perf_counter() - t0:.3f}\n")
    return str(sav)


_WARM = set()     # the effects this worker process has compiled (or loaded) kernels for


def _deck(sav, s, c):
    lines = [f"restart {sav}", "gain 1.0e-8 1e-3", f"frac {s['frac']:g}"]
    if s["damp"] != THESIS["damp"] or s.get("dashpot"):
        lines.append("damp {:g} {:g} {:d} {:d}".format(*s["damp"])
                     + (f" dashpot {s['dashpot']}" if s.get("dashpot") else ""))
    if s["vis"]:
        lines.append(f"vis {s['vis']:g} method {s['method']}")
    lines += [f"grid 0 0 {-s['rate']:g} 0 0 0", f"c {c} S1MS2={CONFINING:g}"]
    return "\n".join(lines) + "\n"


def _warm_up(s, sav):
    """A few cycles of the same kind of run first, so that the wall time measured is the
    run's own and not numba's compiling or cache loading."""
    import tempfile
    from trubal.batch import run_deck
    from trubal.session import Options
    kind = (s["n"], s["vis"], s["method"], s["damp"], s.get("dashpot"))
    if kind in _WARM:
        return
    with tempfile.TemporaryDirectory() as tmp:
        deck = Path(tmp) / "warm.dat"
        deck.write_text(_deck(sav, s, 20))
        run_deck(str(deck), options=Options(workdir=tmp), out=io.StringIO(),
                 err=io.StringIO())
    _WARM.add(kind)


def triaxial(name, s, seed):
    from trubal.batch import run_deck
    from trubal.session import Options
    from trubal.sweep import summarize_run
    folder = OUT / "runs" / name
    if (folder / "result.json").exists():
        return json.loads((folder / "result.json").read_text())
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    sav = OUT / "samples" / f"n{s['n']}-s{seed}" / "compacted.sav"
    c = cycles(s)
    _warm_up(s, sav)
    deck = folder / "triaxial.dat"
    deck.write_text(_deck(sav, s, c))
    log = io.StringIO()
    t0 = time.perf_counter()
    code = run_deck(str(deck), options=Options(workdir=str(folder),
                                               history_every=max(1, c // ROWS)),
                    out=log, err=log)
    wall = time.perf_counter() - t0
    (folder / "run.log").write_text(log.getvalue())
    if code:
        raise RuntimeError(f"{name} failed:\n{log.getvalue()[-2000:]}")
    result = {"wall_s": wall, "cycles": c, "settings": {**s, "damp": list(s["damp"])},
              "seed": seed, **summarize_run(str(folder / "triaxial.history.csv"))}
    (folder / "result.json").write_text(json.dumps(result, indent=1))
    for f in folder.glob("*.sav"):
        f.unlink()
    return result


def run_all(jobs):
    runs = all_runs()
    todo = {k: v for k, v in runs.items() if not (OUT / "runs" / k / "result.json").exists()}
    print(f"{len(runs)} runs, {len(todo)} to do, on {jobs} worker(s)", flush=True)
    samples = sorted({(s["n"], seed) for s, seed in todo.values()})
    with ProcessPoolExecutor(jobs, initializer=_worker_init) as pool:
        for f in as_completed([pool.submit(compact, n, seed) for n, seed in samples]):
            f.result()
        # longest first, so that the pool does not end on one long run
        order = sorted(todo, key=lambda k: -cycles(todo[k][0]) * todo[k][0]["n"]
                       * (30 if todo[k][0]["vis"] else 1))
        futures = {pool.submit(triaxial, k, *todo[k]): k for k in order}
        for done, f in enumerate(as_completed(futures), 1):
            r = f.result()
            print(f"[{done}/{len(todo)}] {futures[f]}: {r['wall_s']:.1f} s, peak "
                  f"{r['peak_deviator']:.4g}", flush=True)


# ----- the report ---------------------------------------------------------------------------

# every run's result.json in one file kept in git, so that `--report` works from a clone
RECORD = ROOT / "bench" / "whole_test_results.json"
_RECORDED = None


def _recorded():
    global _RECORDED
    if _RECORDED is None:
        _RECORDED = json.loads(RECORD.read_text()) if RECORD.exists() else {}
    return _RECORDED


def results_of(s):
    """The results of setting s, from the runs folder, or from RECORD where a run is not
    there (a clone that has not run the study)."""
    out = []
    for seed in seeds_for(s):
        name = name_of(s, seed)
        p = OUT / "runs" / name / "result.json"
        if p.exists():
            out.append(json.loads(p.read_text()))
        elif name in _recorded():
            out.append(_recorded()[name])
    return out


def record():
    """Write RECORD from the runs on record (after a study)."""
    runs = {}
    for name in all_runs():
        p = OUT / "runs" / name / "result.json"
        if p.exists():
            runs[name] = json.loads(p.read_text())
        elif name in _recorded():
            runs[name] = _recorded()[name]
    RECORD.write_text(json.dumps(runs, indent=0, sort_keys=True) + "\n")
    print(f"wrote {RECORD.relative_to(ROOT)} ({len(runs)} runs)")


def paired(s, base):
    """{outcome: (mean difference, its standard error, seed scatter, mean)} of setting s
    against base, over the seeds both have; plus the mean wall time of s."""
    a = {r["seed"]: r for r in results_of(s)}
    b = {r["seed"]: r for r in results_of(base)}
    common = sorted(set(a) & set(b))
    alone, wall, _ = unpaired(s)
    out = {}
    for key, _, _ in OUTCOMES:
        d = np.array([a[k][key] - b[k][key] for k in common])
        n = len(d)
        out[key] = (float(d.mean()) if n else math.nan,
                    float(d.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan,
                    alone[key][2], alone[key][0])
    return out, wall, len(common)


def relative(key, value, ref_mean):
    """Errors as fractions of the reference's mean, except the angle (degrees) and the
    porosity (absolute)."""
    if key in ("friction_angle_residual_deg", "porosity_end"):
        return value
    return value / ref_mean


def unit(key):
    return {"friction_angle_residual_deg": "deg", "porosity_end": "abs."}.get(key, "rel.")


NUMERICAL = ("FRAction", "axial rate", "damping")     # knobs paired against the reference
FLUID = "lubrication method (vis 1)"


def unpaired(s):
    """{outcome: (mean, standard error of the mean, seed scatter)} over s's samples."""
    rs = results_of(s)
    out = {}
    for key, _, _ in OUTCOMES:
        x = np.array([r[key] for r in rs])
        out[key] = (float(x.mean()) if len(x) else math.nan,
                    float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan,
                    float(x.std(ddof=1)) if len(x) > 1 else math.nan)
    wall = float(np.mean([r["wall_s"] for r in rs])) if rs else math.nan
    return out, wall, len(rs)


def _cell(key, m, se, scale, digits=3, scatter=None):
    text = f"{relative(key, m, scale):+.{digits}f} ± {relative(key, se, scale):.{digits}f}"
    if scatter is not None:
        text += f" (scatter {relative(key, scatter, scale):.{digits}f})"
    return text


def report():
    ref_runs = results_of(REFERENCE)
    if not ref_runs:
        raise SystemExit("no reference runs yet: run `python -m bench whole-test` first")
    ref_mean = {k: float(np.mean([r[k] for r in ref_runs])) for k, _, _ in OUTCOMES}
    lines = ["## The whole test: which setting limits the result, and what each costs", "",
             "Regenerate with `python -m bench whole-test` (resumes; `--report` rewrites this "
             "section from the runs on record).  The thesis's drained triaxial test "
             "(`inputs/triaxial-long.dat`: confining stress 1e5, axial rate 5e-4, FRAction "
             "0.05, damping 0.5 at 0.25) on samples made by the thesis's compaction deck "
             "(`inputs/studies/compaction.dat`, 300 spheres; `compaction-1000.dat`, "
             "`compaction-3000.dat` for the larger ones) with seeds 1, 2, ..., sheared to "
             "12.8% axial strain (logarithmic; 12.0% as the history's e33), with one setting "
             "at a time moved from the thesis's value.  Each run used one core (numba threads "
             f"1), two runs at a time on this {os.cpu_count()}-CPU machine; wall times are the "
             "triaxial stage alone (kernels compiled beforehand), mean over the samples.  "
             "Outcomes as `trubal sweep` summarises a run; errors are relative to the "
             "reference's mean, except the friction angle (degrees) and the porosity "
             "(absolute).", ""]
    lines += ["### The reference and how it was checked", "",
              f"Reference: FRAction {REFERENCE['frac']:g} and axial rate "
              f"{REFERENCE['rate']:g} (half the thesis's time step, a quarter of its rate: "
              f"{cycles(REFERENCE):,} cycles), {len(ref_runs)} samples of 300 spheres.  "
              "Halving either again must move every outcome, paired sample by sample, by "
              "less than the seed scatter of single runs, at 300 spheres and at the largest "
              "sample run here (3000, scatter in the N table below):", "",
              "| check | outcome | mean change (paired) ± s.e. | seed scatter, 300 | "
              "within? |", "|---|---|---|---|---|"]
    big = unpaired(KNOBS["N"][-1][1])[0]
    converged = True
    for label, s in CHECKS.items():
        d, wall, n = paired(s, REFERENCE)
        for key, title, _ in OUTCOMES:
            m, se, sc, _ = d[key]
            limit = min(sc, big[key][2]) if np.isfinite(big[key][2]) else sc
            ok = abs(m) < limit
            converged &= bool(ok)
            lines.append(f"| {label} ({n} samples, {wall:.0f} s a run) | {title} | "
                         f"{_cell(key, m, se, ref_mean[key], 4)} {unit(key)} | "
                         f"{relative(key, sc, ref_mean[key]):.4f} | "
                         f"{'yes' if ok else 'NO'} |")
    lines += ["", "Reference values (mean over the samples ± seed scatter): " + "; ".join(
        f"{title} {ref_mean[k]:.4g} ± {np.std([r[k] for r in ref_runs], ddof=1):.2g}"
        for k, title, _ in OUTCOMES) + ".", ""]
    if not converged:
        lines += ["**Not every check passes (a NO above):** the errors below are measured "
                  "against a reference with an error of that size itself.", ""]
    table = {}
    lines += _findings(ref_mean)
    lines += ["### The time step, the rate and the damping, each alone", "",
              "Error: mean over the samples of (run - reference run of the same sample) ± "
              "its standard error: the systematic error of the setting.  Scatter: the "
              "standard deviation of single runs at that setting, the error one run carries "
              "on top, which only a larger sample brings down.  ◀ marks the thesis's "
              "setting.", "",
              "| knob | setting | wall s | " + " | ".join(t for _, t, _ in OUTCOMES) + " |",
              "|" + "---|" * (3 + len(OUTCOMES))]
    for knob in NUMERICAL:
        for label, s in KNOBS[knob]:
            d, wall, n = paired(s, REFERENCE)
            table[(knob, label)] = (d, wall, s)
            mark = " ◀" if s == THESIS else ""
            cells = [_cell(k, d[k][0], d[k][1], ref_mean[k], scatter=d[k][2])
                     for k, _, _ in OUTCOMES]
            lines.append(f"| {knob} | {label}{mark} | {wall:.1f} | " + " | ".join(cells)
                         + " |")
    lines += [""]
    lines += _size_rows(ref_mean, table)
    lines += _fluid_rows(ref_mean, table)
    lines += _pick_table(table, ref_mean)
    lines += _figures(table, ref_mean)
    _write_section("\n".join(lines) + "\n")


# the thesis's sample: 100 spheres of radius 15 and 200 of radius 10, density 1000
SAMPLE_RADII = np.repeat([15.0, 10.0], [100, 200])
SAMPLE_MASSES = 1000.0 * 4.0 / 3.0 * np.pi * SAMPLE_RADII ** 3


def inertial_of(s):
    """The inertial number (trubal.engine.measure.inertial_number, as PRint Info gives it) of
    setting s's axial rate on the thesis's sample at the runs' mean pressure at the end (the
    lateral rates are small beside the axial)."""
    from trubal.engine.measure import inertial_number
    rs = results_of(s)
    p = float(np.mean([r["residual_mean_stress"] for r in rs])) if rs else math.nan
    return inertial_number(np.array([0.0, 0.0, -s["rate"], 0.0]), SAMPLE_RADII,
                           SAMPLE_MASSES, -p * np.eye(3))[0]


def quasi_static_limit(target=0.01):
    """The inertial number at which the rate knob's systematic peak-deviator error (the
    paired mean) rises through ``target``, interpolated log-log between the two measured
    rates either side, searched from the fastest rate down."""
    pts = []
    ref = unpaired(REFERENCE)[0]["peak_deviator"][0]
    for _, s in KNOBS["axial rate"]:
        d = paired(s, REFERENCE)[0]["peak_deviator"]
        pts.append((inertial_of(s), max(abs(d[0]) / ref, 1e-6)))
    pts.sort()
    for (i0, e0), (i1, e1) in reversed(list(zip(pts, pts[1:]))):
        if e0 <= target < e1:
            f = math.log(target / e0) / math.log(e1 / e0)
            return i0 * (i1 / i0) ** f, pts
    return math.nan, pts


def _findings(ref_mean):
    from trubal.engine.measure import QUASI_STATIC_INERTIAL
    key = "peak_deviator"
    ref = ref_mean[key]
    th = paired(THESIS, REFERENCE)[0][key]
    mass_only = paired(dict(THESIS, damp=(0.5, 0.25, 0, 1)), REFERENCE)[0][key]
    sizes = {s["n"]: unpaired(s)[0][key] for _, s in KNOBS["N"]}
    big = max(sizes)
    bias = (sizes[300][0] - sizes[big][0]) / ref
    bias_se = math.hypot(sizes[300][1], sizes[big][1]) / ref
    fluid = paired(dict(THESIS, vis=1.0, method="database"), THESIS)[0][key]
    implicit = paired(dict(THESIS, dashpot="implicit"), REFERENCE)[0][key]
    by_frac = [paired(st, REFERENCE)[0][key][0] for _, st in KNOBS["FRAction"]]
    frac_spread = (max(by_frac) - min(by_frac)) / ref
    limit, pts = quasi_static_limit()
    return ["### What limits the thesis's own result", "",
            f"- **A single 300-sphere run's seed scatter: {sizes[300][2] / ref:.1%}** of the "
            f"peak deviator (one standard deviation), falling to {sizes[big][2] / ref:.1%} at "
            f"{big:,} spheres.  It is the largest error of any one result the thesis reports.",
            f"- **The sample size's bias: the 300-sphere mean is {bias:+.1%} ± {bias_se:.1%} "
            f"against the {big:,}-sphere mean** at the same settings (" + ", ".join(
                f"{n:,}: {(v[0] - sizes[big][0]) / ref:+.1%} ± "
                f"{math.hypot(v[1], sizes[big][1]) / ref:.1%}"
                for n, v in sorted(sizes.items()) if n != big) + "): "
            + ("the means fall with the size, so small periodic samples look stronger at "
               "their peak." if bias > 2 * bias_se else
               "the means rise with the size, so small periodic samples look weaker at "
               "their peak." if bias < -2 * bias_se else
               "within two standard errors of zero, so no size bias is measurable with "
               "these samples."),
            f"- **The loading rate with the thesis's damping: {th[0] / ref:+.1%} ± "
            f"{th[1] / ref:.1%}** against the reference, paired.  Part of it is the "
            "damping's viscous stress, which grows with the rate: the same run with the mass "
            f"part only is {mass_only[0] / ref:+.1%} ± {mass_only[1] / ref:.1%}.  The time "
            f"step hardly matters: the four FRActions from 0.1 to 0.0125 give peaks within "
            f"{frac_spread:.1e} of the reference's of each other, because the default "
            "explicit normal dashpot applies the same force at any step.  The implicit dashpots (`DASHPOT implicit`, "
            f"trubal's only form before the variants) give {implicit[0] / ref:+.1%} ± "
            f"{implicit[1] / ref:.1%}: integrated against the spheres' masses, they take "
            "off less of the viscous force the longer the step, so with them the result "
            "depends on FRAction as well as on the rate (the whole test of commit 3166740, "
            "made with them, found a smaller FRAction further from the reference; "
            "docs/physics.md, 'Dashpot variants').",
            f"- **The pore fluid at viscosity 1 moves the peak deviator by "
            f"{fluid[0] / ref:+.1e}** (paired, ± {fluid[1] / ref:.0e}), and the methods "
            "differ from each other by less still: at the thesis's viscosity and rate the "
            "fluid is far below every numerical error above (see 'The pore fluid' below).",
            f"- **Quasi-static limit.**  The rate's systematic error (paired mean) rises "
            f"through 1% of the peak deviator at an inertial number of about {limit:.1e} "
            "(log-log between the measured rates: "
            + ", ".join(f"I = {i:.2e}: {e:.1%}" for i, e in pts)
            + f"); trubal's Cycle warns, once a session, above {QUASI_STATIC_INERTIAL:g} "
            "(`trubal.engine.measure.QUASI_STATIC_INERTIAL`), and PRint Info shows the "
            "inertial number.  The thesis's decks run at I = "
            f"{inertial_of(THESIS):.1e}.", ""]


def _size_rows(ref_mean, table):
    """The sample size at the thesis's settings: mean, its standard error and the seed
    scatter of single runs at each N, and each N's mean less the largest's (a size bias)."""
    points = KNOBS["N"]
    stats = [(label, s, *unpaired(s)) for label, s in points]
    largest = stats[-1][2]
    out = ["### The sample size", "",
           "At the thesis's settings.  Mean ± its standard error over the samples, and the "
           "seed scatter of single runs; 'against the largest' is each size's mean less the "
           "largest size's (different samples, so the standard errors add), a size bias that "
           "a converged time step and rate leave in place.", "",
           "| N | samples | wall s | outcome | mean ± s.e. | seed scatter | against the "
           "largest |", "|---|---|---|---|---|---|---|"]
    for label, s, d, wall, n in stats:
        table[("N", label)] = ({k: (d[k][0] - largest[k][0],
                                    math.hypot(d[k][1], largest[k][1]), d[k][2], d[k][0])
                                for k in d}, wall, s)
        for key, title, _ in OUTCOMES:
            m, se, sc = d[key]
            shift = m - largest[key][0]
            out.append(f"| {s['n']} | {n} | {wall:.1f} | {title} | {m:.4g} ± {se:.2g} | "
                       f"{relative(key, sc, ref_mean[key]):.4f} {unit(key)} | "
                       f"{_cell(key, shift, math.hypot(se, largest[key][1]), ref_mean[key])}"
                       f" |")
    out.append("")
    return out


def _fluid_rows(ref_mean, table):
    """The fluid's own effect at the thesis's settings, and each method against the finest
    one affordable over the whole test, paired by sample."""
    wet = {label: s for label, s in KNOBS[FLUID]}
    finest = wet["vis 1 direct grid 10"]
    rows = [("the fluid itself: vis 1 database - dry", wet["vis 1 database"], THESIS)]
    rows += [(f"{label} - vis 1 direct grid 10", s, finest) for label, s in wet.items()
             if s is not finest]
    out = ["### The pore fluid at viscosity 1", "",
           "Paired by sample at the thesis's settings: how much the fluid moves each outcome "
           "(physics, not error), and how far each method is from the finest one that a "
           "whole test affords here, the direct method on a 10 x 10 grid (20 x 20 and "
           "40 x 40 take about 4 and 25 times as long again: 'Whole triaxial run' below "
           "compares them over 1000 cycles).  The wet test's own reference is the dry "
           "reference's time step and rate with the fluid on (database method); the viscous "
           "forces are proportional to the loading rate, so it can only come nearer the dry "
           "one, and the row below shows it does.", "",
           "| difference | samples | wall s | " + " | ".join(t for _, t, _ in OUTCOMES)
           + " |", "|" + "---|" * (3 + len(OUTCOMES))]
    for label, s, base in rows:
        d, wall, n = paired(s, base)
        if base is finest:
            table[(FLUID, label.split(" - ")[0])] = (d, wall, s)
        cells = [_cell(k, d[k][0], d[k][1], ref_mean[k], 5) for k, _, _ in OUTCOMES]
        out.append(f"| {label} | {n} | {wall:.1f} | " + " | ".join(cells) + " |")
    for label, (s, base) in WET_CHECKS.items():
        d, wall, n = paired(s, base)
        cells = [_cell(k, d[k][0], d[k][1], ref_mean[k], 5) for k, _, _ in OUTCOMES]
        out.append(f"| {label} | {n} | {wall:.1f} | " + " | ".join(cells) + " |")
    out.append(f"\nThe direct method on a 10 x 10 grid took {unpaired(finest)[1]:.0f} s a run.  "
               "The last "
               "two rows are the wet test's own reference (the dry reference's time step and "
               "rate, with the fluid) against the dry one, and its time step halved at the "
               "thesis's rate.\n")
    return out


def _pick_table(table, ref_mean):
    """For each target on the peak deviator: the cheapest setting whose systematic error is
    within it, and the sample size whose seed scatter is."""
    key = "peak_deviator"
    n_stats = {s["n"]: d[key] for (knob, _), (d, _, s) in table.items() if knob == "N"}
    out = ["### Picking settings: the peak deviator within 5%, 2%, 1%", "",
           "Systematic: the cheapest measured setting of the time step, rate or damping "
           "whose |mean error| + its standard error is within the target (each run keeps "
           "the thesis's other settings, so their error is included).  Statistical: the "
           "sample size whose seed scatter of one run is within the target, from the "
           "scatter measured at each N scaled as 1/sqrt(N) from the nearest larger "
           "measured size; or the number of 300-sphere runs to average.  A size bias, where "
           "the sample size table shows one, comes on top of both columns, so a target below "
           "it needs a larger sample whatever else is chosen.", "",
           "| target | cheapest setting within it | wall s | spheres for one run's scatter "
           "| or 300-sphere runs averaged |", "|---|---|---|---|---|"]
    sc = {n: v[2] / ref_mean[key] for n, v in n_stats.items() if np.isfinite(v[2])}
    for target in (0.05, 0.02, 0.01):
        best = None
        for (knob, label), (d, wall, s) in table.items():
            if knob not in NUMERICAL or not np.isfinite(d[key][0]):
                continue
            err = (abs(d[key][0]) + np.nan_to_num(d[key][1])) / ref_mean[key]
            if err <= target and (best is None or wall < best[1]):
                best = (f"{knob}: {label}" + (" (thesis)" if s == THESIS else ""), wall)
        need, runs = "-", "-"
        if sc:
            n_ok = [n for n in sorted(sc) if sc[n] <= target]
            if n_ok:
                need = f"{n_ok[0]:,} (measured: scatter {sc[n_ok[0]]:.3f})"
            else:
                n_top = max(sc)
                need = f"about {int(math.ceil(n_top * (sc[n_top] / target) ** 2)):,}"
            if 300 in sc:
                runs = str(int(math.ceil((sc[300] / target) ** 2)))
        if best is None:
            out.append(f"| {target:.0%} | none measured | - | {need} | {runs} |")
        else:
            out.append(f"| {target:.0%} | {best[0]} | {best[1]:.1f} | {need} | {runs} |")
    out.append("")
    return out


def _figures(table, ref_mean):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    FIGURES.mkdir(parents=True, exist_ok=True)
    out = ["### Figures: error against wall time, one curve per setting", "",
           "Time step, rate and damping: |systematic error| (the bar its standard error) "
           "against the run's wall time.  Lubrication method: |difference| from the direct "
           "method on a 10 x 10 grid.  Sample size: the seed scatter of one run (open "
           "squares) and |bias against the largest N| (crosses).  The star is the thesis's "
           "deck.", ""]
    for key, title, _ in OUTCOMES:
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        floor = 1e-6
        for knob in (*NUMERICAL, FLUID):
            pts = sorted((wall, abs(relative(key, d[key][0], ref_mean[key])),
                          relative(key, d[key][1], ref_mean[key]), s == THESIS)
                         for (k, _), (d, wall, s) in table.items()
                         if k == knob and np.isfinite(d[key][0]) and np.isfinite(wall))
            if not pts:
                continue
            w, e, se, th = map(np.array, zip(*pts))
            # the damping variants are not a sequence: points, not a curve
            ax.errorbar(w, np.maximum(e, floor), yerr=np.nan_to_num(se), marker="o",
                        capsize=3, label=knob, linestyle="none" if knob == "damping" else "-")
            if th.any():
                ax.plot(w[th], np.maximum(e[th], floor), "k*", markersize=14, zorder=5)
        pts = sorted((wall, relative(key, d[key][2], ref_mean[key]),
                      abs(relative(key, d[key][0], ref_mean[key])), s["n"])
                     for (k, _), (d, wall, s) in table.items() if k == "N"
                     and np.isfinite(wall))
        if pts:
            w, scat, bias, n = map(np.array, zip(*pts))
            ax.plot(w, scat, "s--", mfc="none", color="0.3", label="N: seed scatter")
            ax.plot(w[:-1], np.maximum(bias[:-1], floor), "x:", color="0.3",
                    label="N: bias against the largest")
            for wi, si, ni in zip(w, scat, n):
                ax.annotate(f"N {ni}", (wi, si), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time of the triaxial run (s, one core)")
        ax.set_ylabel(f"|error| ({unit(key)})")
        ax.set_title(title)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = FIGURES / f"whole_test_{key}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(f"![{title}: error against wall time](figures/{path.name})")
        out.append("")
    return out


def _write_section(text):
    doc = DOC.read_text()
    start = doc.find("## The whole test")
    if start < 0:
        first = doc.find("\n## ")
        doc = doc[:first + 1] + text + "\n" + doc[first + 1:]
    else:
        end = doc.find("\n## ", start + 1)
        doc = doc[:start] + text + ("\n" + doc[end + 1:] if end >= 0 else "")
    DOC.write_text(doc)
    print(f"wrote {DOC.relative_to(ROOT)} (section 'The whole test') and "
          f"{FIGURES.relative_to(ROOT)}/whole_test_*.png")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bench whole-test", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--report", action="store_true", help="only rewrite the docs section")
    ap.add_argument("--list", action="store_true", help="list the runs and their cycles")
    a = ap.parse_args(argv)
    if a.list:
        for k, (s, seed) in all_runs().items():
            print(f"{k:60s} {cycles(s):>9,d} cycles")
        return 0
    if not a.report:
        run_all(a.jobs)
        record()
    report()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
