"""PRObe (issue 19): a note beside a modulus measured away from equilibrium, and Ctrl-C (the
session's interrupt) stops a probe with the state exactly as before it."""
import io

import numpy as np
import pytest

from trubal.engine.errors import EngineError
from trubal.engine.simulation import Simulation
from trubal.session import Options, Session

SETUP = """start 24 24 24 27 200 0
rad 2 1
dens 1000 1
no 1e8 1 1
sh 1e8 1 1
fric 0.5 1 1
damp 0.3 3 0 1
gen 120 1 1
frac 0.1
gain 1e-7 0.2
"""
COMPACTING = "c 500 s0 -1e5\n"                      # still being pressed together
EQUILIBRATED = "c 3000 s0 -1e5\ngrid 0 0 0 0 0 0\nc 2500\n"
SHEARING = EQUILIBRATED + "grid 0 0 -0.05 0 0 0\nc 300\n"


class Stop:
    """The session's interrupt, as the REPL's and the batch's SIGINT handlers set it: True
    from the ``after``-th poll on."""

    def __init__(self, after=None):
        self.after, self.polls = after, 0

    def __call__(self):
        self.polls += 1
        return self.after is not None and self.polls >= self.after


def session(tmp_path, deck, stop=None):
    out, err = io.StringIO(), io.StringIO()
    s = Session(out=out, err=err, options=Options(workdir=str(tmp_path)), interrupt=stop)
    for line in (SETUP + deck).strip().splitlines():
        s.execute(line)
    if stop is not None:
        stop.polls = 0
    return s, out, err


def probe_text(s, out, word):
    start = len(out.getvalue())
    r = s.execute(f"probe {word}")
    return r, out.getvalue()[start:]


def test_equilibrated_sample_gets_no_note(tmp_path):
    s, out, _ = session(tmp_path, EQUILIBRATED)
    for word in ("e11", "e12", "e1m3"):
        r, text = probe_text(s, out, word)
        assert r["modulus"] > 0, text
        assert "note" not in text and "equilibrium" not in text, text


@pytest.mark.parametrize("deck, word", [(COMPACTING, "e11"), (SHEARING, "e11"),
                                        (SHEARING, "e1m3")])
def test_sample_away_from_equilibrium_gets_a_note(tmp_path, deck, word):
    s, out, _ = session(tmp_path, deck)
    r, text = probe_text(s, out, word)
    lines = text.splitlines()
    at = [i for i, ln in enumerate(lines) if ln.strip().startswith("modulus")][0]
    # the note follows the figure it qualifies
    assert lines[at + 1].strip().startswith("note: not at equilibrium (at rest before the "
                                            "increment the stress measure drifted by"), text
    assert "the modulus is not a material property" in lines[at + 1]
    if r["modulus"] < 0:
        assert "note: the modulus is negative" in text


def test_a_negative_modulus_is_never_bare(tmp_path):
    s, out, _ = session(tmp_path, COMPACTING)
    r, text = probe_text(s, out, "e11")
    assert r["modulus"] < 0
    assert "not at equilibrium" in text and "the modulus is negative" in text


def _arrays(sim):
    sc = sim.scene
    s, c = sc.spheres, sc.contacts
    return [s.position, s.velocity, s.angular_velocity, s.rotation, s.force, s.moment,
            c.first, c.second, c.shear_force, c.normal_force, c.sliding, c.drift,
            sc.cell.lengths, sc.cell.strain_rate, sc.stress,
            np.array([sc.time, sc.cell.shear_step, sc.cycle])]


@pytest.mark.parametrize("after, stopped", [(1, 50), (9, 550), (20, 1150)])
def test_interrupt_stops_the_probe_and_restores_the_state(tmp_path, after, stopped):
    """The interrupt is polled every 50 cycles within each of the probe's parts (after the
    1st, 9th and 20th poll it is in its baseline, its increment and its last rest); the state
    is bit-equal to before, and the next cycles are those of a session that never probed."""
    stop = Stop()
    s, out, err = session(tmp_path, SHEARING, stop)
    before = [a.copy() for a in _arrays(s.sim)]
    stop.after = after
    r = s.execute("probe e11")
    assert r["interrupted"] and r["cycles_done"] == stopped
    assert f"probe E11 interrupted after {stopped} of 1250 cycles; no modulus. The state " \
           f"is as before the probe (cycle {s.sim.scene.cycle})" in err.getvalue()
    assert "modulus" not in out.getvalue()
    for x, y in zip(before, _arrays(s.sim)):
        assert np.array_equal(x, y)
    stop.after = None
    twin, _, _ = session(tmp_path, SHEARING)
    s.execute("c 120")
    twin.execute("c 120")
    for x, y in zip(_arrays(twin.sim), _arrays(s.sim)):
        assert np.array_equal(x, y)


