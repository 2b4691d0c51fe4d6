"""SIGINT / SIGTERM during a batch run (issue 7): exit 130, an emergency snapshot beside the
deck, the history flushed, and the snapshot continues bit-identically."""
import csv
import io
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from trubal.batch import EXIT_INTERRUPTED, run_deck
from trubal.engine.simulation import Simulation
from trubal.session import Options
from helpers import small_deck

SETUP = small_deck()
LONG = "c 100000000 s0=-2e5\nsave never.sav\n"
EVERY = 50


def _arrays(sim):
    s, c = sim.scene.spheres, sim.scene.contacts
    return [s.position, s.velocity, s.angular_velocity, s.rotation, s.force, s.moment,
            c.first, c.second, c.shear_force, c.normal_force, c.sliding, c.drift,
            sim.scene.cell.lengths, sim.scene.cell.strain_rate, sim.scene.stress,
            np.array([sim.scene.time, sim.scene.cell.shear_step, sim.scene.cycle])]


def _run(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    err = io.StringIO()
    code = run_deck(str(p), options=Options(workdir=str(tmp_path), history_every=EVERY),
                    out=io.StringIO(), err=err)
    assert code == 0, err.getvalue()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_during_cycle(tmp_path, sig):
    deck = tmp_path / "long.dat"
    deck.write_text(SETUP + LONG)
    hist = tmp_path / "long.history.csv"
    p = subprocess.Popen([sys.executable, "-m", "trubal.cli", "run", "-q", "--history-every",
                          str(EVERY), str(deck)], cwd=tmp_path, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.time()
        # the history is written in blocks: once the first block is out, it is cycling the
        # long command (the setup's 900 cycles give ~18 rows, less than a block)
        while time.time() - t0 < 120 and p.poll() is None:
            if hist.exists() and hist.stat().st_size > 20000:
                break
            time.sleep(0.05)
        assert p.poll() is None, p.communicate()
        p.send_signal(sig)
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == EXIT_INTERRUPTED, err
    snap = tmp_path / "long.interrupted.sav"
    assert snap.exists() and str(snap) in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "never.sav").exists()
    assert [f for f in os.listdir(tmp_path) if f.startswith(".trubal-save-")] == []
    sim, _ = Simulation.from_snapshot(str(snap))
    k = sim.scene.cycle
    assert k > 900 and k % EVERY == 0     # stopped at a step (chunk) boundary
    # the history is flushed: its last row is the cycle of the snapshot
    rows = list(csv.DictReader(open(hist)))
    assert int(rows[-1]["cycle"]) == k
    assert all(np.isfinite(float(r["mean_stress"])) for r in rows)

    # continue the snapshot, and compare with an uninterrupted run of the same total
    more = 150
    (tmp_path / "long.interrupted.sav").rename(tmp_path / "int.sav")
    _run(tmp_path, "cont.dat", f"restart int.sav\nc {more} s0=-2e5\nsave cont.sav\n")
    _run(tmp_path, "ref.dat", SETUP + f"c {k - 900} s0=-2e5\nc {more} s0=-2e5\nsave ref.sav\n")
    a, _ = Simulation.from_snapshot(str(tmp_path / "cont.sav"))
    b, _ = Simulation.from_snapshot(str(tmp_path / "ref.sav"))
    assert a.scene.cycle == b.scene.cycle == k + more
    for x, y in zip(_arrays(a), _arrays(b)):
        assert np.array_equal(x, y)
