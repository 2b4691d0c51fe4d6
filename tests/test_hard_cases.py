"""Numerically hard cases (issue 7): each deck in inputs/hard/ either runs stably or stops with
a message naming cause and remedy; no history ever holds a non-finite number.  Outcomes are
recorded in docs/reliability.md."""
import csv
import io
import math
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from trubal.batch import EXIT_OK, EXIT_UNSTABLE, run_deck
from trubal.engine.simulation import InstabilityError, Simulation
from trubal.session import Options, Session

HARD = Path(__file__).parent.parent / "inputs" / "hard"


def run_hard(tmp_path, name):
    shutil.copy(HARD / f"{name}.dat", tmp_path / f"{name}.dat")
    err = io.StringIO()
    code = run_deck(str(tmp_path / f"{name}.dat"), options=Options(workdir=str(tmp_path)),
                    out=io.StringIO(), err=err)
    rows = list(csv.DictReader(open(tmp_path / f"{name}.history.csv")))
    for r in rows:
        for k, v in r.items():
            if k != "source":
                assert math.isfinite(float(v)), (k, r)
    return code, err.getvalue(), rows


def test_fraction_far_too_large_stops_with_the_remedy(tmp_path):
    code, err, rows = run_hard(tmp_path, "frac_too_large")
    assert code == EXIT_UNSTABLE, err
    assert "FRAction" in err and "overlap" in err
    assert rows and not (tmp_path / "frac_too_large.sav").exists()


def test_servo_that_hunts_runs_without_nan(tmp_path):
    code, err, rows = run_hard(tmp_path, "servo_hunting")
    assert code == EXIT_OK, err
    assert int(rows[-1]["cycle"]) == 3900


def test_servo_that_hunts_is_reported(tmp_path):
    code, err, rows = run_hard(tmp_path, "servo_hunting")
    assert "GAIN" in err


def test_stiffness_ratio_1e6_runs_stably(tmp_path):
    code, err, rows = run_hard(tmp_path, "stiffness_ratio")
    assert code == EXIT_OK, err
    sim, _ = Simulation.from_snapshot(str(tmp_path / "stiffness_ratio.sav"))
    assert np.all(np.isfinite(sim.scene.spheres.position))
    # the time step follows the stiffest pair present
    assert sim.time_step() == pytest.approx(0.1 * 2 * math.sqrt(
        sim.scene.spheres.mass.min() / 2e10))


def _overlap_session(tmp_path, depth):
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)),
                history_name="overlap.history.csv")
    for line in (HARD / "overlap_half_radius.dat").read_text().splitlines():
        s.execute(line)
    # CReat is not available as a command yet: the engine call it will make
    r = 4.0
    s.sim.create(10.0, 20.0, 20.0, 1, 1)
    assert s.sim.create(10.0 + 2 * r - depth * r, 20.0, 20.0, 1, 1) == [0]
    s.sim.create(30.0, 30.0, 30.0, 1, 1)
    return s


def test_pair_overlapping_by_half_a_radius(tmp_path):
    s = _overlap_session(tmp_path, 0.5)
    try:
        s.execute("c 2000")
        outcome = "ran"
    except InstabilityError as e:
        outcome = str(e)
        assert "overlap" in outcome and "FRAction" in outcome
    s.close()
    pos = s.sim.scene.spheres.position
    assert np.all(np.isfinite(pos))
    rows = list(csv.DictReader(open(tmp_path / "overlap.history.csv")))
    assert all(math.isfinite(float(r["mean_stress"])) for r in rows)
    if outcome == "ran":   # pushed apart: the pair no longer overlaps by half a radius
        d = pos[1] - pos[0]
        d -= s.sim.scene.cell.lengths * np.round(d / s.sim.scene.cell.lengths)
        assert np.linalg.norm(d) > 8.0 - 2.0


def test_pair_overlapping_beyond_the_limit_stops_at_once(tmp_path):
    s = _overlap_session(tmp_path, 0.6)
    with pytest.raises(InstabilityError, match="overlap reached 0.6"):
        s.execute("c 100")
    assert s.sim.scene.cycle <= 1
    assert np.all(np.isfinite(s.sim.scene.spheres.position))


def test_non_finite_stop_keeps_the_last_good_state(tmp_path):
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    for line in (HARD / "overlap_half_radius.dat").read_text().splitlines():
        s.execute(line)
    s.execute("gen 5 1 1")
    s.execute("damp 1e300 1e300 0 0")
    with pytest.raises(InstabilityError, match="non-finite"):
        s.execute("c 5")
    assert np.all(np.isfinite(s.sim.scene.spheres.position))


def test_engine_survives_an_exploding_cell():
    code = textwrap.dedent("""
        from trubal.engine.simulation import Simulation, EngineError
        sim = Simulation([40.0] * 3, 12, 27)
        sim.set_radius(4.0, 1); sim.set_density(1.0, 1)
        sim.set_normal_stiffness(1.0, 1, 1); sim.set_shear_stiffness(1.0, 1, 1)
        sim.generate(5, 1, 1)
        sim.set_strain_rate(1e300, 1e300, 1e300, 0.0)
        try:
            sim.cycle(5)
        except EngineError as e:
            print("refused:", e)
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "refused" in p.stdout, (p.returncode, p.stderr[-500:])


@pytest.mark.slow
def test_compaction_deck_is_deterministic(tmp_path):
    """The thesis compaction deck, run twice: bit-identical history and snapshot."""
    src = Path(__file__).parent.parent / "inputs" / "compaction.dat"
    results = []
    for k in range(2):
        d = tmp_path / f"run{k}"
        d.mkdir()
        shutil.copy(src, d / "compaction.dat")
        code = run_deck(str(d / "compaction.dat"), options=Options(workdir=str(d)),
                        out=io.StringIO(), err=io.StringIO())
        assert code == EXIT_OK
        results.append(((d / "compaction.history.csv").read_bytes(),
                        Simulation.from_snapshot(str(d / "gencom22m.sav"))[0]))
    assert results[0][0] == results[1][0]
    a, b = results[0][1].scene.spheres, results[1][1].scene.spheres
    assert np.array_equal(a.position, b.position) and np.array_equal(a.velocity, b.velocity)


def test_non_finite_velocity_stops_even_with_no_pair_to_see_it():
    """A sphere with no neighbour in the list adds nothing to the stress, so only the motion
    can show that its velocity went non-finite: the run stops there too, state kept."""
    from helpers import material
    from trubal.engine.simulation import Simulation
    sim = Simulation([60.0, 60.0, 60.0], 2, 0)
    material(sim, radius=2.0)
    sim.create(10.0, 10.0, 10.0, 1, 1)
    sim.create(40.0, 40.0, 40.0, 1, 1)
    sim.cycle(2)
    sim.scene.spheres.velocity[0] = (1e308, 1e308, 0.0)     # its kinetic energy overflows
    before = sim.scene.spheres.position.copy()
    with pytest.raises(InstabilityError, match="non-finite"):
        sim.cycle(5)
    np.testing.assert_array_equal(sim.scene.spheres.position, before)