def test_ctrl_c_at_the_prompt_stops_a_probe(tmp_path, capsys):
    """At the prompt, SIGINT during PRObe sets the session's interrupt (as during Cycle)
    instead of raising KeyboardInterrupt somewhere inside the probe."""
    import os
    import signal
    from trubal import repl
    from trubal.lines import Interrupt

    class SignalAtFirstPoll(Interrupt):
        sent = False

        def __call__(self):
            if not self.sent:
                self.sent = True
                os.kill(os.getpid(), signal.SIGINT)     # Ctrl-C, once the probe cycles
            return self.flag

    stop = SignalAtFirstPoll()
    s, out, err = session(tmp_path, EQUILIBRATED)
    s.interrupt = stop
    before = [a.copy() for a in _arrays(s.sim)]
    assert repl.run_line(s, "probe e11", stop) is True
    assert "probe E11 interrupted after 50 of 1250 cycles" in err.getvalue()
    assert "<prompt>: interrupted" not in capsys.readouterr().err
    for x, y in zip(before, _arrays(s.sim)):
        assert np.array_equal(x, y)


def test_probe_with_a_pore_fluid_leaves_the_fields_as_they_were(tmp_path):
    """The direct method's per-pair pressure fields warm-start the next solves: the probe puts
    them back too, so the cycles after it are those of a session that never probed."""
    from helpers import small_deck
    deck = small_deck(compaction=600) + "vis 0.5 method direct grid 8\ngrid 0 0 -1e-3 0 0 0\n" \
        "c 40\n"
    a, b = (Session(io.StringIO(), io.StringIO(), Options(workdir=str(tmp_path)))
            for _ in range(2))
    for s in (a, b):
        for line in deck.strip().splitlines():
            s.execute(line)
    a.execute("probe e11")
    a.execute("c 20")
    b.execute("c 20")
    for x, y in zip(_arrays(a.sim), _arrays(b.sim)):
        assert np.array_equal(x, y)


def test_a_loose_sample_just_generated_gets_a_note(tmp_path):
    """GENerate places the spheres apart: no contact carries force, and a modulus of zero is
    no property of an assembly."""
    s, out, _ = session(tmp_path, "")
    r, text = probe_text(s, out, "e11")
    assert r["contacts"] == 0
    assert "  note: no contact carries force: there is no assembly to measure" in text


def test_the_engine_primitives_of_the_probe(tmp_path):
    """What trubal.probe runs on: copy_state / restore_state put the state back bit for bit
    (once), and permute_axes relabels the axes, refusing a sheared cell and planar mode."""
    s, _, _ = session(tmp_path, COMPACTING)
    sim = s.sim
    before = [a.copy() for a in _arrays(sim)]
    kept = sim.copy_state()
    sim.permute_axes((1, 2, 0))
    assert np.array_equal(sim.scene.spheres.position, before[0][:, [1, 2, 0]])
    sim.cycle(30)
    sim.restore_state(kept)
    for x, y in zip(before, _arrays(sim)):
        assert np.array_equal(x, y)
    with pytest.raises(ValueError):
        sim.restore_state(kept)
    with pytest.raises(ValueError):
        sim.permute_axes((0, 0, 1))
    sim.set_strain_rate(0.0, 0.0, 0.0, 1e-3)
    sim.cycle(5)
    with pytest.raises(EngineError) as e:
        sim.permute_axes((2, 0, 1))
    assert e.value.reason == "axes_sheared"
    flat = Simulation([24.0] * 3, 5)
    flat.set_planar()
    with pytest.raises(EngineError) as e:
        flat.permute_axes((2, 0, 1))
    assert e.value.reason == "axes_planar"
