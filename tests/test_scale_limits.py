"""Cells, radii, densities and counts at the edges of double precision and memory (issue 19,
items 2 and 10): each case either runs or stops with a message naming the value out of range
and what would be accepted; never a traceback or a crash.

The decks run in one child process (a crash there is a failed test, not a dead test run)."""
import textwrap

import numpy as np
import pytest

from trubal.engine.neighbors import box_layout
from trubal.engine.simulation import OutOfRange, Simulation

from helpers import run_in_children

MATERIAL = "dens 1000 1\nno 1e8 1 1\nsh 1e8 1 1\n"

# name -> (deck, exit status, fragments of stderr)
CASES = {
    "huge_cell": ("start 1e12 1e12 1e12 27 305 0\nrad 10 1\n" + MATERIAL + "gen 100 1 1\nc 10\n",
                  2, ["radius 10 (size type 1) is too small for the cell",
                      "1e+11 radii", "at most 1e+09", "give a radius of at least 1e+03"]),
    "huger_cell": ("start 1e30 1e30 1e30 27 305 0\nrad 10 1\n" + MATERIAL + "gen 100 1 1\n"
                   "c 10\n", 2, ["radius 10 (size type 1) is too small for the cell"]),
    "width_overflow": ("start 1e101 1 1 27 305 0\n", 2,
                       ["xmax 1e+101 is out of range", "between 1e-100 and 1e+100"]),
    "width_underflow": ("start 1 1 1e-101 27 305 0\n", 2, ["zmax 1e-101 is out of range"]),
    "nbox_negative": ("start 240 240 240 -5 305 0\n", 2,
                      ["nbox -5 is out of range", "give 0 (trubal chooses the boxes)"]),
    "tiny_radius": ("start 240 240 240 27 305 0\nrad 1e-300 1\n" + MATERIAL + "gen 10 1 1\n"
                    "c 1\n", 2, ["radius 1e-300 (size type 1) is too small for the cell",
                                 "give a radius of at least 2.4e-07"]),
    "inertia_underflow": ("start 1e-90 1e-90 1e-90 27 305 0\nrad 1e-91 1\n" + MATERIAL
                          + "gen 3 1 1\nc 1\n", 2,
                          ["density 1000 is out of range for size type 1 (radius 1e-91)",
                           "the density must lie between"]),
    "inertia_underflow_density_first": (
        "start 1e-90 1e-90 1e-90 27 305 0\n" + MATERIAL + "rad 1e-91 1\n", 2,
        ["radius 1e-91 is out of range for size type 1 with density 1000",
         "the radius must lie between 2.27e-61 and 2.27e+59"]),
    "gen_beyond_memory": ("start 1e6 1e6 1e6 27 1e15 0\nrad 1 1\ngen 1e12 1 1\n", 2,
                          ["1000000000000 spheres would need about", "of memory: at most"]),
    "gen_seed_huge": ("start 240 240 240 27 305 0\ngen seed 1e15\nrad 10 1\ngen 5 1 1\n", 0, []),
    # these run: a huge cell with few spheres, a tiny cell, a huge nbox
    "huge_cell_few_spheres": ("start 1e8 1e8 1e8 27 305 0\nrad 0.5 1\n" + MATERIAL
                              + "gen 300 1 1\nc 20\npr i\n", 0, []),
    "tiny_cell": ("start 1e-12 1e-12 1e-12 27 305 0\nrad 1e-13 1\n" + MATERIAL.replace(
        "1e8", "1e-3") + "gen 60 1 1\ngrid -0.1 -0.1 -0.1 0 0 0\nc 50\npr i\n", 0, []),
    "huge_nbox": ("start 240 240 240 1e18 305 0\nrad 10 1\n" + MATERIAL + "gen 50 1 1\n"
                  "c 10\npr i e\n", 0, []),
}

CHILD = textwrap.dedent("""
    import io, json, sys
    from trubal.batch import run_deck
    from trubal.session import Options
    folder = sys.argv[1]
    for name in sys.argv[2:]:
        print(json.dumps({"started": name}), flush=True)
        out, err = io.StringIO(), io.StringIO()
        try:
            code = run_deck(f"{folder}/{name}.dat", options=Options(workdir=folder), out=out,
                            err=err)
        except Exception as e:       # (a traceback: the test reports it)
            code = f"raised {type(e).__name__}: {e}"
        print(json.dumps({"name": name, "code": code, "err": err.getvalue()}), flush=True)
""")


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scale")
    for name, (deck, _, _) in CASES.items():
        (folder / f"{name}.dat").write_text(deck)
    return run_in_children(CHILD, folder, CASES, lambda name, status, stderr: {
        "crashed": f"the child died (status {status}) in {name}:\n{stderr[-3000:]}"})


@pytest.mark.parametrize("name", list(CASES))
def test_case_runs_or_stops_with_a_message(outcomes, name):
    row = outcomes[name]
    assert "crashed" not in row, row["crashed"]
    _, want, fragments = CASES[name]
    assert row["code"] == want, row["err"]
    assert "Traceback" not in row["err"] and "numpy" not in row["err"], row["err"]
    for fragment in fragments:
        assert fragment in row["err"], row["err"]


def test_box_layout_of_a_cell_far_wider_than_int64_counts():
    for width, reach in ((1e12, 21.0), (1e30, 21.0), (1e300, 21.0), (1e300, 1e-300)):
        layout, _ = box_layout([width] * 3, reach, 305, 27)
        assert layout.dtype == np.int64 and np.all(layout >= 1)
        assert int(np.prod(layout)) <= 2 * 305


def test_the_limits_travel_as_data():
    with pytest.raises(OutOfRange) as e:
        Simulation([1e12] * 3, 10, 0).set_radius(10.0, 1)
    assert e.value.quantity == "cell_to_radius" and e.value.high == 1e9
    assert e.value.value == pytest.approx(1e11) and e.value.context["radius"] == 10.0
    sim = Simulation([1e-90] * 3, 10, 0)
    sim.set_density(1000.0, 1)
    with pytest.raises(OutOfRange) as e:
        sim.set_radius(1e-91, 1)
    lo, hi = e.value.low, e.value.high
    assert e.value.quantity == "radius" and lo < 1e-60 < hi
    # the range given is the range accepted
    Simulation([1e-55] * 3, 10, 0).set_radius(lo * 1.01, 1)


def test_a_cell_grown_past_the_limit_stops_the_cycle():
    from trubal.session import Session, SessionError
    import io
    s = Session(out=io.StringIO(), err=io.StringIO())
    for line in ("start 100 100 100 0 20 0", "rad 5 1", MATERIAL.splitlines()[0],
                 "no 1e8 1 1", "sh 1e8 1 1", "gen 10 1 1", "c 2"):
        s.execute(line)
    s.sim.scene.cell.lengths *= 1e9       # as a run expanding without end would leave it
    s.sim.scene.contacts.valid = False
    s.execute("zero")                     # (a command between: the Cycle plans afresh)
    with pytest.raises(SessionError, match="the cell has grown to a width of 1e[+]11"):
        s.execute("c 2")
