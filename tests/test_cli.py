"""The command line: --help of every subcommand, --version, exit codes, --vtk-every,
progress only on a terminal."""
from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from trubal import __version__
from trubal.cli import main
from trubal.progress import CycleProgress, controlled_stress

TRUBAL = str(Path(sys.executable).with_name("trubal"))

DECK = """\
start 100 100 100 27 40
rad 10 1
dens 1000 1
no 1e8 1 1
sh 1e8 1 1
fric 0.5 1 1
damp .5 .25 0 0
gen 40 1 1
grid -1e-2 -1e-2 -1e-2 0 0 0
c 300
pr i
save small.sav
stop
"""


def subcommands():
    return sorted(main.commands)


def test_top_level_help():
    r = CliRunner().invoke(main, ["--help"])
    assert r.exit_code == 0
    assert "Exit status" in r.output and "interactive session" in r.output
    for name in subcommands():
        assert name in r.output


@pytest.mark.parametrize("name", subcommands())
def test_help_of_every_subcommand(name):
    r = CliRunner().invoke(main, [name, "--help"])
    assert r.exit_code == 0, r.output
    assert r.output.startswith(f"Usage: main {name}") or f" {name} " in r.output.splitlines()[0]


def test_run_help_documents_options_and_exit_codes():
    r = CliRunner().invoke(main, ["run", "--help"])
    for word in ("--quiet", "--strict", "--output-dir", "--vtk-every", "--history-every",
                 "Exit status", "130"):
        assert word in r.output


def test_version():
    r = CliRunner().invoke(main, ["--version"])
    assert r.exit_code == 0
    assert r.output.strip() == f"trubal, version {__version__}"


@pytest.fixture
def deck(tmp_path):
    p = tmp_path / "small.dat"
    p.write_text(DECK)
    return p


def test_exit_codes(tmp_path, deck):
    run = CliRunner().invoke
    r = run(main, ["run", "--quiet", "--output-dir", str(tmp_path / "out"), str(deck)])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "out" / "small.history.csv").exists()
    assert (tmp_path / "out" / "small.sav").exists()
    assert run(main, ["run", str(tmp_path / "missing.dat")]).exit_code == 2
    bad = tmp_path / "bad.dat"
    bad.write_text("start 100 100 100 27 4\nrad ten 1\n")
    r = run(main, ["run", "--output-dir", str(tmp_path), str(bad)])
    assert r.exit_code == 2
    unknown = tmp_path / "unknown.dat"
    unknown.write_text("run 8 on p.c.\nstart 100 100 100 27 4\n")
    assert run(main, ["run", "--output-dir", str(tmp_path), str(unknown)]).exit_code == 0
    assert run(main, ["run", "--strict", "--output-dir", str(tmp_path),
                      str(unknown)]).exit_code == 2
    crush = tmp_path / "crush.dat"                                # overlaps too deep
    crush.write_text(DECK.replace("c 300", "c 20000"))
    r = run(main, ["run", "--output-dir", str(tmp_path), str(crush)])
    assert r.exit_code == 3
    assert run(main, ["run"]).exit_code == 2                      # usage: no deck
    assert run(main, ["run", "--vtk-every", "-1", str(deck)]).exit_code == 2
    assert run(main, ["no-such-subcommand"]).exit_code == 2


def test_piped_session_exit_codes(tmp_path):
    r = CliRunner().invoke(main, [], input="help\nstart 100 100 100 27 4\npr i\nstop\n")
    assert r.exit_code == 0, r.output
    assert "--- info ---" in r.output
    r = CliRunner().invoke(main, [], input="bogus\n")
    assert r.exit_code == 2


def test_run_vtk_every(tmp_path, deck):
    meshio = pytest.importorskip("meshio")
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["run", "-q", "--vtk-every", "100", "--output-dir", str(out),
                                  str(deck)])
    assert r.exit_code == 0, r.output
    pvd = (out / "small.pvd").read_text()
    assert pvd.count('name="spheres"') == 3         # cycles 100, 200, 300
    assert (out / "small_spheres.pvd").exists()
    m = meshio.read(out / "small_000002_spheres.vtu")
    assert m.points.shape == (40, 3)
    assert (m.point_data["radius"] == 10.0).all()
    cell = meshio.read(out / "small_000002_cell.vtu")
    assert cell.points.max() == pytest.approx(100 * (1 - 1e-2) ** 0, rel=0.05)


