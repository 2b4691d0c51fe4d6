"""Accuracy and cost of the lubrication methods; regenerates docs/accuracy.md.

Run:  python bench/lubrication_accuracy.py   (about a minute on 2 cores)

Writes docs/accuracy.md (markdown tables) and docs/accuracy_lubrication.png.
The section for the whole-triaxial-run comparison is kept as a marked
placeholder that the engine integration fills in.
"""

import os
import re
import platform
import sys
import time

import numpy as np
from numba import njit

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from trubal.lubrication import (M_CLOSED, M_DATABASE, M_DIRECT,  # noqa: E402
                                M_THESIS, default_params, pair_force,
                                solve_pair, work_size)
from trubal.lubrication.closed_form import squeeze_force  # noqa: E402
from trubal.lubrication.database import get_database  # noqa: E402

DOCS = os.path.join(ROOT, "docs")
GRIDS = (10, 20, 40, 80)
RNG = np.random.default_rng(2024)


@njit(cache=True)
def _loop(method, n_rep, states, grid, params, work):
    """Run pair_force over a state list n_rep times (timing in numba)."""
    acc = 0.0
    for r in range(n_rep):
        for k in range(states.shape[0]):
            s = states[k]
            out = pair_force(method, s[0], s[1], s[2], s[3], s[4], s[5],
                             s[6], s[7], s[8], s[9], s[10], grid, params,
                             work)
            acc += out[0]
    return acc


def time_per_call(method, states, grid, params, work, min_time=0.3):
    states = np.ascontiguousarray(states, dtype=np.float64)
    _loop(method, 1, states[:1], grid, params, work)   # compile / warm
    n_rep = 1
    while True:
        t0 = time.perf_counter()
        _loop(method, n_rep, states, grid, params, work)
        dt = time.perf_counter() - t0
        if dt > min_time or n_rep > 1e6:
            return dt / (n_rep * states.shape[0]) * 1e6
        n_rep *= 4


def state(r1=10., r2=10., h0=0.5, w=-1.0, ux=0., uy=0., wx1=0., wy1=0.,
          wx2=0., wy2=0., eta=1.0):
    return np.array([r1, r2, h0, w, ux, uy, wx1, wy1, wx2, wy2, eta])


def fz_of(method, st, grid, params=None, work=None):
    params = default_params() if params is None else params
    work = np.zeros(work_size(grid)) if work is None else work
    return pair_force(method, *st, grid, params, work)


def squeeze_table():
    rows = []
    curves = {}
    for h0 in (0.1, 0.5, 1.0):
        ex = squeeze_force(10., 10., h0, -1., 1., 0.1, 1., True)
        st = state(h0=h0)
        t_closed = time_per_call(M_CLOSED, st[None, :], 20, default_params(),
                                 np.zeros(1))
        rows.append((h0, "closed", "-", 0.0, t_closed, 0))
        for name, code in (("direct", M_DIRECT), ("thesis", M_THESIS)):
            for n in GRIDS:
                r = fz_of(code, st, n)
                t = time_per_call(code, st[None, :], n, default_params(),
                                  np.zeros(work_size(n)))
                err = r[0] / ex - 1.0
                rows.append((h0, name, n, err, t, r[3]))
                curves.setdefault((name, h0), []).append((t, abs(err)))
    return rows, curves


