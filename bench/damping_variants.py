"""The thesis's sample under each way of writing TRUBAL's contact dashpots:
`python -m bench damping`.

For every dashpot variant of `DAmping ... DASHPOT v` (trubal/engine/dashpots.py) and seed, the
thesis's compaction deck (inputs/studies/compaction.dat, P = -1e5, its `damp .5 .25 0 0` line
given the variant) and then its triaxial test to 12.8% axial strain (restart, `gain 1.0e-8
1e-3`, `frac 0.05`, `grid 0 0 -5e-4`, S1MS2 = -1e5; the damping comes with the snapshot).
At the deck's FRAction 0.05 the explicit variants with a shear dashpot (ball, increment) are
past the limit a Cycle accepts (dashpots.EXPLICIT_DASHPOT_LIMITS): the study lifts that check
for those runs, to show what it prevents, and runs them again at FRAction 0.025 with twice the
cycles of each `c` (the same strains), where they pass it.
Outcomes: did it run (or stop unstable), the porosity at 1e5, the mean stress at the end of the
constant-rate stage, peak deviator and its strain, softening after the peak, volumetric strain,
and the three coordination numbers' paths, against the thesis's 0.365 and 5.5 -> 4.2.

Resumable: each run leaves bench/results/damping/<variant>-s<seed>/result.json; the gathered
results go to bench/damping_results.json (kept in git), from which `--report` rewrites the
section "Dashpot variants" of docs/physics.md and docs/figures/damping_variants.png.
"""
from __future__ import annotations

import argparse
import io
import json
import math
import shutil
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "bench" / "results" / "damping"
RESULTS = ROOT / "bench" / "damping_results.json"
DOC = ROOT / "docs" / "physics.md"
FIGURE = ROOT / "docs" / "figures" / "damping_variants.png"
SECTION = "## Dashpot variants"

VARIANTS = ["implicit", "ball", "normal", "increment"]
# (variant, FRAction): the deck's time step for each, and half of it for the two that need it
SETTINGS = [(v, 0.05) for v in VARIANTS] + [("ball", 0.025), ("increment", 0.025),
                                              ("normal", 0.025)]
SEEDS = [1, 2, 3]
CONFINING = -1.0e5
TRIAXIAL_CYCLES = 25000            # 12.8% axial strain at rate 5e-4 and FRAction 0.05
RATE_STAGE_END = 4400              # the compaction deck's constant-rate stage: 22 x `c 200`
                                   # (at FRAction 0.05)
THESIS_POROSITY = 0.365
THESIS_COORDINATION = (5.5, 4.2)
COORDINATIONS = ("coordination", "coordination_mechanical", "coordination_loaded")


def _worker_init():
    import numba
    numba.set_num_threads(1)


def compaction_deck(variant, frac):
    """The study's compaction deck, with its DAmping line given the variant, and at another
    FRAction each `c 200` made the cycles of the same strain."""
    text = (ROOT / "inputs" / "studies" / "compaction.dat").read_text()
    line = "damp .5 .25 0 0\n"
    assert text.count(line) == 1 and text.count("frac 0.05\n") == 1
    text = text.replace(line, f"damp .5 .25 0 0 dashpot {variant}\n")
    scale = 0.05 / frac
    return text.replace("frac 0.05\n", f"frac {frac:g}\n").replace(
        "\nc 200", f"\nc {int(round(200 * scale))}")


def triaxial_deck(sav, frac):
    c = int(round(TRIAXIAL_CYCLES * 0.05 / frac))
    return (f"restart {sav}\ngain 1.0e-8 1e-3\nfrac {frac:g}\ngrid 0 0 -5e-4 0 0 0\n"
            f"c {c} S1MS2={CONFINING:g}\n")


def _lifted(variant, frac):
    """Whether this run needs the explicit-dashpot check lifted."""
    from trubal.engine.laws.dashpots import VARIANTS as V, explicit_dashpot_load
    # the thesis's deck: beta = 0.5 / (2 pi 0.25), kn = ks = 2e8, lightest mass (radius 10,
    # density 1000), critical step 2 sqrt(m / 4e8)
    m = 1000.0 * 4.0 / 3.0 * math.pi * 10.0 ** 3
    dt = frac * 2.0 * math.sqrt(m / 4e8)
    load = explicit_dashpot_load(V[variant], 0.5 / (2 * math.pi * 0.25), 2e8, 2e8, dt, m)
    from trubal.engine.laws.dashpots import EXPLICIT_DASHPOT_LIMITS
    return load > EXPLICIT_DASHPOT_LIMITS[V[variant]]


