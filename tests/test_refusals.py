"""The engine's refusals in TRUBAL's words (issue 17, part 5): the engine raises a reason and
its data in its own terms, naming no command; the session words it (trubal/refusals.py) as
trubal always has, naming the command or parameter that puts it right, and keeps its class,
so that an instability still ends a batch run with exit 3."""
import io

import pytest

from trubal import refusals
from trubal.engine.errors import EngineError, InstabilityError, Note
from trubal.engine.simulation import Simulation
from trubal.session import Options, Session

S = "start 24 24 24 0 200 0\nrad 2 1\ndens 1000 1\nno 1e8 1 1\nsh 1e8 1 1\nfric 0.5 1 1\n"
G = S + "gen 60 1 1\nfrac 0.1\ngain 1e-7 0.2\n"
WALLS = S + "cr 5 5 5 1 1\ncr 10 20 10 1 1\nwall pos 5 20\n"
SMALL = "start 10 10 10 0 5 0\nrad {r} 1\ndens 1 1\nno 1 1 1\nsh 1 1 1\ncr 5 5 5 1 1\n"
E = "start 24 24 24 0 5 0\n"

# (lines, the message of the last line's refusal) as trubal 0.1 gave them before the engine
# stopped naming commands
CASES = [
    ("start -1 10 10 0 5 0", "xmax must be a finite number greater than zero (got -1)"),
    ("start 10 0 10 0 5 0", "ymax must be a finite number greater than zero (got 0)"),
    ("start 10 10 10 0 0 0", "nball must be a whole number of at least 1 (got 0)"),
    (E + "rad -1 1", "radius must be a finite number greater than zero (got -1)"),
    (E + "rad 1 9", "isize must be a whole number from 1 to 5 (got 9)"),
    (E + "dens 0 1", "density must be a finite number greater than zero (got 0)"),
    (E + "no 0 1 1", "normal stiffness must be a finite number greater than zero (got 0)"),
    (E + "no 1 9 1", "isurf must be a whole number from 1 to 5 (got 9)"),
    (E + "sh 1 1 6", "jsurf must be a whole number from 1 to 5 (got 6)"),
    (E + "sh -1 1 1", "shear stiffness must be a finite number greater than zero (got -1)"),
    (E + "fric -1 1 1", "friction coefficient must be finite and not negative (got -1)"),
    (E + "damp 1 1 2 0", "imass must be 0 (on) or 1 (off) (got 2)"),
    (E + "damp 1 1 0 3", "istiff must be 0 (on) or 1 (off) (got 3)"),
    (E + "frac 2", "the time-step fraction must lie in (0, 1] (got 2)"),
    (E + "gain 1 -1", "the strain-rate limit edmax must be finite and not negative (got -1)"),
    (E + "mode 2", "servo mode must be 0 or 1 (got 2)"),
    (E + "vis 1 tol 2", "TOL must lie between 0 and 1 (got 2)"),
    (E + "vis 1 method database hmin 0.2",
     "METHOD database: the table was computed with HMIN 0.1, so HMIN 0.2 cannot be used with "
     "it (use METHOD direct or closed for another HMIN)"),
    (E + "vis 1 hmin 2 hmax 1", "the film limits must satisfy 0 < hmin < hmax (got hmin 2, "
                                "hmax 1)"),
    (E + "rad 1 1\ngen 6 1 1", "6 more spheres would exceed the limit of 5 set by Start (0 "
                               "exist)"),
    (E + "gen 2 2 1", "no radius is defined for size type 2: give RAdius r 2 first"),
    (E + "cr 1 1 1 1 1", "no radius is defined for size type 1: give RAdius r 1 first"),
    (E + "rad 1 1\ncr 1 1 1 1 0", "isurf must be a whole number from 1 to 5 (got 0)"),
    (E + "rad 1 1\ncr 1 30 1 1 1", "y = 30 lies outside the cell [0, 24)"),
    (E + "2-d\ngra 0 0 1", "in 2-D mode the spheres cannot move in z: give gz = 0"),
    (E + "gra 0 0 1\n2-d", "gravity has a z component; in 2-D mode give GRAvity gx gy 0 first"),
    (E + "rad 1 1\ncr 1 1 1 1 1\ncr 5 5 5 1 1\n2-d",
     "spheres at different z already exist; give 2-D before GENerate and CReat (2-D mode puts "
     "every sphere on the mid-plane)"),
    (E + "hertz 0 0.3 1", "the shear modulus gmod must be a finite number greater than zero "
                          "(got 0)"),
    (E + "hertz 1e9 0.3 8", "isize must be a whole number from 1 to 5 (got 8)"),
    (E + "rad 1 1\ncr 1 1 1 1 1\nfix 2 0 0 0 0 0 all",
     "the six Fix flags must each be 0 (free) or 1 (held)"),
    (E + "fix 1 0 0 0 0 0 all", "there are no spheres to fix: GENerate or CReat some first"),
    (E + "rad 1 1\ncr 1 1 1 1 1\nfix 1 0 0 0 0 0 7",
     "there is no sphere 7: spheres are numbered 1 to 1 (PRint Balls lists them)"),
    (E + "wall pos 30 40", "the wall positions must satisfy 0 <= ybot < ytop <= 24 (got 30, "
                           "40)"),
    (E + "wall pos 1 20", "there are no spheres for the walls to capture: the walls are made of "
                          "the spheres the planes cut, so make a compacted sample first"),
    (WALLS + "wall gain -1", "the wall gain must be finite and not negative (got -1)"),
    (E + "c 1", "there are no spheres: GENerate or CReat some first"),
    (E + "rad 1 1\nno 1 1 1\nsh 1 1 1\ngen 3 1 1\nc 1",
     "no density is defined for size type(s) [1]: give Density first"),
    (E + "rad 1 1\ndens 1 1\ngen 3 1 1\nc 1",
     "no contact stiffness is defined for the surface types present: give Normal and SHear "
     "first"),
    (G + "c -1", "the number of cycles must be a whole number >= 0 (got -1)"),
    (G + "c 1 s0 -1 s11 -1", "these servo targets fight over the same strain rate: S0, S11; "
                             "allowed: S0 alone, S1MS2 (with S33), or any of S11, S22, S33"),
    (G + "grid 1e30 0 0\nc 1",
     "the strain rates would change the cell by 2.59e+27 of its size in one step (time step "
     "0.002589); keep |rate| x dt below 0.05 (GRID, or edmax of GAIN under servo)"),
    ("start 60 60 60 27 40 0\nrad 5 1\nden 1000 1\ncr 30 30 30 1 1\nno 1e300 1 1\n"
     "sh 1e300 1 1\nfrac 1e-300\nc 10",
     "the time step underflows to 0 (fraction 1e-300 of the critical 1.023e-147): the spheres "
     "would never move; give a larger FRAction"),
    (SMALL.format(r=2.5) + "c 1",
     "the cell (smallest width 10) has shrunk to twice the interaction range (2 x largest "
     "radius = 5) or below: the periodic images of a sphere would touch it. Use a larger cell "
     "(more spheres)"),
    (SMALL.format(r=2.2) + "vis 1 hmax 1\nc 1",
     "the cell (smallest width 10) has shrunk to twice the interaction range (2 x largest "
     "radius + HMAX = 5.4) or below: the periodic images of a sphere would touch it. Use a "
     "larger cell (more spheres) or a smaller HMAX"),
    (E + "probe e11", "there are no spheres: GENerate or CReat some first"),
    (WALLS + "probe e22", "with walls, only PRObe E11 and E33 (the periodic directions without "
                          "a wall shear) make sense"),
    (G + "grid 0 0 0 1e-2\nc 20\nprobe e23",
     "PRObe E23 needs a cell without a shear step (the probe relabels the axes, and the step "
     "belongs to x across y)"),
    (E + "2-d\nrad 2 1\ndens 1 1\nno 1 1 1\nsh 1 1 1\ngen 3 1 1\nprobe e31",
     "PRObe E31 shears in z, which 2-D mode forbids"),
]


