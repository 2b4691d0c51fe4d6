"""The output quantities: one entry per column of the history file, in the file's order.

Each entry names the column, its unit, the line docs/history.md gives it, the words a figure or
PRint shows it with, the format PRint writes it in, and how it is computed from the numbers
``Simulation.measure()`` returns (most are that dict's value of the same name; the ``source``
column says where the row comes from).  The history file (``trubal.history``), the PRint items
that show these numbers (``trubal.report``), ``trubal plot`` (axis labels and units, the
columns it knows) and docs/history.md (``tests/test_history_columns.py`` holds the page's table
to ``markdown_table()``) all read this registry.

Adding an output column is one entry here, put where the column is to stand, plus, for a
number the engine does not measure yet, its computation in ``Simulation.measure`` (or
``engine/measure.py``).  ``python -m trubal.quantities --update docs/history.md`` writes the
registry's table into the page (``python -m trubal.quantities`` prints it).

Units are those of the deck (trubal has none of its own); the unit column names the kind
("stress", "time" ...), "1" for a pure number.  TRUBAL's sign convention: tension positive.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

NUMBER = "1"      # the unit of a pure number


@dataclass(frozen=True)
class Quantity:
    name: str                 # the history column
    unit: str                 # a kind of unit ("stress", "time" ...) or NUMBER
    description: str          # the line of docs/history.md's table (markdown)
    label: str = ""           # plain words for an axis or a PRint line (default: the name)
    print_format: str = ""    # the format PRint writes it in (format(), "" for str())
    compute: Callable[[dict], object] | None = None   # from the row (None: row[name])

    def value(self, row: dict):
        """Its value in a row: what Simulation.measure() returns, plus 'source'."""
        return row[self.name] if self.compute is None else self.compute(row)

    @property
    def words(self) -> str:
        return self.label or self.name

    @property
    def numeric(self) -> bool:
        return self.unit != "text"

    def axis_label(self) -> str:
        """'porosity', 'mean stress [stress]': the words, and the unit unless a pure number."""
        return self.words if self.unit == NUMBER else f"{self.words} [{self.unit}]"

    def shown(self, value) -> str:
        """The value as PRint writes it."""
        return format(value, self.print_format)


def _shear_strain(row):
    return 2.0 / 3.0 * (row["e33"] - 0.5 * (row["e11"] + row["e22"]))


Q = Quantity
QUANTITIES: tuple[Quantity, ...] = (
    Q("cycle", "cycles", "cycles done since the problem was made (`Start`; a `Restart` goes "
      "on counting)"),
    Q("time", "time", "simulated time", print_format=".6g"),
    Q("s11", "stress", "normal stress of the cell in x (eq. 4.7 of the thesis: the sum over "
      "the contacts of contact force times branch vector, over the cell volume)",
      print_format=".6e"),
    Q("s22", "stress", "normal stress in y", print_format=".6e"),
    Q("s33", "stress", "normal stress in z (the axial stress of the triaxial deck)",
      print_format=".6e"),
    Q("s12", "stress", "shear stress xy", print_format=".6e"),
    Q("s23", "stress", "shear stress yz", print_format=".6e"),
    Q("s31", "stress", "shear stress zx", print_format=".6e"),
    Q("mean_stress", "stress", "(s11 + s22 + s33) / 3", "mean stress", ".6e"),
    Q("deviator", "stress", "s33 - (s11 + s22) / 2: axial minus lateral in the triaxial deck",
      "deviator", ".6e"),
    Q("e11", NUMBER, "cell strain in x, L / L_ref - 1, against the cell when the deck began "
      "(`Start` or `Restart`); negative in compression", print_format=".5e"),
    Q("e22", NUMBER, "cell strain in y", print_format=".5e"),
    Q("e33", NUMBER, "cell strain in z", print_format=".5e"),
    Q("volumetric_strain", NUMBER, "V / V_ref - 1", "volumetric strain", ".5e"),
    Q("shear_strain", NUMBER, "eps_q = 2/3 (e33 - (e11 + e22) / 2)", "shear strain", ".5e",
      compute=_shear_strain),
    Q("porosity", NUMBER, "1 - (volume of the spheres) / (cell volume), overlaps ignored",
      print_format=".5f"),
    Q("coordination", NUMBER, "contacts per sphere, 2 C / N", print_format=".4f"),
    Q("coordination_mechanical", NUMBER, "the mechanical coordination: rattlers (spheres with "
      "fewer than two contacts) removed, repeatedly, then 2 C' / N' over the spheres left",
      "mechanical coordination", ".4f"),
    Q("coordination_loaded", NUMBER, "2 C_f / N, C_f the contacts whose normal force exceeds "
      "5% of the mean normal force (`LOADED_FRACTION` in `trubal/engine/measure.py`)",
      "coordination of the loaded contacts", ".4f"),
    Q("rattlers", "count", "the number of spheres the mechanical coordination removed"),
    Q("sliding_fraction", NUMBER, "fraction of the contacts at the Coulomb limit",
      "sliding fraction", ".4f"),
    Q("constraint_ratio", NUMBER, "R = r / 3 (2 - S), r the coordination and S the sliding "
      "fraction", "constraint ratio", ".4f"),
    Q("kinetic_energy", "energy", "of the motion relative to the strain field of the cell, "
      "translation and rotation", "kinetic energy", ".5e"),
    Q("unbalanced_force", NUMBER, "mean resultant force on the spheres over the mean contact "
      "force (0 while there are no contacts)", "unbalanced force ratio", ".4e"),
    Q("contacts", "count", "number of contacts (pairs with a normal force > 0)"),
    Q("ed11", "1 / time", "strain rate of the cell in x at that moment (the servo changes it)",
      print_format=".4e"),
    Q("ed22", "1 / time", "strain rate in y", print_format=".4e"),
    Q("ed33", "1 / time", "strain rate in z", print_format=".4e"),
    Q("source", "text", "`cycle` for a regular row, `print` for a row written by `PRint`"),
)
del Q

BY_NAME: dict[str, Quantity] = {q.name: q for q in QUANTITIES}
COLUMNS: list[str] = [q.name for q in QUANTITIES]
NUMERIC: list[str] = [q.name for q in QUANTITIES if q.numeric]


def row(measured: dict, source: str) -> list:
    """The values of a history row, in column order, from Simulation.measure()'s dict."""
    values = dict(measured)
    values["source"] = source
    return [q.value(values) for q in QUANTITIES]


