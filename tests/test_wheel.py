"""A wheel of the checkout, installed in a fresh virtual environment, answers `trubal help
cycle` with the page: the pages (and every subpackage) are package data, not files of the
repository tree."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# what a wheel is built from; the rest of the checkout (tests, docs, inputs) is not shipped
SOURCES = ("pyproject.toml", "README.md", "trubal", "commands")


def build_wheel(tmp_path) -> Path:
    """A wheel built, without network, by this venv's setuptools from a copy of the checkout
    (so that no build/ or egg-info lands in the checkout)."""
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
        elif path.exists():
            shutil.copy2(path, src / name)
    dist = tmp_path / "dist"
    p = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                        "--no-index", "-q", "-w", str(dist), str(src)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, ("the wheel could not be built (the test venv needs setuptools "
                               ">= 70.1: pip install -e '.[test]')\n" + p.stdout + p.stderr)
    wheels = list(dist.glob("trubal-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def test_wheel_in_a_fresh_venv_answers_help_cycle(tmp_path):
    wheel = build_wheel(tmp_path)
    env_dir = tmp_path / "fresh"
    venv.create(env_dir, with_pip=False, symlinks=os.name != "nt")
    bindir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    python = bindir / ("python.exe" if os.name == "nt" else "python")
    p = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q",
                        "--no-deps", "--no-index", str(wheel)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    # the dependencies (numpy, click, rich ...) from this venv, after the fresh venv's own
    # site-packages; a plain path line runs none of this venv's .pth files, so the editable
    # trubal of the checkout stays out
    fresh_site = Path(subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True, text=True, check=True).stdout.strip())
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (fresh_site / "test_dependencies.pth").write_text("\n".join(sorted(deps)) + "\n")

    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(TRUBAL_CACHE_DIR=str(tmp_path / "cache"), COLUMNS="100")
    where = subprocess.run([str(python), "-c", "import trubal; print(trubal.__file__)"],
                           cwd=run_dir, env=env, capture_output=True, text=True, timeout=60)
    assert where.returncode == 0, where.stderr
    assert Path(where.stdout.strip()).resolve().is_relative_to(env_dir.resolve()), where.stdout

    p = subprocess.run([str(bindir / "trubal"), "help", "cycle"], cwd=run_dir, env=env,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "Runs calculation steps" in p.stdout, p.stdout + p.stderr
    assert "no page" not in p.stdout + p.stderr
    # and it ships every subpackage and every page (the package list in pyproject.toml is
    # written out, because the pages' package lies outside trubal/)
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    for init in (ROOT / "trubal").rglob("__init__.py"):
        rel = init.relative_to(ROOT).as_posix()
        assert rel in names, f"the wheel lacks the subpackage {rel}"
    for page in (ROOT / "commands").glob("*.md"):
        assert f"trubal/pages/{page.name}" in names, f"the wheel lacks the page {page.name}"