def _name(variant, frac, seed):
    return f"{variant}-f{frac:g}-s{seed}"


def _path(h, k):
    """(start, at the peak deviator, end) of column k of history h."""
    peak = int(np.argmax(-h["deviator"]))
    return [float(h[k][0]), float(h[k][peak]), float(h[k][-1])]


def one_run(variant, frac, seed):
    from trubal.batch import run_deck
    from trubal.history import read
    from trubal.session import Options
    from trubal.sweep import summarize_run
    folder = OUT / _name(variant, frac, seed)
    if (folder / "result.json").exists():
        return json.loads((folder / "result.json").read_text())
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    result = {"variant": variant, "frac": frac, "seed": seed, "lifted": _lifted(variant, frac)}
    if result["lifted"]:
        import trubal.engine.simulation as engine
        engine.EXPLICIT_DASHPOT_LIMITS = (math.inf,) * 4      # (this worker process only)
    deck = folder / "compaction.dat"
    deck.write_text(compaction_deck(variant, frac))
    log = io.StringIO()
    t0 = time.perf_counter()
    code = run_deck(str(deck), options=Options(workdir=str(folder)), out=log, err=log,
                    parameters={"P": str(CONFINING), "SEED": str(seed)})
    result["compaction_wall_s"] = time.perf_counter() - t0
    (folder / "compaction.log").write_text(log.getvalue())
    result["compaction_code"] = code
    if code == 0:
        h = read(str(folder / "compaction.history.csv"))
        rate = np.flatnonzero(h["cycle"] <= RATE_STAGE_END * 0.05 / frac)
        result["mean_stress_rate_end"] = -float(h["mean_stress"][rate[-1]])
        result["porosity_compacted"] = float(h["porosity"][-1])
        result["unbalanced_compacted"] = float(h["unbalanced_force"][-1])
        result["kinetic_energy_compacted"] = float(h["kinetic_energy"][-1])
        for k in COORDINATIONS:
            result[f"{k}_compacted"] = float(h[k][-1])
        deck = folder / "triaxial.dat"
        deck.write_text(triaxial_deck(folder / "compacted.sav", frac))
        log = io.StringIO()
        t0 = time.perf_counter()
        code = run_deck(str(deck), options=Options(workdir=str(folder),
                                                   history_every=int(25 * 0.05 / frac)),
                        out=log, err=log)
        result["triaxial_wall_s"] = time.perf_counter() - t0
        (folder / "triaxial.log").write_text(log.getvalue())
        result["triaxial_code"] = code
        if code == 0:
            path = str(folder / "triaxial.history.csv")
            s = summarize_run(path)
            h = read(path)
            result.update(s)
            q = -h["deviator"]
            result["softening"] = (s["peak_deviator"] - s["residual_deviator"]) / \
                s["peak_deviator"]
            result["volumetric_strain_at_peak"] = float(-h["volumetric_strain"][np.argmax(q)])
            result["volumetric_strain_min"] = float(np.min(-h["volumetric_strain"]))
            result["unbalanced_triaxial_median"] = float(np.median(h["unbalanced_force"]))
            for k in COORDINATIONS:
                result[f"{k}_path"] = _path(h, k)
            keep = np.linspace(0, h["cycle"].size - 1, 200).astype(int)
            result["curve"] = {"axial_strain": (-h["e33"][keep]).tolist(),
                               "deviator": q[keep].tolist(),
                               "volumetric_strain": (-h["volumetric_strain"][keep]).tolist(),
                               **{k: h[k][keep].tolist() for k in COORDINATIONS}}
    for f in folder.glob("*.sav"):
        f.unlink()
    (folder / "result.json").write_text(json.dumps(result, indent=1))
    return result