def sliding_table():
    """Rotation/sliding states: error against the 160 x 160 direct solve."""
    cases = {
        "rolling U=1, h0=0.5": state(h0=0.5, w=0.0, wy1=0.1),
        "rolling U=1, h0=0.1": state(h0=0.1, w=0.0, wy1=0.1),
        "mixed 10/15, h0=0.3": state(r2=15., h0=0.3, w=-0.01, ux=0.004,
                                     wx1=0.001, wy1=-0.002, wx2=0.003,
                                     wy2=0.0017),
        "flattened h0=-0.2, rot": state(h0=-0.2, w=-0.005, wx2=0.01,
                                        wy2=0.004),
    }
    rows = []
    curves = {}
    for label, st in cases.items():
        ref = fz_of(M_DIRECT, st, 160, default_params(tol=1e-10,
                                                      max_iter=100000))[0]
        for name, code, cav in (("direct", M_DIRECT, 0),
                                ("thesis", M_THESIS, 0),
                                ("thesis+projected", M_THESIS, 1)):
            for n in GRIDS:
                pr = default_params(cavitation=cav)
                r = fz_of(code, st, n, pr)
                t = time_per_call(code, st[None, :], n, pr,
                                  np.zeros(work_size(n)), min_time=0.1)
                rows.append((label, name, n, r[0] / ref - 1.0, t, r[3]))
                curves.setdefault((name, label), []).append(
                    (t, abs(r[0] / ref - 1.0)))
    return rows, curves


def warm_table():
    """20 x 20: thesis GS vs conservative SOR, cold and warm-started on a
    sequence of states that drift by 1 % per step (like DEM steps)."""
    n = 20
    base = state(h0=0.3, w=-0.01, wy1=0.002, wx2=-0.001)
    seq = []
    for k in range(200):
        s = base.copy()
        s[2] = 0.3 - 0.0005 * k
        s[3] = -0.01 * (1 + 0.01 * np.sin(k / 7.0))
        seq.append(s)
    seq = np.array(seq)
    out = []
    for name, code, warm, tol in (
            ("thesis GS (cold)", M_THESIS, 0, 1e-8),
            ("conservative SOR (cold)", M_DIRECT, 0, 1e-8),
            ("conservative SOR (warm)", M_DIRECT, 1, 1e-8),
            ("conservative SOR (warm, rescaled)", M_DIRECT, 2, 1e-8),
            ("conservative SOR (warm, rescaled, TOL 1e-5: the engine's default)", M_DIRECT,
             2, 1e-5)):
        params = default_params(warm=warm, tol=tol)
        work = np.zeros(work_size(n))
        its = [pair_force(code, *s, n, params, work)[3] for s in seq]
        t = time_per_call(code, seq, n, params, work)
        out.append((name, t, float(np.mean(its))))
    return out


def random_states(n, r1=10.0, r2=10.0):
    h = RNG.uniform(-1.0, 0.25, n)
    w = RNG.uniform(-0.05, 0.03, n)
    tx = RNG.uniform(0.0, 0.02, n)
    ty = RNG.uniform(0.0, 0.02, n)
    return h, w, tx, ty


def database_table(db):
    h, w, tx, ty = random_states(3000)
    ref = np.array([solve_pair(h0=h[i], w=w[i], wx2=tx[i], wy2=ty[i],
                               grid=20).fz for i in range(h.size)])
    got = np.array([db.lookup(10., 10., h[i], w[i], wx2=tx[i],
                              wy2=ty[i])[0] for i in range(h.size)])
    res = {}
    for label, mask in (("all with F_direct > 0", ref > 0),
                        ("F_direct > 5 % of table max",
                         ref > 0.05 * ref.max()),
                        ("approaching (w < 0)", (w < 0) & (ref > 0))):
        rel = np.abs(got[mask] - ref[mask]) / ref[mask]
        res[label] = (int(mask.sum()), np.median(rel),
                      np.percentile(rel, 90), rel.max())
    absmax = np.abs(got - ref).max() / ref.max()
    states = np.array([state(h0=h[i], w=w[i], wx2=tx[i], wy2=ty[i])
                       for i in range(500)])
    t_lookup = time_per_call(M_DATABASE, states, 20, default_params(),
                             db.packed())
    t_direct = time_per_call(M_DIRECT, states[:50], 20, default_params(),
                             np.zeros(work_size(20)))
    return res, absmax, t_lookup, t_direct


