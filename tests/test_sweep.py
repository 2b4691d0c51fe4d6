"""Deck parameters and the sweep machinery on the embedded local Dask cluster."""
import csv
import json
import subprocess
import sys

import pytest

from trubal.language.parameters import check_decks, parse_assignments, substitute
from trubal.language.syntax import InputError

DECK = """start 40 40 40 27 40 0
rad 5 1
gen seed $SEED
gen 40 1 1
no 1e8 1 1
sh 1e8 1 1
fric $MU 1 1
dens 1000 1
frac 0.1
grid -0.1 -0.1 -0.1 0 0 0
c 180
grid 0 0 0 0 0 0
gain 2e-8 1e-2
c 100 s0=${P}
grid 0 0 -5e-3 0 0 0
c 100 s1ms2=${P}
"""


def test_substitution_and_errors(tmp_path):
    used = set()
    assert substitute("c 10 s0=${P} x$Q", {"P": "-1e5", "Q": "2"}, used) == "c 10 s0=-1e5 x2"
    assert used == {"P", "Q"}
    with pytest.raises(InputError) as e:
        substitute("fric $MU 1 1", {})
    assert "$MU" in e.value.message and "--set MU" in e.value.suggestion
    assert parse_assignments(["A=1", "B=x y"]) == {"A": "1", "B": "x y"}
    with pytest.raises(ValueError):
        parse_assignments(["A"])
    d = tmp_path / "d.dat"
    d.write_text(DECK)
    check_decks([str(d)], {"SEED": 1, "MU": 1, "P": 1})
    with pytest.raises(ValueError, match=r"d.dat:7: .*\$MU"):
        check_decks([str(d)], {"SEED": 1, "P": 1})
    with pytest.raises(ValueError, match="no deck uses"):
        check_decks([str(d)], {"SEED": 1, "MU": 1, "P": 1, "X": 2})


def test_run_with_set_on_the_command_line(tmp_path):
    d = tmp_path / "d.dat"
    d.write_text(DECK)
    cmd = [sys.executable, "-m", "trubal.cli", "run", "--quiet", str(d), "--output-dir",
           str(tmp_path)]
    ok = subprocess.run(cmd + ["--set", "SEED=3", "--set", "MU=0.3", "--set", "P=-2e5"],
                        capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert (tmp_path / "d.history.csv").exists()
    bad = subprocess.run(cmd + ["--set", "SEED=3", "--set", "P=-2e5"], capture_output=True,
                         text=True)
    assert bad.returncode == 2 and "$MU" in bad.stderr


def test_tiny_sweep_with_a_failure_and_resume(tmp_path):
    from trubal.sweep import load_spec, run_sweep
    (tmp_path / "d.dat").write_text(DECK)
    spec_file = tmp_path / "s.toml"
    # MU = -1 is refused by the engine: that run fails, the others go on
    spec_file.write_text('[sweep]\nname = "tiny"\ndecks = ["d.dat"]\nseeds = [1, 2]\n'
                         '[parameters]\nMU = [0.3, -1]\nP = [-2e5]\n')
    spec = load_spec(spec_file)
    assert len(spec.runs()) == 4
    results, wall = run_sweep(spec, tmp_path / "out", workers=2)
    status = [r["status"] for r in results]
    assert status.count("done") == 2 and status.count("failed") == 2
    failed = [r for r in results if r["status"] == "failed"][0]
    assert "friction coefficient must be finite and not negative" in failed["message"]
    done = [r for r in results if r["status"] == "done"][0]
    assert done["peak_deviator"] > 0 and 0 < done["porosity_end"] < 1
    base = tmp_path / "out" / "tiny"
    rows = list(csv.DictReader(open(base / "summary.csv")))
    assert len(rows) == 4 and {r["MU"] for r in rows} == {"0.3", "-1"}
    ens = list(csv.DictReader(open(base / "ensemble.csv")))
    assert [r["runs"] for r in ens] == ["2", "0"]
    # the two seeds give different samples
    a, b = [r for r in results if r["status"] == "done"]
    assert a["peak_deviator"] != b["peak_deviator"]
    # resume: finished runs are skipped, failed ones are tried again
    results2, _ = run_sweep(spec, tmp_path / "out", workers=2)
    assert sum(1 for r in results2 if r.get("skipped")) == 2
    assert json.loads((base / "MU=0.3,P=-200000.0,SEED=1" / "result.json").read_text())[
        "status"] == "done"


def test_critical_state_uses_only_settled_runs(tmp_path):
    import math
    from trubal.critical import analyse, plot
    rows = [
        {"VIS": "0", "status": "done", "settled": "True", "residual_deviator": "90000",
         "residual_mean_stress": "130000", "void_ratio_end": "0.58", "coordination_end": "4.5"},
        {"VIS": "0", "status": "done", "settled": "True", "residual_deviator": "120000",
         "residual_mean_stress": "173333.33", "void_ratio_end": "0.56", "coordination_end": "4.7"},
        {"VIS": "1", "status": "done", "settled": "False", "residual_deviator": "1",
         "residual_mean_stress": "1", "void_ratio_end": "0.5", "coordination_end": "9"},
        {"VIS": "1", "status": "failed", "settled": ""},
    ]
    res = analyse(rows)
    assert (res["runs"], res["finished"], res["settled"]) == (4, 3, 2)
    m = 90000 / 130000
    assert res["friction_angle_deg"][0] == pytest.approx(
        math.degrees(math.asin(3 * m / (6 + m))), rel=1e-4)
    assert res["coordination"][0] == pytest.approx(4.6)
    plot(rows, tmp_path / "c.png")
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"


def test_set_values_are_typed_like_the_spec():
    """--set VIS=1,0.02,x gives an integer, a float and a string, as TOML would, so result.json
    and the tables carry the same types whether a value came from the spec or the command line."""
    from trubal.sweep import _number
    assert [_number(v) for v in ("1", "0.02", "-1e5", "direct")] == [1, 0.02, -1e5, "direct"]
    assert isinstance(_number("1"), int) and isinstance(_number("-1e5"), float)