def run_all(jobs):
    todo = [(v, f, s) for v, f in SETTINGS for s in SEEDS
            if not (OUT / _name(v, f, s) / "result.json").exists()]
    print(f"{len(SETTINGS) * len(SEEDS)} runs, {len(todo)} to do, on {jobs} worker(s)",
          flush=True)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(jobs, initializer=_worker_init) as pool:
        futures = [pool.submit(one_run, v, f, s) for v, f, s in todo]
        for fut in as_completed(futures):
            r = fut.result()
            print(f"  {r['variant']:9s} frac {r['frac']:<6g} seed {r['seed']}: compaction rc "
                  f"{r['compaction_code']}, triaxial rc {r.get('triaxial_code', '-')} "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
    gathered = [json.loads((OUT / _name(v, f, s) / "result.json").read_text())
                for v, f in SETTINGS for s in SEEDS]
    RESULTS.write_text(json.dumps(gathered, indent=1) + "\n")


def _mean_se(values):
    v = np.array([x for x in values if x is not None and math.isfinite(x)], float)
    if v.size == 0:
        return float("nan"), float("nan"), 0
    se = float(np.std(v, ddof=1) / math.sqrt(v.size)) if v.size > 1 else float("nan")
    return float(np.mean(v)), se, v.size


def _cell(values, fmt):
    m, se, n = _mean_se(values)
    if n == 0:
        return "-"
    return (fmt.format(m) + (" ± " + fmt.format(se) if math.isfinite(se) else "")
            + ("" if n == len(SEEDS) else f" ({n} of {len(SEEDS)})"))


# a run is quiet when the compacted sample, held at 1e5 by the servo, is in equilibrium: its
# unbalanced-force ratio then falls to 1e-3 or less; a dashpot that pumps energy keeps it
# near 1
QUIET = 1e-2


def _stability(rs):
    stopped = [r for r in rs if r["compaction_code"] or r.get("triaxial_code")]
    loud = [r for r in rs if not r["compaction_code"]
            and not r.get("unbalanced_compacted", 1.0) <= QUIET]
    if not stopped and not loud:
        return f"yes ({len(rs)} of {len(rs)})"
    parts = []
    if stopped:
        parts.append(f"{len(stopped)} stopped")
    if loud:
        parts.append(f"{len(loud)} of {len(rs)} never settle")
    return "no: " + ", ".join(parts)


def _label(v, f, rs):
    return f"`{v}`, FRAction {f:g}" + (" (check lifted)" if rs and rs[0]["lifted"] else "")


def _groups(results):
    return [((v, f), [r for r in results if r["variant"] == v and r["frac"] == f])
            for v, f in SETTINGS]


def table(results):
    head = ("| variant | runs stably | unbalanced force, compacted | porosity at 1e5 | mean "
            "stress, end of the rate stage (kPa) | peak q (kPa) | axial strain at peak (%) "
            "| softening (%) | vol. strain at peak / end (%) |")
    rows = [head, "|" + "---|" * 9]
    for (v, f), rs in _groups(results):
        ok = [r for r in rs if r.get("triaxial_code") == 0]
        vol = (_cell([100 * r["volumetric_strain_at_peak"] for r in ok], "{:.2f}") + " / "
               + _cell([100 * r["final_volumetric_strain"] for r in ok], "{:.2f}")) if ok \
            else "-"
        rows.append(
            f"| {_label(v, f, rs)} | {_stability(rs)} | "
            f"{_cell([r.get('unbalanced_compacted') for r in rs], '{:.1e}')} | "
            f"{_cell([r.get('porosity_compacted') for r in rs], '{:.4f}')} | "
            f"{_cell([r.get('mean_stress_rate_end', float('nan')) / 1e3 for r in rs], '{:.0f}')}"
            f" | {_cell([r['peak_deviator'] / 1e3 for r in ok], '{:.1f}')} | "
            f"{_cell([100 * r['axial_strain_at_peak'] for r in ok], '{:.2f}')} | "
            f"{_cell([100 * r['softening'] for r in ok], '{:.1f}')} | {vol} |")
    rows.append(f"| thesis | | | {THESIS_POROSITY} | | | | softens | dilates after the peak |")
    coord = ["| variant | definition | after compaction | triaxial start | at peak | end |",
             "|---|---|---|---|---|---|"]
    for (v, f), rs in _groups(results):
        ok = [r for r in rs if r.get("triaxial_code") == 0]
        for k in COORDINATIONS:
            cells = [_cell([r[f"{k}_path"][i] for r in ok], "{:.2f}") for i in range(3)]
            coord.append(f"| {_label(v, f, rs)} | `{k}` | "
                         f"{_cell([r.get(f'{k}_compacted') for r in rs], '{:.2f}')} | "
                         + " | ".join(cells) + " |")
    coord.append(f"| thesis | | | {THESIS_COORDINATION[0]} | | {THESIS_COORDINATION[1]} |")
    return "\n".join(rows), "\n".join(coord)


def figure(results):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    styles = {s: (f"C{k}", "-" if s[1] == 0.05 else "--") for k, s in enumerate(SETTINGS)}
    for r in results:
        if "curve" not in r:
            continue
        color, ls = styles[(r["variant"], r["frac"])]
        c = r["curve"]
        kw = dict(color=color, ls=ls, lw=1, alpha=0.8,
                  label=(f"{r['variant']}, FRAction {r['frac']:g}"
                         + (" (past the limit)" if r["lifted"] else ""))
                  if r["seed"] == SEEDS[0] else None)
        e = 100 * np.array(c["axial_strain"])
        axes[0].plot(e, np.array(c["deviator"]) / 1e3, **kw)
        axes[1].plot(e, 100 * np.array(c["volumetric_strain"]), **kw)
        axes[2].plot(e, c["coordination_mechanical"], **kw)
    axes[0].set_ylabel("deviator q (kPa)")
    axes[1].set_ylabel("volumetric strain (%, compression +)")
    axes[2].set_ylabel("coordination without rattlers")
    for z in THESIS_COORDINATION:
        axes[2].axhline(z, color="k", lw=0.6, ls=":")
    for ax in axes:
        ax.set_xlabel("axial strain (%)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("The thesis's triaxial test under each dashpot variant (3 seeds each; "
                 "dotted: the thesis's coordination 5.5 and 4.2)")
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=110)
    plt.close(fig)


