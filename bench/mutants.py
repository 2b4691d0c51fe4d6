"""A sampled mutation score for the physics: `python -m bench mutants [options]` (not in CI).

mutmut (3.x) skips every decorated function, which is every Numba kernel here, so this is a
small seeded mutant generator of its own.  Each mutant is one textual edit at one place found
with the ast module (the rest of the file is kept byte for byte, so line numbers hold):
  binop    + <-> -, * <-> /  (also in +=, -=, *=, /=)
  compare  < <-> <=, > <-> >=
  const    0 -> 1, 1 -> 2, 2 -> 1, 0.5 -> 0.25 (ints stay ints, floats floats)
  sign     -x -> x
  drop     a one-line assignment or call statement inside a function -> pass
Every site of the chosen modules is listed in a fixed order; `--seed` picks `--count` of them,
shared out evenly among the modules.  Each mutant runs in a copy of the package in a temporary
folder (the checkout is never touched) against its module's fast oracle tests (ORACLES), with a
Numba cache of its own: a copy of the pristine run's cache less the entries of the mutated file
and of every file that imports it (Numba checks only a function's own file for changes, so a
caller's cached machine code would keep the unmutated callee).
Results go to bench/results/mutants.csv, one row per mutant (killed: a test failed or the
package no longer imports; survived: every test passed; timeout); mutants already there are
skipped, so a stopped run resumes.
"""
from __future__ import annotations

import argparse
import ast
import csv
import os
import random
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"
CSV = RESULTS / "mutants.csv"

# module name -> (files, functions to mutate in them or None for the whole file)
MODULES = {
    "contact": (["trubal/engine/contact.py", "trubal/engine/laws/__init__.py",
                 "trubal/engine/laws/kinematics.py", "trubal/engine/laws/linear.py",
                 "trubal/engine/laws/hertz.py", "trubal/engine/laws/rolling.py"], None),
    "motion": (["trubal/engine/motion.py"], None),
    "servo": (["trubal/engine/servo.py"], None),
    "stress_strain": (["trubal/engine/stepper.py", "trubal/engine/measure.py"],
                      {"_settle_forces", "_deform_cell", "contact_statistics", "solid_volume"}),
    "periodic": (["trubal/engine/periodic.py"], None),
    "reynolds": (["trubal/lubrication/reynolds.py"], None),
    "closed_form": (["trubal/lubrication/closed_form.py"], None),
    "database": (["trubal/lubrication/database.py", "trubal/lubrication/dbkernel.py"], None),
}

# the fast tests that compare against an independent answer (closed forms, conservation,
# invariance), not bit-for-bit snapshots
ENGINE_ORACLES = ["tests/test_contact_physics.py", "tests/test_collision.py",
                  "tests/test_conservation.py", "tests/test_invariants.py",
                  "tests/test_pair_kinematics.py", "tests/test_rolling.py",
                  "tests/test_servo.py"]
FLUID_ORACLES = ["tests/lubrication/test_closed_form.py", "tests/lubrication/test_reynolds.py",
                 "tests/lubrication/test_database.py"]
ORACLES = {m: (FLUID_ORACLES if m in ("reynolds", "closed_form", "database") else ENGINE_ORACLES)
           for m in MODULES}

COPIED = ["trubal", "tests", "commands", "inputs", "pyproject.toml"]
FIELDS = ["id", "module", "file", "line", "kind", "before", "after", "status", "seconds"]

SWAP_BIN = {ast.Add: (ast.Sub, "+", "-"), ast.Sub: (ast.Add, "-", "+"),
            ast.Mult: (ast.Div, "*", "/"), ast.Div: (ast.Mult, "/", "*")}
SWAP_CMP = {ast.Lt: ("<", "<="), ast.LtE: ("<=", "<"), ast.Gt: (">", ">="),
            ast.GtE: (">=", ">")}


# ----- finding the sites --------------------------------------------------------------------
def _offset(lines, lineno, col):
    """Character offset in the joined text of (1-based line, 0-based utf-8 column)."""
    return sum(len(x) for x in lines[:lineno - 1]) + len(
        lines[lineno - 1].encode()[:col].decode())


