"""Batch runs: decks, history, messages, save + restart continuing bit for bit."""
import csv
import io

import numpy as np
import pytest

from trubal.batch import EXIT_ERROR, run_deck
from trubal.engine.simulation import Simulation
from trubal.session import Options
from helpers import small_deck

SETUP = small_deck() + "c 300 s0=-2e5\n"


def deck(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def run(tmp_path, path, **kw):
    out, err = io.StringIO(), io.StringIO()
    code = run_deck(str(path), options=Options(workdir=str(tmp_path)), out=out, err=err, **kw)
    return code, out.getvalue(), err.getvalue()


def state(path):
    sim, _ = Simulation.from_snapshot(str(path))
    s, c = sim.scene.spheres, sim.scene.contacts
    return [s.position, s.velocity, s.angular_velocity, s.rotation, c.shear_force,
            c.normal_force, sim.scene.cell.lengths, sim.scene.cell.strain_rate, sim.scene.stress]


def test_save_restart_continues_bit_identically(tmp_path):
    tail = "grid 0 0 -1e-3 0 0 0\nc 150 s1ms2=-2e5\nc 150 s1ms2=-2e5\n"
    one = deck(tmp_path, "one.dat", SETUP + tail + "save one.sav\n")
    code, _, err = run(tmp_path, one)
    assert code == 0, err
    first = deck(tmp_path, "a.dat", SETUP + "grid 0 0 -1e-3 0 0 0\nc 150 s1ms2=-2e5\n"
                 "save half.sav\nstop\n")
    second = deck(tmp_path, "b.dat", "restart half.sav\nc 150 s1ms2=-2e5\nsave two.sav\n")
    assert run(tmp_path, first)[0] == 0
    assert run(tmp_path, second)[0] == 0
    for x, y in zip(state(tmp_path / "one.sav"), state(tmp_path / "two.sav")):
        assert np.array_equal(x, y)
    # and the run really moved: the continuation is not trivially equal
    assert not np.array_equal(state(tmp_path / "half.sav")[0], state(tmp_path / "two.sav")[0])


def test_same_deck_same_numbers(tmp_path):
    d = deck(tmp_path, "r.dat", SETUP + "save r.sav\n")
    run(tmp_path, d)
    a = (tmp_path / "r.history.csv").read_text()
    run(tmp_path, d)
    assert (tmp_path / "r.history.csv").read_text() == a
    sim, _ = Simulation.from_snapshot(str(tmp_path / "r.sav"))
    assert sim.measure()["mean_stress"] < -2e4   # it carries load: the numbers are not trivial


def test_history_columns_and_rows(tmp_path):
    d = deck(tmp_path, "h.dat", SETUP + "pr s\n")
    assert run(tmp_path, d)[0] == 0
    rows = list(csv.DictReader(open(tmp_path / "h.history.csv")))
    for col in ("cycle", "time", "s11", "s22", "s33", "s12", "s23", "s31", "mean_stress",
                "deviator", "e11", "e22", "e33", "volumetric_strain", "porosity",
                "coordination", "sliding_fraction", "kinetic_energy", "unbalanced_force"):
        assert col in rows[0]
    assert [r["cycle"] for r in rows if r["source"] == "cycle"][:3] == ["50", "100", "150"]
    assert rows[-1]["source"] == "print" and rows[-1]["cycle"] == "1200"
    last = rows[-1]
    dev = float(last["s33"]) - 0.5 * (float(last["s11"]) + float(last["s22"]))
    assert float(last["deviator"]) == pytest.approx(dev)
    vol = (1 + float(last["e11"])) * (1 + float(last["e22"])) * (1 + float(last["e33"])) - 1
    assert float(last["volumetric_strain"]) == pytest.approx(vol, rel=1e-9)


def test_unknown_first_word_warns_and_goes_on(tmp_path):
    d = deck(tmp_path, "u.dat", "start 60 60 60 27 40 0\nrun 8 on p.c.\nrad 4 1\n")
    code, _, err = run(tmp_path, d)
    assert code == 0
    assert "u.dat:2:1: warning: 'run' is not a command" in err
    code, _, err = run(tmp_path, d, strict=True)
    assert code == EXIT_ERROR and "u.dat:2:1: error" in err


def test_bad_argument_stops_with_file_line_word(tmp_path):
    d = deck(tmp_path, "bad.dat", "start 60 60 60 27 40 0\nrad 4 1\nno 2e8 1 x\nc 10\n")
    code, _, err = run(tmp_path, d)
    assert code == EXIT_ERROR
    assert "bad.dat:3:10: error:" in err and "'x'" in err and "expected" in err


@pytest.mark.parametrize("text,needle", [
    ("c 10\n", "needs a problem"),
    ("start 60 60 60 27 40 0\nrestart x.sav\n", "Restart may only be the first"),
    ("start 60 60 60 27 40 0\nrad -4 1\n", "radius must be a finite number greater than zero"),
    ("start 60 60 60 27 40 0\nrad 4 7\n", "isize must be a whole number from 1 to 5"),
    ("start 60 60 60 27 4 0\nrad 4 1\ndens 1 1\ngen 10 1 1\n", "exceed the limit of 4"),
    ("start 60 60 60 27 40 0\nfrac 1.5\n", "time-step fraction"),
    ("start 60 60 60 27 40 0\nrad 4 1\ngen 5 1 1\nc 10\n", "density"),
    ("restart missing.sav\n", "no such file"),
])
def test_session_refusals(tmp_path, text, needle):
    code, _, err = run(tmp_path, deck(tmp_path, "s.dat", text))
    assert code == EXIT_ERROR
    assert needle in err, err


def test_generate_never_exceeds_the_request_or_the_limit():
    sim = Simulation([100.0, 100.0, 100.0], 50, 27)
    sim.set_radius(10.0, 1)
    sim.set_density(1000.0, 1)
    assert sim.generate(30, 1, 1)[0] == 30 == sim.scene.spheres.count
    sim.set_radius(16.0, 2)
    sim.set_density(1000.0, 2)
    placed, tries = sim.generate(20, 2, 1)
    assert placed + 30 == sim.scene.spheres.count <= 50
    assert placed < 20 and tries >= 10000   # a full cell: stops after bounded tries
