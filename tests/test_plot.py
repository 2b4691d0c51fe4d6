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


def test_a_history_without_a_drawn_column_plots_what_it_has(history, tmp_path):
    """An older history that lacks a column a figure draws: the curves that need it are left
    out, their empty panel says which column, and a note names the file and the column."""
    older = _rewrite(history, tmp_path / "older.history.csv", drop=("s33", "constraint_ratio"))
    h = load_history(older)
    assert "s33" not in h and "constraint_ratio" not in h and "s11" in h
    notes = []
    fig = plot_histories([older], tmp_path / "older.png", notes=notes)
    assert (tmp_path / "older.png").read_bytes().startswith(PNG_MAGIC)
    ax_q, ax_p, ax_v, ax_c = fig.axes
    # q needs s33: (a) and (c) are empty and say why; (b) and (d) are drawn from what is there
    assert [len(_labelled_lines(ax)) for ax in fig.axes] == [0, 0, 1, 1]
    for ax in (ax_q, ax_p):
        assert any("not in the history" in t.get_text() and "s33" in t.get_text()
                   for t in ax.texts)
    want = load_history(history)
    x, y = _labelled_lines(ax_v)[0].get_data()
    np.testing.assert_allclose(y, -100.0 * want["volumetric_strain"])
    x, y = _labelled_lines(ax_c)[0].get_data()
    np.testing.assert_array_equal(y, want["coordination"])
    assert len(notes) == 1
    assert str(older) in notes[0] and "s33, constraint_ratio" in notes[0]
    assert "(a), (c), (d)" in notes[0]
    # the same file beside a complete one: the complete one draws every panel, the note
    # names only the older file
    notes = []
    fig = plot_histories([history, older], None, notes=notes)
    assert [len(_labelled_lines(ax)) for ax in fig.axes] == [1, 1, 2, 3]
    assert len(notes) == 1 and str(older) in notes[0] and str(history) not in notes[0]
    # a complete history gives no note
    notes = []
    plot_histories([history], None, kind="compaction", notes=notes)
    assert notes == []
    # compaction: the panel of the missing column is empty, the others drawn
    sparse = _rewrite(history, tmp_path / "sparse.history.csv", drop=("porosity",
                                                                         "unbalanced_force"))
    notes = []
    fig = plot_histories([sparse], None, kind="compaction", notes=notes)
    assert [len(_labelled_lines(ax)) for ax in fig.axes] == [1, 0, 1, 0]
    assert "porosity, unbalanced_force" in notes[0] and "(b), (d)" in notes[0]


def test_the_command_notes_what_an_older_history_lacks(history, tmp_path):
    older = _rewrite(history, tmp_path / "older.history.csv", drop=("coordination",))
    out = tmp_path / "older.png"
    r = CliRunner().invoke(plot_command, [str(older), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert out.read_bytes().startswith(PNG_MAGIC)
    assert f"note: {older} has no column coordination" in r.output
    assert "panel (d) drawn without it" in r.output and f"wrote {out}" in r.output
    r = CliRunner().invoke(plot_command, [str(history), "-o", str(out)])
    assert r.exit_code == 0 and "note:" not in r.output


def test_columns_named_on_the_command_line(history, tmp_path):
    """--column draws history columns against the cycle, labelled from the registry; a
    column asked for that a history lacks is an error naming the file and the column."""
    from trubal.quantities import BY_NAME
    out = tmp_path / "cols.png"
    fig = plot_histories([history], out, columns=["coordination_loaded", "s33", "rattlers"])
    assert out.read_bytes().startswith(PNG_MAGIC)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        BY_NAME["coordination_loaded"].axis_label(), "s33 [stress]", "rattlers [count]"]
    h = load_history(history)
    x, y = _labelled_lines(fig.axes[1])[0].get_data()
    np.testing.assert_array_equal(x, h["cycle"])
    np.testing.assert_array_equal(y, h["s33"])       # as written: tension positive
    older = _rewrite(history, tmp_path / "older.history.csv", drop=("rattlers",))
    plot_histories([older], None, columns=["s33"])    # it has that one
    with pytest.raises(PlotError, match=r"older.history.csv: the history has no column "
                                        r"rattlers .*leave out --column rattlers"):
        plot_histories([history, older], None, columns=["s33", "rattlers"])
    # a column a newer trubal wrote can be asked for by name
    newer = _rewrite(history, tmp_path / "newer.history.csv", extra="rolling_moment")
    fig = plot_histories([newer], None, columns=["rolling_moment"])
    assert list(_labelled_lines(fig.axes[0])[0].get_data()[1]) == [1.5] * len(h["cycle"])
    with pytest.raises(PlotError, match="--column nonsense: no such history column"):
        plot_histories([history], None, columns=["nonsense"])
    with pytest.raises(PlotError, match="source column is text"):
        plot_histories([history], None, columns=["source"])
    with pytest.raises(PlotError, match="leave out --kind compaction"):
        plot_histories([history], None, kind="compaction", columns=["s33"])
    with pytest.raises(PlotError, match="needs the columns"):
        plot_histories([history], None, kind="columns")
    runner = CliRunner()
    r = runner.invoke(plot_command, [str(history), "-o", str(out), "--column", "porosity",
                                     "--column", "e33"])
    assert r.exit_code == 0, r.output
    r = runner.invoke(plot_command, [str(older), "-o", str(out), "--column", "rattlers"])
    assert r.exit_code == 1 and "has no column rattlers" in r.output
    assert "Traceback" not in r.output and isinstance(r.exception, SystemExit)