def _skipped_nodes(tree):
    """Decorators, docstrings and annotations: never mutated."""
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.Module)):
            for d in getattr(node, "decorator_list", []):
                skip.update(id(n) for n in ast.walk(d))
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                skip.update(id(n) for n in ast.walk(body[0]))
        if isinstance(node, (ast.FunctionDef,)):
            for a in node.args.args + node.args.kwonlyargs:
                if a.annotation is not None:
                    skip.update(id(n) for n in ast.walk(a.annotation))
            if node.returns is not None:
                skip.update(id(n) for n in ast.walk(node.returns))
        if isinstance(node, ast.AnnAssign):
            skip.update(id(n) for n in ast.walk(node.annotation))
    return skip


def _op_between(text, start, end, symbol):
    """Offset of the operator `symbol` in text[start:end] outside brackets (the first)."""
    depth = 0
    i = start
    while i < end:
        ch = text[i]
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "#":
            i = text.index("\n", i)
            continue
        elif depth <= 0 and text.startswith(symbol, i):
            nxt = text[i + len(symbol):i + len(symbol) + 1]
            prev = text[i - 1:i]
            if symbol in "*/" and (nxt in "*/=" or prev in "*/"):
                i += 1
                continue
            if symbol in "<>" and nxt == "=":
                i += 1
                continue
            return i
        i += 1
    return None


def sites_of(path: Path, rel: str, functions):
    """Every mutation site of one file: (line, start, end, kind, before, after)."""
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    tree = ast.parse(text)
    skip = _skipped_nodes(tree)
    inside = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef):
            for n in ast.walk(node):
                inside.setdefault(id(n), node.name)
    out = []

    def pos(node):
        return (_offset(lines, node.lineno, node.col_offset),
                _offset(lines, node.end_lineno, node.end_col_offset))

    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        fn = inside.get(id(node))
        if functions is not None and fn not in functions:
            continue
        if isinstance(node, ast.BinOp) and type(node.op) in SWAP_BIN:
            _, a, b = SWAP_BIN[type(node.op)]
            lo = pos(node.left)[1]
            hi = pos(node.right)[0]
            at = _op_between(text, lo, hi, a)
            if at is not None:
                out.append((node.lineno, at, at + len(a), "binop", a, b))
        elif isinstance(node, ast.AugAssign) and type(node.op) in SWAP_BIN:
            _, a, b = SWAP_BIN[type(node.op)]
            at = _op_between(text, pos(node.target)[1], pos(node.value)[0], a + "=")
            if at is not None:
                out.append((node.lineno, at, at + len(a) + 1, "binop", a + "=", b + "="))
        elif isinstance(node, ast.Compare):
            left = node.left
            for op, right in zip(node.ops, node.comparators):
                if type(op) in SWAP_CMP:
                    a, b = SWAP_CMP[type(op)]
                    at = _op_between(text, pos(left)[1], pos(right)[0], a)
                    if at is not None:
                        out.append((node.lineno, at, at + len(a), "compare", a, b))
                left = right
        elif (isinstance(node, ast.Constant) and type(node.value) in (int, float)
              and node.value in (0, 1, 2, 0.5)):
            s, e = pos(node)
            new = {0: 1, 1: 2, 2: 1, 0.5: 0.25}[node.value]
            after = repr(float(new)) if isinstance(node.value, float) else str(int(new))
            out.append((node.lineno, s, e, "const", text[s:e], after))
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            s, _ = pos(node)
            if text[s] == "-":
                out.append((node.lineno, s, s + 1, "sign", "-", ""))
        if (fn is not None and (isinstance(node, (ast.Assign, ast.AugAssign))
                                or isinstance(node, ast.Expr) and isinstance(node.value, ast.Call))
                and node.lineno == node.end_lineno):
            s, e = pos(node)
            out.append((node.lineno, s, e, "drop", text[s:e], "pass"))
    out.sort(key=lambda t: (t[1], t[3]))
    return [dict(file=rel, line=ln, start=s, end=e, kind=k, before=b, after=a,
                 id=f"{rel}:{ln}:{s}:{k}") for ln, s, e, k, b, a in out]


def all_sites(modules):
    return {m: [site for f in MODULES[m][0] for site in sites_of(ROOT / f, f, MODULES[m][1])]
            for m in modules}


def sample(modules, count, seed):
    """`count` sites shared out evenly among the modules (a module with fewer sites gives its
    share to the others), each module's chosen by its own seeded shuffle."""
    sites = all_sites(modules)
    rng = random.Random(seed)
    order = {}
    for m in modules:
        order[m] = list(sites[m])
        rng.shuffle(order[m])
    picked, k = [], 0
    while len(picked) < count and any(order.values()):
        m = modules[k % len(modules)]
        if order[m]:
            s = order[m].pop(0)
            s["module"] = m
            picked.append(s)
        k += 1
    return picked, {m: len(v) for m, v in sites.items()}


