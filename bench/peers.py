"""Side by side with LAMMPS, LIGGGHTS and YADE: `python -m bench peers [options]`.

One run, on this machine, interleaved (for each round, for each size: trubal, LAMMPS with
gran/hooke/history, LAMMPS with pair granular, LIGGGHTS, YADE on one thread / rank, then the
same on two), best of --n rounds, in particle-steps per second.  Not part of `make test`;
nothing of it runs in CI.

The workload (issue 18): the thesis's triaxial on a larger sample.  A compacted sample made by
inputs/studies/compaction-3000.dat (SEED 1, P -1e5; for 30,000 spheres the same deck with ten
times the spheres in a cell ten times the volume), restarted, then

    gain 1.0e-8 1e-3 / frac 0.05 / grid 0 0 -5e-4 0 0 0 / c N S1MS2=-1e5

through `trubal run` (what users run: history every 50 cycles, the deck's damping
`damp .5 .25 0 0`: mass-proportional damping and the explicit normal contact dashpot).  trubal
is timed by its wall clock as the difference of N = warm + steps and N = warm, so the
interpreter's start-up, the restart and the kernels' loading cancel.

Each peer gets the same state, exported from the snapshot: centres, radii, masses (density
1000), velocities and spins, the cell; the same kn = ks = 2e8, friction 0.3, time step, Verlet
skin (trubal's: a tenth of the smallest radius), the deck's dashpots and mass damping as
closely as the code allows (`SETUP` below lists every difference), and axial compression at
trubal's rate -5e-4 at constant volume (none of the peers has trubal's servo on the lateral
stresses; LIGGGHTS has no barostat).  Each runs `warm` steps first (the contacts' shear springs
start empty in LAMMPS and LIGGGHTS, and the start-up is not timed), then `steps` steps timed by
its own loop timer (LAMMPS and LIGGGHTS: "Loop time"; YADE: the wall clock around O.run in
bench/yade_bench.py).

A peer that is not installed is skipped with a line saying so.  Results: bench/results/
peers.json (the table, every measurement, the machine); the table is printed.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"
OUT = RESULTS / "peers.json"
WORK = RESULTS / "peers"
# the whole test's sample (bench/whole_test.py makes it with the same deck and settings)
WHOLE_TEST_3000 = RESULTS / "whole-test" / "samples" / "n3000-s1" / "compacted.sav"
COMPACTION_3000 = ROOT / "inputs" / "studies" / "compaction-3000.dat"
YADE_SCRIPT = Path(__file__).resolve().parent / "yade_bench.py"

SEED, CONFINING = 1, -1.0e5
AXIAL_RATE = -5.0e-4
CODES = ("trubal", "lammps", "lammps-granular", "liggghts", "yade")
LABELS = {"trubal": "trubal", "lammps": "LAMMPS", "lammps-granular": "LAMMPS gr.",
          "liggghts": "LIGGGHTS", "yade": "YADE"}
EXECUTABLES = {"lammps": "lmp", "lammps-granular": "lmp", "liggghts": "liggghts",
               "yade": "yade"}

TRIAXIAL = """; bench/peers.py: the thesis's triaxial (inputs/triaxial.dat) on this sample
restart compacted.sav
gain 1.0e-8 1e-3
frac 0.05
grid 0 0 {rate} 0 0 0
c {cycles} S1MS2={p}
stop
"""


# ----- the sample --------------------------------------------------------------------------
def _trubal_cmd():
    return [sys.executable, "-m", "trubal.cli", "run", "--quiet"]


def compaction_deck(n):
    """compaction-3000.dat for n spheres (a multiple of 3): n/3 of radius 15 and 2n/3 of
    radius 10 in a cell of the same initial solid fraction, boxes at least the reach 32.5
    wide at the end of the compaction (the 3,000-sphere cell ends at 0.633 of its start)."""
    k = n / 3000
    width = 517.0 * k ** (1.0 / 3.0)
    side = max(1, int(0.633 * width / 32.5))
    text = COMPACTION_3000.read_text()
    text = text.replace("start 517 517 517 1000 3050 0 log",
                        f"start {width:.0f} {width:.0f} {width:.0f} {side ** 3} "
                        f"{n + n // 60} 0 log")
    text = text.replace("gen 1000 2 1", f"gen {n // 3} 2 1")
    text = text.replace("gen 2000 1 1", f"gen {n - n // 3} 1 1")
    return f"; bench/peers.py: compaction-3000.dat scaled to {n} spheres\n" + text


def sample(n):
    """The compacted sample of n spheres (SEED 1, P -1e5): the whole test's for 3,000 when it
    is there, otherwise bench/results/peers/n<n>/compacted.sav, made the first time."""
    if n == 3000 and WHOLE_TEST_3000.exists():
        return WHOLE_TEST_3000
    folder = WORK / f"n{n}"
    sav = folder / "compacted.sav"
    if sav.exists():
        return sav
    folder.mkdir(parents=True, exist_ok=True)
    deck = folder / f"compaction-{n}.dat"
    deck.write_text(compaction_deck(n) if n != 3000 else COMPACTION_3000.read_text())
    print(f"making the compacted {n}-sphere sample ({deck}; minutes)", flush=True)
    subprocess.run(_trubal_cmd() + ["--set", f"SEED={SEED}", "--set", f"P={CONFINING:g}",
                                    deck.name], cwd=folder, check=True)
    return sav


def export(sav):
    """The restarted state, as the triaxial deck sets it up (FRAction 0.05), in plain numbers
    for the peers: cell, centres (in the cell), velocities (relative to the strain field),
    spins, radii, masses, the time step, kn, ks, mu, the damping's alpha and beta, the skin."""
    from trubal.engine.simulation import SKIN, Simulation
    sim = Simulation.from_snapshot(str(sav))[0]
    sim.set_time_step_fraction(0.05)
    sc = sim.scene
    s = sc.spheres
    mat = sc.materials
    types = sorted(set(s.surface_type.tolist()))
    one = {}
    for name, table in (("kn", mat.normal_stiffness), ("ks", mat.shear_stiffness),
                        ("mu", mat.friction)):
        values = {float(table[a, b]) for a in types for b in types}
        if len(values) != 1:
            raise ValueError(f"the export needs one {name} for every pair of surface types")
        one[name] = values.pop()
    if sc.cell.shear_step != 0.0:
        raise ValueError("the export needs a cell without shear")
    radii = sorted(set(s.radius.tolist()))
    d = sc.damping
    return {
        "source": str(sav), "cycle": int(sc.cycle), "count": int(s.count),
        "lengths": [float(x) for x in sc.cell.lengths],
        "position": s.position.tolist(), "velocity": s.velocity.tolist(),
        "angular_velocity": s.angular_velocity.tolist(),
        "radius": s.radius.tolist(), "mass": s.mass.tolist(), "inertia": s.inertia.tolist(),
        "radii": radii, "type": [radii.index(r) + 1 for r in s.radius.tolist()],
        "dt": float(sim.time_step()), **one,
        "alpha": float(d.mass_coefficient), "beta": float(d.stiffness_coefficient),
        "dashpot": int(d.dashpot), "skin": SKIN * radii[0], "rate": AXIAL_RATE,
    }