def shown(m: dict, name: str) -> str:
    """'porosity 0.41234': a quantity's words and its value as PRint writes it."""
    q = BY_NAME[name]
    return f"{q.words} {q.shown(q.value(m))}"


def value(m: dict, name: str) -> str:
    """A quantity's value as PRint writes it (for a line that words it its own way)."""
    q = BY_NAME[name]
    return q.shown(q.value(m))


def markdown_table() -> str:
    """The column table of docs/history.md."""
    lines = ["| column | unit | meaning |", "|---|---|---|"]
    lines += [f"| `{q.name}` | {q.unit} | {q.description} |" for q in QUANTITIES]
    return "\n".join(lines)


def with_table(page: str) -> str:
    """``page`` (docs/history.md's text) with its column table replaced by markdown_table()."""
    lines = page.split("\n")
    head = lines.index(markdown_table().split("\n")[0])
    end = head
    while end < len(lines) and lines[end].startswith("|"):
        end += 1
    return "\n".join(lines[:head] + markdown_table().split("\n") + lines[end:])


def main(argv=None):
    """``python -m trubal.quantities``: print the table; ``--update PAGE``: write it into
    PAGE (docs/history.md) in place of the table there."""
    import sys
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        print(markdown_table())
        return 0
    if len(argv) != 2 or argv[0] != "--update":
        print("usage: python -m trubal.quantities [--update docs/history.md]", file=sys.stderr)
        return 2
    try:
        with open(argv[1], encoding="utf-8") as fh:
            page = fh.read()
        text = with_table(page)
    except OSError as e:
        print(f"error: cannot read {argv[1]}: {e.strerror}", file=sys.stderr)
        return 2
    except ValueError:
        print(f"error: {argv[1]} has no table headed '| column | unit | meaning |'",
              file=sys.stderr)
        return 2
    if text != page:
        with open(argv[1], "w", encoding="utf-8") as fh:
            fh.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
