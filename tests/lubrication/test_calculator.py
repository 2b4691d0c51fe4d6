import json

from click.testing import CliRunner

from trubal.lubrication.calculator import lub_command
from trubal.lubrication.closed_form import squeeze_force


def test_json_output_parses(tmp_path):
    csv = tmp_path / "p.csv"
    res = CliRunner().invoke(lub_command, ["--h0", "0.5", "--w", "-1",
                                           "--grid", "40", "--json",
                                           "--pressure-csv", str(csv)])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    for key in ("fz", "fx", "fy", "iterations", "residual", "method",
                "grid"):
        assert key in d
    ex = squeeze_force(10., 10., 0.5, -1., 1., 0.1, 1., True)
    assert abs(d["fz"] / ex - 1.0) < 1e-3
    assert d["method"] == "direct" and d["grid"] == 40
    assert len(csv.read_text().splitlines()) == 41 * 41 + 1


def test_closed_and_text_output():
    res = CliRunner().invoke(lub_command, ["--method", "closed"])
    assert res.exit_code == 0 and "fz" in res.output


def test_user_errors_are_messages():
    r = CliRunner().invoke(lub_command, ["--r1", "-3"])
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert "must be > 0" in r.output
    r = CliRunner().invoke(lub_command, ["--method", "closed",
                                         "--pressure-png", "x.png"])
    assert r.exit_code == 2 and "pressure field" in r.output
