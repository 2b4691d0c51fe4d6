"""Figures from history files written by a real (tiny) batch run."""
import io

import numpy as np
import pytest
from click.testing import CliRunner

from trubal.batch import run_deck
from trubal.history import read
from trubal.plot import PlotError, load_history, plot_command, plot_histories
from trubal.session import Options

DECK = """\
start 100 100 100 27 60
rad 10 1
dens 1000 1
no 1e8 1 1
sh 1e8 1 1
fric 0.5 1 1
damp .5 .25 0 0
gen 40 1 1
frac 0.05
grid -1e-2 -1e-2 -1e-2 0 0 0
c 300
pr g i s
grid 0 0 -5e-3 0 0 0
c 200
pr g i s
stop
"""

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def history(tmp_path_factory):
    folder = tmp_path_factory.mktemp("deck")
    deck = folder / "tiny.dat"
    deck.write_text(DECK)
    rc = run_deck(str(deck), options=Options(history_every=25, workdir=str(folder)),
                  out=io.StringIO(), err=io.StringIO())
    assert rc == 0
    path = folder / "tiny.history.csv"
    assert path.exists()
    return path


def _labelled_lines(ax):
    return [ln for ln in ax.lines if not ln.get_label().startswith("_")]


def test_load_history_keeps_cycle_and_print_rows_once(history):
    raw = read(str(history))
    h = load_history(history)
    expect = sorted({int(c) for c, s in zip(raw["cycle"], raw["source"])
                     if s in ("cycle", "print")})
    assert list(h["cycle"].astype(int)) == expect
    assert len(raw["cycle"]) > len(expect)     # the PRint rows duplicate cycles


def test_triaxial_png(history, tmp_path):
    out = tmp_path / "tri.png"
    fig = plot_histories([history, history], out, labels=["a", "b"])
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 10_000
    assert len(fig.axes) == 4
    ax_q, ax_p, ax_v, ax_c = fig.axes
    assert [len(_labelled_lines(ax)) for ax in fig.axes] == [2, 2, 2, 4]
    assert [t.get_text() for t in ax_q.get_legend().get_texts()] == ["a", "b"]
    assert "compression positive" in ax_q.get_ylabel()
    assert "contraction positive" in ax_v.get_ylabel()
    # compression positive: the deck shortens the cell in z, so q and eps_q grow positive
    x, y = _labelled_lines(ax_q)[0].get_data()
    h = load_history(history)
    np.testing.assert_allclose(y, -h["deviator"], rtol=1e-9, atol=1e-9)
    assert x[-1] > 0.0 and y[-1] > 0.0
    np.testing.assert_allclose(x, -100.0 * 2 / 3 * (h["e33"] - 0.5 * (h["e11"] + h["e22"])))
    xp, yp = _labelled_lines(ax_p)[0].get_data()
    np.testing.assert_allclose(xp, -h["mean_stress"], rtol=1e-9)


def test_compaction_svg_and_default_labels(history, tmp_path):
    out = tmp_path / "comp.svg"
    fig = plot_histories([history], out, kind="compaction")
    assert out.read_bytes().lstrip().startswith(b"<?xml") and out.stat().st_size > 1000
    assert len(fig.axes) == 4
    assert [len(_labelled_lines(ax)) for ax in fig.axes] == [1, 1, 1, 1]
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["tiny"]


def test_errors(history, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(PlotError, match="not a TRUBAL history"):
        plot_histories([bad], tmp_path / "x.png")
    with pytest.raises(PlotError, match="no such file"):
        plot_histories([tmp_path / "nope.csv"], tmp_path / "x.png")
    with pytest.raises(PlotError, match="label"):
        plot_histories([history], tmp_path / "x.png", labels=["a", "b"])
    with pytest.raises(PlotError, match="extension"):
        plot_histories([history], tmp_path / "x.nope")
    header_only = tmp_path / "empty.history.csv"
    header_only.write_text(history.read_text().splitlines()[0] + "\n")
    with pytest.raises(PlotError, match="no cycle or print rows"):
        plot_histories([header_only], tmp_path / "x.png")


def test_command(history, tmp_path):
    runner = CliRunner()
    out = tmp_path / "cmd.png"
    r = runner.invoke(plot_command, [str(history), "-o", str(out), "--label", "run 1"])
    assert r.exit_code == 0, r.output
    assert out.read_bytes().startswith(PNG_MAGIC)
    r = runner.invoke(plot_command, [str(history), "-o", str(out), "--kind", "compaction"])
    assert r.exit_code == 0, r.output
    # user errors: a message and exit status, no traceback
    r = runner.invoke(plot_command, [str(tmp_path / "missing.csv"), "-o", str(out)])
    assert r.exit_code == 2 and "does not exist" in r.output
    bad = tmp_path / "bad.csv"
    bad.write_text("hello\n")
    r = runner.invoke(plot_command, [str(bad), "-o", str(out)])
    assert r.exit_code == 1 and "not a TRUBAL history" in r.output
    assert "Traceback" not in r.output and isinstance(r.exception, SystemExit)
    r = runner.invoke(plot_command, [str(history), "-o", str(out), "--kind", "shear"])
    assert r.exit_code == 2


def _rewrite(src, dst, drop=(), extra=None):
    """A copy of history src without the columns in drop, with an extra column appended."""
    import csv
    with open(src, newline="") as fh:
        rows = list(csv.reader(fh))
    keep = [k for k, name in enumerate(rows[0]) if name not in drop]
    with open(dst, "w", newline="") as fh:
        w = csv.writer(fh)
        for n, row in enumerate(rows):
            out = [row[k] for k in keep]
            if extra:
                out.append(extra if n == 0 else "1.5")
            w.writerow(out)
    return dst


def test_a_history_from_another_version_still_plots(history, tmp_path):
    """A history that lacks columns the figures do not draw (written before they existed) or
    has one they do not know (written after) gives the same figures; one that lacks a drawn
    column is refused, naming it."""
    older = _rewrite(history, tmp_path / "older.history.csv",
                     drop=("kinetic_energy", "sliding_fraction", "ed11", "ed22", "ed33"))
    newer = _rewrite(history, tmp_path / "newer.history.csv", extra="mechanical_coordination")
    want = load_history(history)
    for path in (older, newer):
        got = load_history(path)
        for c in ("cycle", "s33", "e33", "coordination", "porosity"):
            np.testing.assert_array_equal(got[c], want[c])
        fig = plot_histories([path], tmp_path / f"{path.stem}.png")
        x, y = _labelled_lines(fig.axes[0])[0].get_data()
        np.testing.assert_allclose(y, -want["deviator"], rtol=1e-9, atol=1e-9)
    assert "kinetic_energy" not in load_history(older)
    broken = _rewrite(history, tmp_path / "broken.history.csv", drop=("s33",))
    with pytest.raises(PlotError, match="columns missing: s33"):
        load_history(broken)