BEGIN, END = "<!-- damping-variants: begin -->", "<!-- damping-variants: end -->"


def report():
    """Print the tables, draw the figure, and put both tables between the markers of
    docs/physics.md (the prose around them is written by hand)."""
    results = json.loads(RESULTS.read_text())
    main_table, coord_table = table(results)
    print(main_table)
    print()
    print(coord_table)
    figure(results)
    walls = [r.get("compaction_wall_s", 0.0) + r.get("triaxial_wall_s", 0.0) for r in results]
    block = (f"{BEGIN}\n{main_table}\n\nCoordination numbers (history columns "
             f"`coordination`, `coordination_mechanical`, `coordination_loaded`):\n\n"
             f"{coord_table}\n\n{len(results)} runs, {sum(walls) / 60:.1f} min of one core "
             f"(`python -m bench damping`).\n{END}")
    text = DOC.read_text()
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN)] + block + text[text.index(END) + len(END):]
        DOC.write_text(text)
    else:
        print(f"(no markers in {DOC.relative_to(ROOT)}: the tables are not written there)")
    return main_table, coord_table


def cost(snapshot, rounds=2):
    """Particle-steps per second of each variant on a compacted sample (full Rayleigh damping
    at the thesis's values, FRAction 0.05), 1 and 2 threads, best of 3 x 1000 cycles."""
    import numba
    from trubal.engine.simulation import Simulation
    for _ in range(rounds):
        for variant in VARIANTS:
            for threads in (1, 2):
                numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
                sim = Simulation.from_snapshot(snapshot)[0]
                sim.scene.contacts.valid = False
                sim.set_damping(0.5, 0.25, 0, 0, variant)
                sim.set_time_step_fraction(0.05)
                if variant in ("ball", "increment"):
                    import trubal.engine.simulation as engine
                    engine.EXPLICIT_DASHPOT_LIMITS = (math.inf,) * 4   # cost only
                sim.cycle(300)
                best = math.inf
                for _ in range(3):
                    t0 = time.perf_counter()
                    sim.cycle(1000)
                    best = min(best, time.perf_counter() - t0)
                print(f"  {variant:9s} {threads} thread(s): "
                      f"{sim.scene.spheres.count * 1000 / best / 1e6:.2f} M particle-steps/s",
                      flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bench damping", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report", action="store_true", help="only redraw from the results file")
    ap.add_argument("--cost", metavar="SNAPSHOT",
                    help="only time each variant on a compacted sample (e.g. the whole test's "
                         "bench/results/whole-test/samples/n3000-s1/compacted.sav)")
    a = ap.parse_args(argv)
    if a.cost:
        cost(a.cost)
        return
    if not a.report:
        run_all(a.jobs)
    report()


if __name__ == "__main__":
    main()