def test_batch_without_terminal_prints_nothing_extra(tmp_path, deck):
    long = tmp_path / "long.dat"
    long.write_text(DECK.replace("c 300", "c 300\ngrid 0 0 0 0 0 0\nc 20000"))
    p = subprocess.run([TRUBAL, "run", str(long)], capture_output=True, text=True,
                       cwd=tmp_path, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "cycles/s" not in p.stderr + p.stdout
    assert "\x1b[" not in p.stderr + p.stdout


class _Sim:
    class scene:
        stress = [[-1e5, 0, 0], [0, -1e5, 0], [0, 0, -2e5]]


def test_progress_bar_on_a_terminal():
    stream = io.StringIO()
    bar = CycleProgress(stream, delay=0.0, force_terminal=True)
    bar.start(1000, {"S1MS2": -1e5}, _Sim)
    for done in range(50, 1001, 50):
        bar(done, 1000, _Sim)
    bar.end()
    assert "cycles/s" in stream.getvalue()
    assert "S1MS2 -1e+05 -> -1e+05" in stream.getvalue()


def test_progress_bar_off_without_terminal_or_when_short():
    stream = io.StringIO()
    bar = CycleProgress(stream)              # StringIO is no terminal
    bar.start(1000, {}, _Sim)
    bar(500, 1000, _Sim)
    bar.end()
    assert stream.getvalue() == ""
    quick = CycleProgress(stream, delay=60.0, force_terminal=True)
    quick.start(1000, {}, _Sim)
    quick(500, 1000, _Sim)                   # not yet a second: no bar
    quick.end()
    assert stream.getvalue() == ""


def test_controlled_stress_text():
    assert controlled_stress(_Sim, {}) == "s0 -1.33e+05"
    assert controlled_stress(_Sim, {"S0": -1e5, "S33": -2e5}) == \
        "S0 -1.33e+05 -> -1e+05  S33 -2e+05 -> -2e+05"


# ----- the README's "A first session": every command in it, run as written ---------------

ROOT = Path(__file__).resolve().parents[1]


def readme_section():
    text = (ROOT / "README.md").read_text()
    start = text.index("## A first session")
    end = text.index("\n## ", start + 3)
    return text[start:end]


def blocks(text, lang):
    out, current = [], None
    for line in text.splitlines():
        if current is None and line.strip() == f"```{lang}":
            current = []
        elif current is not None and line.strip() == "```":
            out.append(current)
            current = None
        elif current is not None:
            current.append(line)
    return out


def make_recipe(target):
    """The shell lines of a Makefile target, with the Makefile's variables filled in."""
    lines, inside = [], False
    for line in (ROOT / "Makefile").read_text().splitlines():
        if line.startswith(f"{target}:"):
            inside = True
            continue
        if inside and line.startswith("\t"):
            lines.append(line[1:].replace("$(VENV)", ".venv").replace("$(PY)",
                                                                       ".venv/bin/python"))
        elif inside:
            break
    return lines


def test_readme_first_session(tmp_path):
    """Runs the README section's shell lines in a copy of the layout (inputs/, .venv,
    docs/figures/): `make demo` as its Makefile recipe (the venv exists already), the
    interactive session with its transcript piped in, the plot and the VTK run; then reads
    what ParaView would open with a real VTK reader."""
    meshio = pytest.importorskip("meshio")
    section = readme_section()
    shell = [line for b in blocks(section, "sh") for line in b if line.strip()]
    typed = [line[len("trubal> "):] for b in blocks(section, "text") for line in b
             if line.startswith("trubal> ")]
    assert shell[:2] == ["make demo", ".venv/bin/trubal"]
    assert ".venv/bin/trubal" in shell and typed
    (tmp_path / "inputs").symlink_to(ROOT / "inputs")
    (tmp_path / ".venv").symlink_to(Path(sys.executable).parents[1])
    (tmp_path / "docs" / "figures").mkdir(parents=True)

    def sh(line, stdin=None):
        p = subprocess.run(["bash", "-ec", line], cwd=tmp_path, input=stdin,
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, f"{line}\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}"
        return p

    for line in shell:
        if line == "make demo":
            for step in make_recipe("demo"):
                sh(step)
            assert (tmp_path / "demo" / "gencom22m.sav").exists()
        elif line == "make test":
            continue                      # the suite this test belongs to
        elif line == ".venv/bin/trubal":
            p = sh(line, "\n".join(typed) + "\n")
            assert "restarted from demo/gencom22m.sav" in p.stdout
            assert "saved to demo/mine.sav at cycle 15200" in p.stdout
            assert "error" not in p.stderr
        else:
            assert line.startswith(".venv/bin/trubal "), line
            sh(line)
    png = tmp_path / "docs" / "figures" / "triaxial.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "(docs/figures/triaxial.png)" in section
    for pvd in ("demo/view/shear.pvd", "demo/triaxial-long.pvd"):
        assert (tmp_path / pvd).exists()
    last = sorted((tmp_path / "demo").glob("triaxial-long_*_spheres.vtu"))[-1]
    m = meshio.read(last)
    assert m.points.shape == (300, 3)
    assert set(np.unique(m.point_data["radius"])) == {10.0, 15.0}
    cell = meshio.read(str(last).replace("_spheres", "_cell"))
    assert cell.points.shape == (8, 3)
    lines = meshio.read(str(last).replace("_spheres", "_contacts"))
    assert len(lines.cell_data["normal_force"][0]) > 300