# ----- the settings each peer gets ---------------------------------------------------------
def type_masses(state):
    """The mass of a sphere of each type (one radius, one density per type)."""
    out = []
    for t in range(1, len(state["radii"]) + 1):
        ms = {m for m, k in zip(state["mass"], state["type"]) if k == t}
        if len(ms) != 1:
            raise ValueError("spheres of one radius have different masses")
        out.append(ms.pop())
    return out


def settings(state):
    """The numbers every peer's input is written from."""
    masses = type_masses(state)
    c_n = state["beta"] * state["kn"]          # trubal's normal dashpot, force per velocity
    light = masses[0] / 2.0                    # reduced mass of two of the lightest spheres
    return {
        "c_n": c_n,
        # LAMMPS gran/hooke/history's dashpot is m_eff * gamma_n: matched on the lightest pair
        "gamma_n": c_n / light,
        # fix viscous: F = -gamma v, scaled per type: alpha m v
        "viscous": state["alpha"] * masses[0],
        "viscous_ratio": [m / masses[0] for m in masses],
        "masses": masses,
    }


# ----- LAMMPS and LIGGGHTS -----------------------------------------------------------------
def write_data(state, path):
    """A LAMMPS data file (atom_style sphere; LIGGGHTS's granular reads the same columns)."""
    lx, ly, lz = state["lengths"]
    n = state["count"]
    lines = [f"trubal export of {state['source']} at cycle {state['cycle']}", "",
             f"{n} atoms", f"{len(state['radii'])} atom types",
             f"0.0 {lx!r} xlo xhi", f"0.0 {ly!r} ylo yhi", f"0.0 {lz!r} zlo zhi", "",
             "Atoms # sphere", ""]
    for i, (p, r, m, t) in enumerate(zip(state["position"], state["radius"], state["mass"],
                                         state["type"]), 1):
        density = m / (4.0 / 3.0 * math.pi * r ** 3)
        lines.append(f"{i} {t} {2.0 * r!r} {density!r} {p[0]!r} {p[1]!r} {p[2]!r}")
    lines += ["", "Velocities", ""]
    for i, (v, w) in enumerate(zip(state["velocity"], state["angular_velocity"]), 1):
        lines.append(f"{i} {v[0]!r} {v[1]!r} {v[2]!r} {w[0]!r} {w[1]!r} {w[2]!r}")
    Path(path).write_text("\n".join(lines) + "\n")


