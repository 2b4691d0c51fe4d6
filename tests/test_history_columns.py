"""docs/history.md lists every column of the history file, in order, with a unit and a meaning."""
from pathlib import Path

from trubal.history import COLUMNS
from trubal.session import Options, Session

PAGE = Path(__file__).resolve().parent.parent / "docs" / "history.md"


def table():
    rows = []
    for line in PAGE.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("| `") and len(cells) == 3:
            rows.append(cells)
    return rows


def test_the_page_lists_every_column_in_order():
    rows = table()
    assert [name.strip("`") for name, _unit, _meaning in rows] == COLUMNS
    for name, unit, meaning in rows:
        assert unit and len(meaning) > 5, name


def test_the_columns_are_those_of_a_written_history(tmp_path):
    s = Session(options=Options(workdir=str(tmp_path)), history_name="h.history.csv")
    s.execute("start 10 10 10 0 10 0")
    s.close()
    assert (tmp_path / "h.history.csv").read_text().splitlines()[0].split(",") == COLUMNS


def test_the_readme_points_to_the_page():
    readme = (PAGE.parent.parent / "README.md").read_text()
    assert "docs/history.md" in readme