def _similarity_ref(r1, r2, h0, w, wx2, wy2):
    """The similarity mapping of dbkernel applied to exact direct solves."""
    from trubal.lubrication.closed_form import squeeze_coefficient
    rstar = r1 * r2 / (r1 + r2)
    s = rstar / 5.0
    ux_s = -r2 * wy2                 # entrainment (sphere 1 at rest)
    uy_s = r2 * wx2
    c = squeeze_coefficient(r1, r2, h0, 1.0, 0.1) / squeeze_coefficient(
        10.0, 10.0, h0 / s, 1.0, 0.1)
    return c * solve_pair(h0=h0 / s, w=w, wx2=abs(uy_s) / 10.0,
                          wy2=abs(ux_s) / 10.0, grid=20).fz


def scaling_table(db):
    """Radius scaling rules applied to exact R = 10 values (direct solves,
    no table interpolation) vs direct solves at the actual radii; then the
    end-to-end database error at those radii."""
    law = []
    e2e = []
    for r1, r2 in ((15.0, 15.0), (10.0, 15.0)):
        n = 150
        h = RNG.uniform(-0.5, 1.0, n)
        w = RNG.uniform(-0.05, 0.0, n)
        tx = RNG.uniform(0.0, 0.02, n)
        ty = RNG.uniform(0.0, 0.02, n)
        ref = np.array([solve_pair(r1=r1, r2=r2, h0=h[i], w=w[i], wx2=tx[i],
                                   wy2=ty[i], grid=20).fz for i in range(n)])
        factor = 2.60041 * (r1 + r2) / 20.0 - 1.60041
        th = np.array([factor * solve_pair(h0=h[i], w=w[i], wx2=tx[i],
                                           wy2=ty[i], grid=20).fz
                       for i in range(n)])
        ex = np.array([_similarity_ref(r1, r2, h[i], w[i], tx[i], ty[i])
                       for i in range(n)])
        for mode, got in (("exact (similarity)", ex), ("thesis 4.28", th)):
            for label, m in (("h0 >= 0.1", h >= 0.1), ("h0 < 0.1", h < 0.1)):
                rel = (got[m] - ref[m]) / ref[m]
                law.append((f"{r1:g}/{r2:g}", mode, label,
                            np.median(np.abs(rel)),
                            np.percentile(np.abs(rel), 90), np.abs(rel).max()))
        # end to end through the table, states inside the table range
        hh = RNG.uniform(-1.0, 0.25, n)
        ref2 = np.array([solve_pair(r1=r1, r2=r2, h0=hh[i], w=w[i],
                                    wx2=tx[i], wy2=ty[i], grid=20).fz
                         for i in range(n)])
        for mode in ("exact", "thesis"):
            got = np.array([db.lookup(r1, r2, hh[i], w[i], wx2=tx[i],
                                      wy2=ty[i], radius_scaling=mode)[0]
                            for i in range(n)])
            rel = np.abs(got - ref2) / ref2
            e2e.append((f"{r1:g}/{r2:g}", mode, np.median(rel),
                        np.percentile(rel, 90)))
    checks = []
    for R in (15.0, 20.0, 6.0):
        s = R / 10.0
        big = solve_pair(r1=R, r2=R, h0=0.2 * s, w=-0.02, wx2=0.004 / s,
                         wy2=0.01 / s, grid=40).fz
        ref = solve_pair(r1=10., r2=10., h0=0.2, w=-0.02, wx2=0.004,
                         wy2=0.01, grid=40).fz
        checks.append((R, big / (s * ref) - 1.0))
    factor = {R: 2.60041 * 2 * R / 20 - 1.60041 for R in (5., 6.15, 15., 20.)}
    return law, e2e, checks, factor