def _common_tail(state, st, warm, steps, thermo):
    ratios = " ".join(f"scale {t} {r!r}" for t, r in enumerate(st["viscous_ratio"], 1)
                      if t > 1)
    return f"""neighbor {state['skin']!r} bin
neigh_modify delay 0 every 1 check yes
timestep {state['dt']!r}
fix integrate all nve/sphere
fix strain all deform 1 z trate {state['rate']!r} x volume y volume remap x
fix massdamp all viscous {st['viscous']!r} {ratios}
{thermo}
thermo {max(warm, steps)}
run {warm}
run {steps}
"""


def lammps_input(state, warm, steps, granular=False):
    """gran/hooke/history (the classic style: one gamma_n, so the dashpot m_eff gamma_n is
    trubal's on the lightest pair only), or with granular=True pair granular's hooke with
    `damping velocity`: the dashpot c_n itself on every pair."""
    st = settings(state)
    if granular:
        pair = (f"pair_style granular\npair_coeff * * hooke {state['kn']!r} {st['c_n']!r} "
                f"tangential linear_history {state['ks']!r} 0.0 {state['mu']!r} "
                f"damping velocity")
    else:
        pair = (f"pair_style gran/hooke/history {state['kn']!r} {state['ks']!r} "
                f"{st['gamma_n']!r} 0.0 {state['mu']!r} 0\npair_coeff * *")
    return f"""# bench/peers.py: trubal's triaxial workload in LAMMPS
units si
atom_style sphere
atom_modify map array
boundary p p p
comm_modify vel yes
read_data data.lmp
{pair}
""" + _common_tail(state, st, warm, steps, "thermo_style custom step atoms ke press vol")


