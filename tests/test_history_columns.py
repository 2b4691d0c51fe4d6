"""The registry of output quantities (trubal.quantities) is what the history file writes and what
docs/history.md lists: every column, in order, with its unit and its meaning."""
import csv
from pathlib import Path

from trubal import quantities
from trubal.history import COLUMNS
from trubal.quantities import QUANTITIES
from trubal.session import Options, Session
from helpers import small_deck

PAGE = Path(__file__).resolve().parent.parent / "docs" / "history.md"


def table():
    rows = []
    for line in PAGE.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("| `") and len(cells) == 3:
            rows.append(cells)
    return rows


def test_the_page_lists_the_registry_in_order():
    """A column added to (or changed in) the registry without its line on the page fails
    here: `python -m trubal.quantities --update docs/history.md` writes the table."""
    assert table() == [[f"`{q.name}`", q.unit, q.description] for q in QUANTITIES]
    page = PAGE.read_text()
    assert quantities.markdown_table() in page and quantities.with_table(page) == page
    for q in QUANTITIES:
        assert q.unit and len(q.description) > 5, q.name


def test_update_writes_the_registry_table_into_the_page(tmp_path):
    """What the recipe's step does: a page whose table is out of date (a column missing, a
    line changed) gets the registry's table, and the text around it stays."""
    page = PAGE.read_text()
    lines = page.split("\n")
    stale = "\n".join(line for line in lines if not line.startswith("| `rattlers`"))
    stale = stale.replace("| `time` | time | simulated time |", "| `time` | s | old |")
    assert stale != page
    copy = tmp_path / "history.md"
    copy.write_text(stale)
    assert quantities.main(["--update", str(copy)]) == 0
    assert copy.read_text() == page
    assert quantities.main(["--update", str(tmp_path / "none.md")]) == 2
    (tmp_path / "bare.md").write_text("# no table\n")
    assert quantities.main(["--update", str(tmp_path / "bare.md")]) == 2


def test_the_columns_are_those_of_a_written_history(tmp_path):
    s = Session(options=Options(workdir=str(tmp_path)), history_name="h.history.csv")
    s.execute("start 10 10 10 0 10 0")
    s.close()
    header = (tmp_path / "h.history.csv").read_text().splitlines()[0].split(",")
    assert header == COLUMNS == [q.name for q in QUANTITIES]


def test_a_row_holds_what_the_registry_computes_from_the_measures(tmp_path):
    """Each value of a PRint row is its quantity's computation from Simulation.measure(),
    written in full precision (a loaded assembly: the numbers are not trivial)."""
    s = Session(options=Options(workdir=str(tmp_path), history_every=10 ** 6),
                history_name="h.history.csv")
    for line in (small_deck() + "grid 0 0 -1e-3 0 0 0\nc 40\npr s\n").splitlines():
        s.execute(line)
    m = s.sim.measure()          # PRint changes nothing: the numbers of its row
    s.close()
    rows = list(csv.DictReader(open(tmp_path / "h.history.csv")))
    row = rows[-1]
    assert row["source"] == "print" and m["contacts"] > 0 and m["s33"] < 0.0
    for q in QUANTITIES:
        want = q.value(dict(m, source="print"))
        if q.name == "source":
            assert row[q.name] == want
        else:
            assert float(row[q.name]) == float(want), q.name
    assert float(row["shear_strain"]) == 2.0 / 3.0 * (m["e33"] - 0.5 * (m["e11"] + m["e22"]))
    assert float(row["shear_strain"]) != 0.0


def test_the_readme_points_to_the_page():
    readme = (PAGE.parent.parent / "README.md").read_text()
    assert "docs/history.md" in readme