# ----- running them --------------------------------------------------------------------------
def _importers(rel):
    """Files of the package that import the module `rel` (directly or through others)."""
    pkg = ROOT / "trubal"
    name = rel[:-3].replace("/", ".")
    graph = {}
    for f in pkg.rglob("*.py"):
        r = f.relative_to(ROOT).as_posix()
        mod = r[:-3].replace("/", ".")
        base = mod.rsplit(".", 1)[0] if not r.endswith("__init__.py") else mod[:-9]
        deps = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom):
                src = node.module or ""
                if node.level:
                    parts = base.split(".")
                    parts = parts[:len(parts) - node.level + 1]
                    src = ".".join(parts + ([src] if src else []))
                deps.add(src)
                deps.update(f"{src}.{a.name}" for a in node.names)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
        graph[r] = deps
    hit, grew = {rel}, True
    while grew:
        grew = False
        names = {h[:-3].replace("/", ".") for h in hit}
        for r, deps in graph.items():
            if r not in hit and deps & names:
                hit.add(r)
                grew = True
    return hit


def _prune_cache(cache: Path, files):
    """Remove the Numba cache entries of these files (named <file stem>.<function>-...)."""
    stems = {Path(f).stem for f in files}
    for p in cache.rglob("*"):
        if p.is_file() and p.name.split(".", 1)[0] in stems:
            p.unlink()


def _pytest(work: Path, cache: Path, tests, timeout):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(work),
               PYTHONDONTWRITEBYTECODE="1")
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
           "--rootdir", str(work)] + tests
    t0 = time.perf_counter()
    try:
        done = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True,
                              timeout=timeout)
        rc, tail = done.returncode, (done.stdout + done.stderr)[-3000:]
    except subprocess.TimeoutExpired:
        rc, tail = None, ""
    return rc, tail, time.perf_counter() - t0


class Job:
    """One worker: its own copy of the package and its pristine run's Numba cache."""

    def __init__(self, base: Path, k: int, modules):
        self.work = base / f"job{k}" / "work"
        self.cache = base / f"job{k}" / "cache-pristine"
        for name in COPIED:
            src = ROOT / name
            dst = self.work / name
            if src.is_dir():
                shutil.copytree(src, dst, ignore=shutil.ignore_patterns(
                    "__pycache__", "*.pyc", ".pytest_cache"))
            else:
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dst)
        self.baseline = {}
        check = subprocess.run([sys.executable, "-c", "import trubal; print(trubal.__file__)"],
                               cwd=self.work, env=dict(os.environ, PYTHONPATH=str(self.work)),
                               capture_output=True, text=True)
        assert check.stdout.strip().startswith(str(self.work)), check.stdout + check.stderr
        for tests in {tuple(ORACLES[m]) for m in modules}:
            rc, tail, secs = _pytest(self.work, self.cache, list(tests), 3600)
            if rc != 0:
                raise SystemExit(f"the unmutated copy fails {' '.join(tests)}:\n{tail}")
            self.baseline[tests] = secs

    def run(self, m, timeout):
        target = self.work / m["file"]
        original = (ROOT / m["file"]).read_text()
        mutated = original[:m["start"]] + m["after"] + original[m["end"]:]
        cache = self.cache.parent / "cache-mutant"
        shutil.rmtree(cache, ignore_errors=True)
        try:
            shutil.copytree(self.cache, cache, copy_function=os.link)
        except OSError:
            shutil.rmtree(cache, ignore_errors=True)
            shutil.copytree(self.cache, cache)
        _prune_cache(cache, _importers(m["file"]))
        target.write_text(mutated)
        try:
            rc, tail, secs = _pytest(self.work, cache, ORACLES[m["module"]], timeout)
        finally:
            shutil.copy2(ROOT / m["file"], target)       # the pristine file, with its stamp
            shutil.rmtree(cache, ignore_errors=True)
        status = "timeout" if rc is None else ("survived" if rc == 0 else "killed")
        if rc not in (None, 0, 1, 2):
            status = f"error{rc}"
        return status, secs


def _done(path=None):
    path = Path(path or CSV)
    if not path.exists():
        return {}
    with open(path) as fh:
        return {r["id"]: r for r in csv.DictReader(fh)}