def liggghts_input(state, warm, steps):
    st = settings(state)
    nt = len(state["radii"])

    def table(v):
        return f"peratomtypepair {nt} " + " ".join([repr(v)] * nt * nt)
    return f"""# bench/peers.py: trubal's triaxial workload in LIGGGHTS
units si
atom_style granular
atom_modify map array
boundary p p p
newton off
communicate single vel yes
read_data data.lmp
fix kn all property/global kn {table(state['kn'])}
fix kt all property/global kt {table(state['ks'])}
fix gn all property/global gamman_abs {table(st['c_n'])}
fix gt all property/global gammat_abs {table(0.0)}
fix mu all property/global coefficientFriction {table(state['mu'])}
pair_style gran model hooke/stiffness tangential history absolute_damping on tangential_damping off
pair_coeff * *
""" + _common_tail(state, st, warm, steps, "compute p all pressure thermo_temp\n"
                                        "thermo_style custom step atoms ke c_p vol")


LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def _mpi(exe, ranks):
    if ranks == 1:
        return [exe]
    return ["mpirun", "--allow-run-as-root", "-np", str(ranks), exe]


def run_lmp_like(code, exe, state, data, warm, steps, ranks, keep=None):
    """One LAMMPS or LIGGGHTS run; its loop time of the timed run and what it said."""
    if code == "liggghts":
        text = liggghts_input(state, warm, steps)
    else:
        text = lammps_input(state, warm, steps, granular=code == "lammps-granular")
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copy(data, Path(tmp) / "data.lmp")
        (Path(tmp) / "in.bench").write_text(text)
        env = dict(os.environ, OMP_NUM_THREADS="1")
        r = subprocess.run(_mpi(exe, ranks) + ["-in", "in.bench", "-log", "none"], cwd=tmp,
                           env=env, capture_output=True, text=True)
        if keep:
            Path(keep).mkdir(parents=True, exist_ok=True)
            (Path(keep) / f"in.{code}").write_text(text)
            (Path(keep) / f"{code}-{ranks}.out").write_text(r.stdout + r.stderr)
    if r.returncode != 0:
        raise RuntimeError(f"{code} failed ({r.returncode}): {(r.stdout + r.stderr)[-2000:]}")
    loops = LOOP.findall(r.stdout)
    if len(loops) < 2:
        raise RuntimeError(f"{code}: no loop time of the timed run in its output")
    seconds, procs, nsteps, atoms = loops[-1]
    builds = re.findall(r"Neighbor list builds\s*=\s*(\d+)", r.stdout)
    # LAMMPS's own account of whether its ranks had their cores (LIGGGHTS does not say)
    cpu = re.findall(r"([0-9.]+)% CPU use with", r.stdout)
    thermo = _last_thermo(r.stdout)
    return {"seconds": float(seconds), "steps": int(nsteps), "atoms": int(atoms),
            "procs": int(procs), "list_builds": int(builds[-1]) if builds else None,
            "pressure_end": thermo, "cpu_use_percent": float(cpu[-1]) if cpu else None}


def _last_thermo(out):
    """The pressure of the last thermo line (Step Atoms KinEng Press Volume)."""
    last = None
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 5 and parts[0].isdigit():
            try:
                last = float(parts[3])
            except ValueError:
                pass
    return last


# ----- YADE --------------------------------------------------------------------------------
def run_yade(exe, state_path, warm, steps, threads):
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        r = subprocess.run([exe, "-n", "-j", str(threads), "-x", str(YADE_SCRIPT),
                            str(state_path), str(out), str(warm), str(steps)], cwd=tmp,
                           capture_output=True, text=True)
        if r.returncode != 0 or not out.exists():
            raise RuntimeError(f"yade failed ({r.returncode}): {(r.stdout + r.stderr)[-2000:]}")
        return json.loads(out.read_text())