def _refusal(deck, tmp_path):
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    *lines, last = deck.strip().splitlines()
    for line in lines:
        s.execute(line)
    with pytest.raises(EngineError) as e:
        s.execute(last)
    return e.value


@pytest.mark.parametrize("deck, message", CASES, ids=[c[0].splitlines()[-1] for c in CASES])
def test_a_refusal_reads_as_before(deck, message, tmp_path):
    e = _refusal(deck, tmp_path)
    assert str(e) == message
    assert e.worded and e.reason


def test_the_engine_says_it_without_commands(tmp_path):
    """The same refusals from the engine alone: its own terms, the values as data."""
    sim = Simulation([24.0] * 3, 5)
    with pytest.raises(EngineError) as e:
        sim.generate(2, 2, 1)
    assert (e.value.reason, e.value.data) == ("no_radius", {"size_type": 2})
    assert str(e.value) == "no radius is defined for size type 2"
    with pytest.raises(EngineError) as e:
        sim.set_normal_stiffness(1.0, 1, 9)
    assert e.value.reason == "not_in_range" and e.value.data == {
        "quantity": "second_surface_type", "value": 9, "low": 1, "high": 5}
    with pytest.raises(EngineError) as e:
        sim.cycle(1)
    assert (e.value.reason, e.value.data) == ("no_spheres", {"purpose": "cycle"})
    assert str(e.value) == "there are no spheres"
    assert refusals.engine_message(e.value) == ("there are no spheres: GENerate or CReat some "
                                                "first")
    assert not e.value.worded         # (the engine alone never words it)