def plot(curves, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 5))
    styles = {"direct": "-o", "thesis": "--s", "thesis+projected": ":^"}
    for (name, case), pts in sorted(curves.items(), key=str):
        t, e = zip(*pts)
        ax.loglog(t, np.maximum(e, 1e-8), styles[name],
                  label=f"{name}: {case}")
    ax.set_xlabel("time per pair solve [µs] (grids 10, 20, 40, 80)")
    ax.set_ylabel("|relative force error|")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    ax.set_title("Reynolds solvers: error vs cost")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    t_start = time.time()
    db = get_database()
    sq_rows, sq_curves = squeeze_table()
    sl_rows, sl_curves = sliding_table()
    warm = warm_table()
    db_res, db_absmax, t_lookup, t_direct = database_table(db)
    sc_law, sc_e2e, sc_checks, factor = scaling_table(db)
    curves = {}
    curves.update({(k[0], f"squeeze h0={k[1]}"): v
                   for k, v in sq_curves.items()})
    curves.update(sl_curves)
    plot(curves, os.path.join(DOCS, "accuracy_lubrication.png"))

    L = []
    L.append("# Accuracy and cost\n")
    # the first section belongs to bench/whole_test.py (`python -m bench whole-test`)
    path = os.path.join(DOCS, "accuracy.md")
    if os.path.exists(path):
        m = re.search(r"## The whole test.*?(?=\n## |\Z)", open(path).read(), re.S)
        if m:
            L.append(m.group(0).rstrip() + "\n")
    L.append("## Lubrication: how the sections below were made\n")
    L.append("Generated by `python bench/lubrication_accuracy.py` "
             f"on {platform.machine()} / Python {platform.python_version()}"
             f" ({os.cpu_count()} CPUs). Times are per pair solve inside a "
             "numba loop (no Python call overhead); they vary by ±20 % "
             "between runs.\n")
    L.append("## Lubrication: squeeze film vs closed form\n")
    L.append("Two spheres R = 10, eta = 1, approach speed V = 1; reference "
             "F = (6 pi eta R*^2 V/h0)(1 - h0/hb)^2. `direct` is the "
             "conservative finite-volume scheme with projected SOR "
             "(tol 1e-8), `thesis` the listing's scheme (Gauss-Seidel, stop "
             "at max |dp| < 0.01).\n")
    L.append("| h0 | method | grid | rel. error | µs/solve | sweeps |")
    L.append("|---|---|---|---|---|---|")
    for h0, name, n, err, t, it in sq_rows:
        L.append(f"| {h0} | {name} | {n} | {err:+.2e} | {t:.3g} | {it} |")
    L.append("")
    L.append("Observed orders of the conservative scheme "
             "(log2 of successive error ratios):\n")
    for h0 in (0.1, 0.5, 1.0):
        e = [abs(r[3]) for r in sq_rows if r[0] == h0 and r[1] == "direct"]
        o = np.log2(np.array(e[:-1]) / np.array(e[1:]))
        L.append(f"- h0 = {h0}: " + ", ".join(f"{v:.2f}" for v in o))
    L.append("\nAt h0 = 0.1 the force error of the conservative scheme is "
             "a sum of a discretisation error and a quadrature error of "
             "opposite sign, so it is not monotone; the nodal pressure "
             "error itself converges at order 2.0 (tests/lubrication/"
             "test_reynolds.py). The thesis scheme's error grows again on "
             "fine grids because its absolute stopping rule stops too "
             "early (ρ_GS ≈ 1 - O(1/n²)).\n")
    L.append("## Lubrication: sliding, rolling and mixed states\n")
    L.append("Error against the 160 x 160 conservative solve (projected "
             "cavitation). `thesis` clips p < 0 after convergence as the "
             "listing does, so part of its error in the rolling cases is the "
             "cavitation model (14-22 % lower lift than the projected "
             "Reynolds condition), part is its early stopping; "
             "`thesis+projected` uses the same scheme with p >= 0 enforced "
             "inside the sweeps.\n")
    L.append("| case | method | grid | rel. error | µs/solve | sweeps |")
    L.append("|---|---|---|---|---|---|")
    for label, name, n, err, t, it in sl_rows:
        L.append(f"| {label} | {name} | {n} | {err:+.2e} | {t:.1f} | {it} |")
    L.append("\n![error vs cost](accuracy_lubrication.png)\n")
    L.append("## Lubrication: time per solve at 20 x 20, cold and warm\n")
    L.append("200 successive states drifting by about 1 % per step "
             "(h0 from 0.3 to 0.2, rotation and approach); relative residual tolerance "
             "1e-8 unless given.\n")
    L.append("| solver | µs/solve | mean sweeps |")
    L.append("|---|---|---|")
    for name, t, it in warm:
        L.append(f"| {name} | {t:.1f} | {it:.1f} |")
    L.append("")
    L.append("## Lubrication: database vs direct\n")
    L.append("3000 random states uniformly in the default table (h0 in "
             "[-1, 0.25], w in [-0.05, 0.03], rotation rates in [0, 0.02]), "
             "R = 10, direct conservative solver at 20 x 20 as reference "
             "(the thesis reported 11 %).\n")
    L.append("| subset | states | median | 90th pct | max |")
    L.append("|---|---|---|---|---|")
    for label, (cnt, med, p90, mx) in db_res.items():
        L.append(f"| {label} | {cnt} | {med:.2%} | {p90:.2%} | {mx:.3g} |")
    L.append(f"\nLargest absolute error: {db_absmax:.2%} of the largest "
             "force in the sample. The large relative errors come from "
             "separating or barely approaching states where the direct "
             "force is almost zero but eq. 4.27 extrapolates from a nearest "
             "node with a positive force (cavitation makes F(w) kinked at "
             "w = 0, which first-order interpolation cannot follow).\n")
    L.append(f"Time per look-up: {t_lookup:.3f} µs (direct 20 x 20: "
             f"{t_direct:.1f} µs, i.e. {t_direct / t_lookup:.0f}x).\n")
    L.append("## Lubrication: radius scaling of the database\n")
    L.append("Approaching states (w in [-0.05, 0], rotation rates of sphere 2 "
             "in [0, 0.02], h0 in [-0.5, 1]) at the actual radii, direct "
             "20 x 20 solves as reference. First the scaling laws alone, "
             "applied to exact R = 10 values (no table interpolation): "
             "`exact` looks up (h0/s, w, U/10), s = R*/5, and multiplies by "
             "the closed-form coefficient ratio; `thesis` multiplies the "
             "R = 10 force at the same (h0, w, theta) by eq. 4.28.\n")
    L.append("| radii | scaling | regime | median abs rel err | 90th pct | "
             "max |")
    L.append("|---|---|---|---|---|---|")
    for radii, mode, reg, med, p90, mx in sc_law:
        L.append(f"| {radii} | {mode} | {reg} | {med:.2%} | {p90:.2%} | "
                 f"{mx:.2%} |")
    L.append("\nEnd to end through the default table (h0 in [-1, 0.25]; "
             "includes the interpolation error of the table itself):\n")
    L.append("| radii | scaling | median rel err | 90th pct |")
    L.append("|---|---|---|---|")
    for radii, mode, med, p90 in sc_e2e:
        L.append(f"| {radii} | {mode} | {med:.2%} | {p90:.2%} |")
    L.append("\nSelf-similarity of the direct solver, "
             "F(R, s h0, V, w/s)/(s F_10(h0, V, w)) - 1 at 40 x 40:\n")
    for R, d in sc_checks:
        L.append(f"- R = {R:g}: {d:+.1e}")
    L.append("\nThesis factor 2.60041 (R1+R2)/20 - 1.60041 for equal "
             "radii: " + ", ".join(f"R = {R:g}: {f:.3f}"
                                   for R, f in factor.items())
             + " (negative below R1 + R2 = 12.31).\n")
    L.append(f"\n_Bench wall time: {time.time() - t_start:.0f} s._\n")
    path = os.path.join(DOCS, "accuracy.md")
    # the whole-run section belongs to bench/lubrication_triaxial.py: keep it as it is
    if os.path.exists(path):
        m = re.search(r"## Whole triaxial run.*?(?=\n## |\Z)", open(path).read(), re.S)
        if m:
            L.append(m.group(0).rstrip() + "\n")
    path = os.path.join(DOCS, "accuracy.md")
    with open(path, "w") as fh:
        fh.write("\n".join(L))
    print("\n".join(L))


if __name__ == "__main__":
    main()