# ----- trubal ------------------------------------------------------------------------------
def run_trubal(sav, warm, steps, threads):
    """Wall seconds of `trubal run` of the triaxial deck for warm + steps cycles minus the same
    for warm cycles, each in its own process, as a user runs them."""
    walls = {}
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copy(sav, Path(tmp) / "compacted.sav")
        env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
        for cycles in (warm, warm + steps):
            deck = Path(tmp) / f"triaxial-{cycles}.dat"
            deck.write_text(TRIAXIAL.format(rate=AXIAL_RATE, cycles=cycles, p=CONFINING))
            t0 = time.perf_counter()
            subprocess.run(_trubal_cmd() + [deck.name], cwd=tmp, env=env, check=True,
                           capture_output=True)
            walls[cycles] = time.perf_counter() - t0
        with open(Path(tmp) / f"triaxial-{warm + steps}.history.csv") as fh:
            last = fh.read().strip().splitlines()
        head, row = last[0].split(","), last[-1].split(",")
        end = dict(zip(head, row))
    return {"seconds": walls[warm + steps] - walls[warm], "wall_warm": walls[warm],
            "wall_total": walls[warm + steps], "steps": steps,
            "mean_stress_end": float(end["mean_stress"]),
            "contacts_end": int(end["contacts"]) if end.get("contacts") else None}


# long enough to meet a list rebuild and the space sort (every 1000 cycles): after a change to
# the kernels, a prime of 20 cycles left those to the timed warm run, whose compile then made
# the difference of the two runs negative
PRIME_CYCLES = 1100


def prime_trubal(sav, threads, cycles=PRIME_CYCLES):
    """One deck run, untimed, so that the timed runs find every kernel compiled."""
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copy(sav, Path(tmp) / "compacted.sav")
        (Path(tmp) / "prime.dat").write_text(TRIAXIAL.format(rate=AXIAL_RATE, cycles=cycles,
                                                             p=CONFINING))
        subprocess.run(_trubal_cmd() + ["prime.dat"], cwd=tmp, check=True, capture_output=True,
                       env=dict(os.environ, NUMBA_NUM_THREADS=str(threads)))


def steadiest(runs):
    """The figure of a code's rounds at one size and thread count: the best round for a code
    that times its own steps; for trubal, whose figure is the difference of a long and a short
    run's walls, the shortest long wall less the shortest short one (the best difference would
    keep a round whose short run alone was slowed, which inflates it)."""
    if all("wall_total" in r and "wall_warm" in r for r in runs):
        spent = min(r["wall_total"] for r in runs) - min(r["wall_warm"] for r in runs)
        if spent > 0.0:
            r = runs[0]
            return r["particle_steps_per_s"] * r["seconds"] / spent
    return max(r["particle_steps_per_s"] for r in runs)


# ----- the run -----------------------------------------------------------------------------
def machine():
    info = {"model": None, "cores": os.cpu_count()}
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "Model name":
                info["model"] = value.strip()
            elif key.strip() == "Core(s) per socket":
                info["cores_per_socket"] = int(value)
            elif key.strip() == "Socket(s)":
                info["sockets"] = int(value)
            elif key.strip() == "Thread(s) per core":
                info["threads_per_core"] = int(value)
    except OSError:
        pass
    return info