def test_an_instability_keeps_its_class_and_words(tmp_path):
    deck = ("start 40 40 40 0 20 0\nrad 4 1\ndens 1 1\nno 1 1 1\nsh 1 1 1\ngen 5 1 1\n"
            "damp 1e300 1e300 0 0\nc 5")
    e = _refusal(deck, tmp_path)
    assert isinstance(e, InstabilityError) and e.reason == "non_finite"
    assert e.data == {"at": 1, "kept": 0, "fraction": 0.05}
    assert str(e) == ("the forces became non-finite at cycle 1: the run is numerically "
                      "unstable. Reduce FRAction (now 0.05), the stiffness ratio between "
                      "surface types, the damping, or the servo GAIN; the state is kept as it "
                      "was at cycle 0")


def test_a_refusal_in_a_called_deck_reads_the_same(tmp_path):
    (tmp_path / "inner.dat").write_text("gen 2 2 1\n")
    e = _refusal(E + f"call {tmp_path / 'inner.dat'}", tmp_path)
    assert str(e) == "no radius is defined for size type 2: give RAdius r 2 first"


@pytest.mark.parametrize("reason, data, message", [
    ("blowing_up", dict(chunks=3, at=1200, kept=1100, fraction=0.5),
     "the kinetic energy grew more than tenfold in each of the last 3 chunks, past the elastic "
     "energy, by cycle 1200: the run is blowing up. Reduce FRAction (now 0.5) or the "
     "stiffness; the state is kept as it was at cycle 1100"),
    ("cell_lost", dict(at=40, kept=0),
     "a cell width stopped being finite and positive at cycle 40: the strain rates (GRID, or "
     "the servo's edmax) are far too large; the state is kept as it was at cycle 0"),
    ("overlap", dict(overlap=0.523, limit=0.5, at=677, kept=650, fraction=1.0),
     "an overlap reached 0.52 of the smaller radius at cycle 677 (limit 0.5): contacts this "
     "deep mean the springs are too soft for the load, the time step too large (FRAction 1) or "
     "the servo too aggressive (GAIN, edmax); the state is kept as it was at cycle 650"),
])
def test_instabilities_are_worded_as_before(reason, data, message):
    """The two a test deck cannot reach cheaply, and the overlap of inputs/hard."""
    e = InstabilityError(reason, "in the engine's terms", **data)
    assert refusals.engine_message(e) == message


def test_the_servo_note_is_worded_as_before():
    note = Note("servo_hunting", "in the engine's terms", swings=31, rate_limit=0.1,
                gain=2e-4)
    assert refusals.note_text(note) == (
        "warning: the servo is hunting: its strain rate jumped between +edmax and -edmax (0.1) "
        "31 times in the last chunk; reduce GAIN (now 0.0002)")