def _record(row, path=None):
    path = Path(path or CSV)
    path.parent.mkdir(parents=True, exist_ok=True)
    new = not path.exists()
    with open(path, "a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS)
        if new:
            w.writeheader()
        w.writerow({k: row[k] for k in FIELDS})


def summary(ids=None, path=None):
    rows = list(_done(path).values())
    if ids is not None:
        rows = [r for r in rows if r["id"] in ids]
    print(f"{'module':14s} {'mutants':>7s} {'killed':>6s} {'survived':>8s} {'timeout':>7s} "
          f"{'killed %':>8s} {'s each':>7s}")
    for m in MODULES:
        rs = [r for r in rows if r["module"] == m]
        if not rs:
            continue
        k = sum(r["status"] == "killed" for r in rs)
        s = sum(r["status"] == "survived" for r in rs)
        t = sum(r["status"] == "timeout" for r in rs)
        secs = sum(float(r["seconds"]) for r in rs) / len(rs)
        print(f"{m:14s} {len(rs):7d} {k:6d} {s:8d} {t:7d} {100 * (k + t) / len(rs):8.0f} "
              f"{secs:7.1f}")
    surv = [r for r in rows if r["status"] == "survived"]
    if surv:
        print("survivors:")
        for r in surv:
            print(f"  {r['module']:14s} {r['file']}:{r['line']} {r['kind']} "
                  f"{r['before']!r} -> {r['after']!r}")
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bench mutants", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=23)
    ap.add_argument("--count", type=int, default=100)
    ap.add_argument("--modules", default=",".join(MODULES),
                    help="comma-separated, of: " + ", ".join(MODULES))
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--timeout-factor", type=float, default=3.0,
                    help="a mutant's time limit, as a multiple of the pristine (cold) run's")
    ap.add_argument("--list", action="store_true", help="print the sample and stop")
    ap.add_argument("--csv", default=str(CSV), help="the results file (resumed if it exists)")
    ap.add_argument("--survivors-of", metavar="CSV",
                    help="run only the sampled mutants that survived in this earlier results "
                         "file (to score tests added since, into --csv)")
    a = ap.parse_args(argv)
    modules = [m.strip() for m in a.modules.split(",") if m.strip()]
    for m in modules:
        if m not in MODULES:
            ap.error(f"unknown module {m!r} (one of {', '.join(MODULES)})")
    picked, totals = sample(modules, a.count, a.seed)
    if a.survivors_of:
        earlier = _done(a.survivors_of)
        picked = [s for s in picked if earlier.get(s["id"], {}).get("status") == "survived"]
        if Path(a.csv).resolve() == Path(a.survivors_of).resolve():
            ap.error("--csv must name another file than --survivors-of")
    print("sites per module: " + ", ".join(f"{m} {n}" for m, n in totals.items()))
    if a.list:
        for s in picked:
            print(f"{s['module']:14s} {s['file']}:{s['line']} {s['kind']} "
                  f"{s['before']!r} -> {s['after']!r}")
        return
    done = _done(a.csv)
    todo = [s for s in picked if s["id"] not in done]
    print(f"{len(picked)} mutants (seed {a.seed}): {len(picked) - len(todo)} already recorded, "
          f"{len(todo)} to run with {a.jobs} job(s)")
    if todo:
        with tempfile.TemporaryDirectory(prefix="trubal-mutants-") as tmp:
            t0 = time.perf_counter()
            jobs = [Job(Path(tmp), k, modules) for k in range(a.jobs)]
            for tests, secs in jobs[0].baseline.items():
                print(f"pristine run (cold cache) {secs:.1f} s: {' '.join(tests)}")
            print(f"set-up {time.perf_counter() - t0:.1f} s")
            queue = list(todo)

            lock = threading.Lock()

            def worker(job):
                while True:
                    with lock:
                        if not queue:
                            return
                        m = queue.pop(0)
                    limit = a.timeout_factor * job.baseline[tuple(ORACLES[m["module"]])]
                    status, secs = job.run(m, limit)
                    m.update(status=status, seconds=round(secs, 1))
                    with lock:
                        _record(m, a.csv)
                    print(f"{status:8s} {secs:6.1f} s  {m['module']:14s} {m['file']}:{m['line']} "
                          f"{m['kind']} {m['before']!r} -> {m['after']!r}", flush=True)

            with ThreadPoolExecutor(a.jobs) as pool:
                list(pool.map(worker, jobs))
    summary({s["id"] for s in picked}, a.csv)