def versions(exes):
    out = {}
    # (LIGGGHTS writes log.liggghts where it starts, even for -h)
    with tempfile.TemporaryDirectory() as tmp:
        if exes.get("lammps"):
            r = subprocess.run([exes["lammps"], "-h"], capture_output=True, text=True, cwd=tmp)
            m = re.search(r"Large-scale Atomic/Molecular Massively Parallel Simulator - (.+)",
                          r.stdout)
            out["lammps"] = m.group(1).strip() if m else "?"
        if exes.get("liggghts"):
            r = subprocess.run([exes["liggghts"], "-h"], capture_output=True, text=True,
                               cwd=tmp)
            m = re.search(r"LIGGGHTS \(Version ([^,)]+)", r.stdout)
            out["liggghts"] = m.group(1).strip() if m else "?"
    import trubal
    out["trubal"] = getattr(trubal, "__version__", "?")
    try:
        out["trubal_commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                                              capture_output=True, text=True).stdout.strip()
    except OSError:
        pass
    return out


def find_peers():
    exes = {"lammps": shutil.which(os.environ.get("LAMMPS", "lmp")),
            "liggghts": shutil.which(os.environ.get("LIGGGHTS", "liggghts")),
            "yade": shutil.which(os.environ.get("YADE", "yade"))}
    exes["lammps-granular"] = exes["lammps"]
    if not shutil.which("mpirun"):
        for code in ("lammps", "lammps-granular", "liggghts"):
            if exes[code]:
                print(f"{LABELS[code]}: no mpirun, so one rank only")
    return exes


def measure(code, exes, case, warm, steps, threads, keep=None):
    n = case["state"]["count"]
    if code == "trubal":
        r = run_trubal(case["sav"], warm, steps, threads)
    elif code == "yade":
        r = run_yade(exes["yade"], case["state_path"], warm, steps, threads)
    else:
        r = run_lmp_like(code, exes[code], case["state"], case["data"], warm, steps, threads,
                         keep)
    r["particle_steps_per_s"] = n * r["steps"] / r["seconds"]
    return r


def one_run(res, code, exes, case, warm, steps, threads, rep, keep=True):
    """One measurement, added to res["runs"]; keep: the LAMMPS / LIGGGHTS inputs and outputs
    go to bench/results/peers/inputs-<N>/ (the last round's)."""
    n = case["state"]["count"]
    t0 = time.perf_counter()
    try:
        load = os.getloadavg()[0]
        r = measure(code, exes, case, warm, steps, threads,
                    keep=WORK / f"inputs-{n}" if keep else None)
        r["load_before"] = load
        r["load_after"] = os.getloadavg()[0]
    except (RuntimeError, subprocess.CalledProcessError) as e:
        print(f"  N {n} threads {threads} {LABELS[code]}: failed: {e}")
        return
    r.update(code=code, N=n, threads=threads, rep=rep, wall_s=time.perf_counter() - t0)
    res["runs"].append(r)
    if code == "yade" and "version" in r:
        res["versions"]["yade"] = r["version"]
    print(f"  round {rep + 1}  N {n:6d} threads {threads} {LABELS[code]:10s} "
          f"{r['particle_steps_per_s'] / 1e6:7.2f} M p-steps/s ({r['seconds']:.2f} s for "
          f"{r['steps']} steps; {r['wall_s']:.0f} s wall; load {load:.2f})", flush=True)


def table_lines(res):
    codes = [c for c in CODES if c in res["codes"]]
    head = (f"{'N':>7s} {'threads':>7s} " + " ".join(f"{LABELS[c]:>10s}" for c in codes)
            + f" {'trubal/LAMMPS':>14s} {'rounds':>6s}")
    machine = f"{res['machine']['model']}, {res['machine']['cores']} cores"
    lines = [f"M particle-steps/s, best of {res['n']} rounds (interleaved; trubal: its "
             f"shortest walls); machine: {machine}", head]
    for row in res["table"]:
        cells = []
        for c in codes:
            v = row.get(c)
            cells.append(f"{v / 1e6:10.2f}" if v else f"{'-':>10s}")
        ratio = (f"{row['trubal'] / row['lammps']:14.2f}" if row.get("trubal") and
                 row.get("lammps") else f"{'-':>14s}")
        rounds = min(len(row[c + "_all"]) for c in codes)
        lines.append(f"{row['N']:7d} {row['threads']:7d} " + " ".join(cells) + " " + ratio
                     + f" {rounds:6d}")
    lines.append("LAMMPS: pair gran/hooke/history; LAMMPS gr.: pair granular (hooke, damping "
                 "velocity); trubal/LAMMPS against gran/hooke/history")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bench peers", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="3000,30000", help="sphere counts (multiples of 3000)")
    ap.add_argument("--threads", default="1,2", help="threads (trubal, YADE) / MPI ranks")
    ap.add_argument("--n", type=int, default=2, help="repetitions; the best is kept")
    ap.add_argument("--steps", default="10000,1000",
                    help="timed steps, per size (one number: the same for all sizes)")
    ap.add_argument("--warm", default="1000,500",
                    help="untimed steps before, per size (trubal: the run it is timed against)")
    ap.add_argument("--codes", default=",".join(CODES))
    ap.add_argument("--quick", action="store_true",
                    help="a smoke run: 3000 spheres, 200 steps after 100, once; not saved")
    ap.add_argument("--budget-minutes", type=float, default=None,
                    help="leave out a later round of a size that would end past this")
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args(argv)
    if a.quick:
        a.sizes, a.steps, a.warm, a.n = "3000", "200", "100", 1
    sizes = [int(x) for x in a.sizes.split(",")]

    def per_size(text):
        v = [int(x) for x in text.split(",")]
        return dict(zip(sizes, v if len(v) >= len(sizes) else v[:1] * len(sizes)))
    steps, warm = per_size(a.steps), per_size(a.warm)
    threads = [int(x) for x in a.threads.split(",")]
    exes = find_peers()
    codes = []
    for code in a.codes.split(","):
        if code == "trubal":
            codes.append(code)
        elif exes.get(code):
            codes.append(code)
        else:
            print(f"{LABELS[code]} is not installed (no `{EXECUTABLES[code]}` on PATH): "
                  f"skipped")
    res = {"machine": machine(), "versions": versions(exes), "n": a.n,
           "warm": {str(k): v for k, v in warm.items()},
           "steps": {str(k): v for k, v in steps.items()}, "codes": codes,
           "started": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "runs": [], "table": []}
    print(f"machine: {res['machine']['model']}, {res['machine']['cores']} cores; "
          f"versions {res['versions']}", flush=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="peers-"))
    t_all = time.perf_counter()
    try:
        cases = {}
        for n in sizes:
            sav = sample(n)
            state = export(sav)
            case = {"sav": sav, "state": state, "data": work / f"data-{n}.lmp",
                    "state_path": work / f"state-{n}.json"}
            write_data(state, case["data"])
            case["state_path"].write_text(json.dumps(state))
            cases[n] = case
            res.setdefault("samples", {})[str(n)] = {
                "source": str(sav.relative_to(ROOT)) if sav.is_relative_to(ROOT) else str(sav),
                "cycle": state["cycle"], "dt": state["dt"], "skin": state["skin"],
                "alpha": state["alpha"], "beta": state["beta"], **{
                    k: v for k, v in settings(state).items() if k != "masses"}}
            for t in threads:      # kernels compiled or loaded before anything is timed
                prime_trubal(sav, t)
        block_s = {}               # how long each size's first round took
        for rep in range(a.n):
            for n in sizes:
                elapsed = time.perf_counter() - t_all
                # (a later round can run longer than the first: a quarter of room)
                if (a.budget_minutes and rep > 0
                        and elapsed + 1.25 * block_s[n] > 60.0 * a.budget_minutes):
                    print(f"  N {n}: round {rep + 1} left out (it would end past the "
                          f"{a.budget_minutes:g}-minute budget)", flush=True)
                    res.setdefault("left_out", []).append({"N": n, "rep": rep})
                    continue
                t_block = time.perf_counter()
                for t in threads:
                    for code in codes:
                        one_run(res, code, exes, cases[n], warm[n], steps[n], t, rep,
                                keep=not a.quick)
                block_s.setdefault(n, time.perf_counter() - t_block)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    for n in sizes:
        for t in threads:
            row = {"N": n, "threads": t}
            for code in codes:
                runs = [r for r in res["runs"]
                        if r["code"] == code and r["N"] == n and r["threads"] == t]
                got = [r["particle_steps_per_s"] for r in runs]
                row[code] = steadiest(runs) if got else None
                row[code + "_all"] = got
            res["table"].append(row)
    res["wall_s"] = time.perf_counter() - t_all
    lines = table_lines(res)
    res["printed"] = lines
    print("\n".join(lines))
    print(f"whole run: {res['wall_s'] / 60:.1f} minutes")
    if not a.quick:
        Path(a.out).write_text(json.dumps(res, indent=1) + "\n")
        print(f"written: {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
