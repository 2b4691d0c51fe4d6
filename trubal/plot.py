"""Figures from history files: `trubal plot HISTORY.csv [...] -o FILE.png`.

The history keeps TRUBAL's sign convention (tension positive).  The figures show soil
mechanics' instead, compression positive, and say so on each axis:

  axial strain      eps_1 = -e33,  lateral strain eps_3 = -(e11 + e22)/2
  shear strain      eps_q = 2/3 (eps_1 - eps_3) = -2/3 (e33 - (e11 + e22)/2), in %
  deviator          q = -(s33 - (s11 + s22)/2)
  mean stress       p = -(s11 + s22 + s33)/3
  volumetric strain eps_v = -(V/V0 - 1), in %: contraction positive, dilation negative

``kind="triaxial"`` (the layout of the thesis's Figure 5.1 and D.6): (a) q against eps_q,
(b) eps_v against eps_q under it, (c) q against p (the stress path), (d) coordination
number and constraint ratio against eps_q.  ``kind="compaction"``: p, porosity,
coordination number and unbalanced force against the cycle.  ``kind="columns"`` (``--column
NAME``, repeatable): any history columns against the cycle, as written.  Axis words and units
come from the registry of output quantities (``trubal.quantities``).

A history written before a column existed still plots: what needs the column is left out, an
empty panel says which column it lacked, and a note (``notes``; on stderr from the command)
names the file and the column.  Only a column asked for by name (``--column``) that a file
lacks is an error.  A file is a history if it has the ``source`` and ``cycle`` columns;
columns a newer trubal added are ignored unless asked for by name.

Only rows with source 'cycle' or 'print' are used, sorted by cycle; where a cycle has
several rows (a PRint at the end of a Cycle writes one beside the regular row) the last one
in the file is kept.  Several histories are overlaid, one colour each, with a legend
(labels default to the file names without '.history.csv').

The figures are drawn on matplotlib's Agg canvas without pyplot, so no screen is needed and
no global figure state is left behind.
"""
from __future__ import annotations

import csv
import os

import click
import numpy as np

from .quantities import BY_NAME, NUMERIC

KINDS = ("triaxial", "compaction", "columns")
_SOURCES = ("cycle", "print")
# without these a file is no history: the rows are chosen by source and ordered by cycle
REQUIRED = ("source", "cycle")


class PlotError(Exception):
    """A history that cannot be plotted, or a bad request; the message is for the user."""


def default_label(path) -> str:
    name = os.path.basename(os.fspath(path))
    for suffix in (".history.csv", ".csv"):
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return name


def read_header(path) -> list[str]:
    """The column names of a history file (PlotError for a file that cannot be read)."""
    with _open(path) as fh:
        try:
            header = next(csv.reader(fh), None)
        except csv.Error as e:
            raise PlotError(f"{path}: not a TRUBAL history file ({e})") from None
    return [h.strip() for h in header or ()]


def _open(path):
    try:
        return open(path, newline="", encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise PlotError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise PlotError(f"{path}: is a folder, not a history file") from None
    except OSError as e:
        raise PlotError(f"{path}: cannot read it: {e.strerror}") from None


def load_history(path, columns=()) -> dict:
    """The plotted rows of a history file as columns of floats (see the module notes): every
    column of the registry (trubal.quantities) the file has, and those of ``columns`` it has
    (a column written by a newer trubal, asked for by name).  A column the file lacks (it was
    written before the column existed) is simply absent from the result."""
    path = os.fspath(path)
    with _open(path) as fh:
        reader = csv.reader(fh)
        try:
            header = next(reader, None)
        except csv.Error as e:
            raise PlotError(f"{path}: not a TRUBAL history file ({e})") from None
        if not header:
            raise PlotError(f"{path}: empty file, not a TRUBAL history file")
        header = [h.strip() for h in header]
        missing = [c for c in REQUIRED if c not in header]
        if missing:
            raise PlotError(f"{path}: not a TRUBAL history file (columns missing: "
                            f"{', '.join(missing)}); give the <deck>.history.csv that "
                            f"'trubal run' writes")
        numeric = [c for c in NUMERIC if c in header]
        numeric += [c for c in columns if c in header and c not in numeric and c != "source"]
        where = {c: header.index(c) for c in ("source", *numeric)}
        values, order = [], []
        try:
            for row in reader:
                if not row:
                    continue
                line = reader.line_num
                if len(row) < len(header):
                    raise PlotError(f"{path}:{line}: the row has {len(row)} fields, the header "
                                    f"{len(header)} (was the run cut off?)")
                if row[where["source"]].strip() not in _SOURCES:
                    continue
                try:
                    values.append([float(row[where[c]]) for c in numeric])
                except ValueError:
                    bad = next(c for c in numeric if not _is_float(row[where[c]]))
                    raise PlotError(f"{path}:{line}: column {bad} holds "
                                    f"{row[where[bad]]!r}, not a number") from None
                order.append(len(order))
        except csv.Error as e:
            raise PlotError(f"{path}:{reader.line_num}: not a CSV row ({e})") from None
    if not values:
        raise PlotError(f"{path}: the history has no cycle or print rows to plot")
    a = np.array(values, dtype=np.float64)
    cycle = a[:, numeric.index("cycle")]
    # stable sort by cycle, then keep the last row of each cycle
    idx = np.argsort(cycle, kind="stable")
    cycle_sorted = cycle[idx]
    keep = np.ones(idx.shape[0], bool)
    keep[:-1] = cycle_sorted[1:] != cycle_sorted[:-1]
    a = a[idx[keep]]
    return {c: a[:, k] for k, c in enumerate(numeric)}


def _is_float(text) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


# the figures' quantities, compression positive (strains in %): the history columns each is
# computed from, and how
_STRAINS = ("e11", "e22", "e33")
_STRESSES = ("s11", "s22", "s33")


def _eps_q(h):
    eps_1 = -h["e33"]
    eps_3 = -0.5 * (h["e11"] + h["e22"])
    return 100.0 * 2.0 / 3.0 * (eps_1 - eps_3)


FIGURE_QUANTITIES = {
    "eps_q": (_STRAINS, _eps_q),
    "eps_v": (("volumetric_strain",), lambda h: -100.0 * h["volumetric_strain"]),
    "q": (_STRESSES, lambda h: -(h["s33"] - 0.5 * (h["s11"] + h["s22"]))),
    "p": (_STRESSES, lambda h: -(h["s11"] + h["s22"] + h["s33"]) / 3.0),
    "coordination": (("coordination",), lambda h: h["coordination"]),
    "constraint_ratio": (("constraint_ratio",), lambda h: h["constraint_ratio"]),
}


def triaxial_quantities(h: dict) -> dict:
    """The plotted quantities, compression positive (strains in %): those whose columns the
    history has."""
    return {name: f(h) for name, (needs, f) in FIGURE_QUANTITIES.items()
            if all(c in h for c in needs)}


def _needs(name) -> tuple:
    return FIGURE_QUANTITIES[name][0]


def _new_figure(size):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _style(ax):
    ax.grid(True, alpha=0.3)
    ax.ticklabel_format(axis="both", style="sci", scilimits=(-3, 4), useMathText=True)


class _Absent:
    """The curves a history could not give because it lacks their columns, for the notes."""

    def __init__(self, paths):
        self.paths = paths
        self.columns = [{} for _ in paths]     # per history: column -> the panels without it

    def has(self, k, h, names, panel) -> bool:
        """Whether history k has the columns of the figure quantities or columns ``names``;
        if not, the columns it lacks are noted for ``panel``."""
        lacking = [c for n in names for c in (_needs(n) if n in FIGURE_QUANTITIES else (n,))
                   if c not in h]
        for c in dict.fromkeys(lacking):
            panels = self.columns[k].setdefault(c, [])
            if panel not in panels:
                panels.append(panel)
        return not lacking

    def notes(self) -> list[str]:
        out = []
        for path, lacking in zip(self.paths, self.columns):
            if not lacking:
                continue
            names = list(lacking)
            panels = list(dict.fromkeys(p for c in names for p in lacking[c]))
            many, it = len(names) > 1, "them" if len(names) > 1 else "it"
            out.append(f"note: {path} has no column{'s' if many else ''} {', '.join(names)} "
                       f"(written by a trubal without {it}?): panel"
                       f"{'s' if len(panels) > 1 else ''} {', '.join(panels)} drawn without "
                       f"{it}")
        return out


def _empty_note(ax, absent, panel):
    """A panel no history could draw says which columns it lacked."""
    if any(ln.get_label() and not ln.get_label().startswith("_") for ln in ax.lines):
        return
    lacking = sorted({c for cols in absent.columns for c, panels in cols.items()
                      if panel in panels})
    ax.text(0.5, 0.5, "not in the history:\n" + ", ".join(lacking), transform=ax.transAxes,
            ha="center", va="center", fontsize=9, color="0.4")


def _legend(ax, **kw):
    if any(not ln.get_label().startswith("_") for ln in ax.lines) or kw.get("handles"):
        ax.legend(fontsize=8, loc="best", **kw)


def _plot_triaxial(fig, histories, labels, absent):
    from matplotlib.lines import Line2D
    ax_q = fig.add_subplot(2, 2, 1)
    ax_p = fig.add_subplot(2, 2, 2)           # (c) is against p: its own x axis
    ax_v = fig.add_subplot(2, 2, 3, sharex=ax_q)
    ax_c = fig.add_subplot(2, 2, 4, sharex=ax_q)
    axes = [ax_q, ax_p, ax_v, ax_c]
    colors = [f"C{k % 10}" for k in range(len(histories))]
    for k, (h, label, color) in enumerate(zip(histories, labels, colors)):
        t = triaxial_quantities(h)
        if absent.has(k, h, ("eps_q", "q"), "(a)"):
            ax_q.plot(t["eps_q"], t["q"], color=color, label=label)
            if t["q"].size:
                i = int(np.nanargmax(t["q"]))
                ax_q.scatter([t["eps_q"][i]], [t["q"][i]], color=color, s=18, zorder=3)
                ax_q.annotate(f"peak q = {t['q'][i]:.5g} at {t['eps_q'][i]:.2f}%",
                              (t["eps_q"][i], t["q"][i]), textcoords="offset points",
                              xytext=(0, 7), ha="center", fontsize=7, color=color)
        if absent.has(k, h, ("eps_q", "eps_v"), "(b)"):
            ax_v.plot(t["eps_q"], t["eps_v"], color=color, label=label)
        if absent.has(k, h, ("p", "q"), "(c)"):
            ax_p.plot(t["p"], t["q"], color=color, label=label)
        if absent.has(k, h, ("eps_q", "coordination"), "(d)"):
            ax_c.plot(t["eps_q"], t["coordination"], color=color,
                      label=f"{label}: coordination")
        if absent.has(k, h, ("eps_q", "constraint_ratio"), "(d)"):
            ax_c.plot(t["eps_q"], t["constraint_ratio"], color=color, linestyle="--",
                      label=f"{label}: constraint ratio")
    stress = BY_NAME["deviator"].unit
    strain = r"shear strain $\varepsilon_q = \frac{2}{3}(\varepsilon_1 - \varepsilon_3)$ (%)"
    ax_q.set_title("(a) deviator stress against shear strain", loc="left", fontsize=10)
    ax_q.set_ylabel("deviator $q = -(s_{33} - (s_{11}+s_{22})/2)$\n"
                    f"({stress} units, compression positive)")
    ax_q.set_xlabel(strain)
    ax_v.set_title("(b) volumetric strain against shear strain", loc="left", fontsize=10)
    ax_v.set_ylabel(r"volumetric strain $\varepsilon_v = -\Delta V/V_0$ (%)" "\n"
                    "contraction positive, dilation negative")
    ax_v.set_xlabel(strain)
    ax_v.axhline(0.0, color="0.5", linewidth=0.8)
    ax_p.set_title("(c) stress path: deviator against mean stress", loc="left", fontsize=10)
    ax_p.set_xlabel("mean stress $p = -(s_{11}+s_{22}+s_{33})/3$ (compression positive)")
    ax_p.set_ylabel("deviator $q$ (compression positive)")
    ax_c.set_title("(d) coordination number and constraint ratio", loc="left", fontsize=10)
    ax_c.set_xlabel(strain)
    ax_c.set_ylabel(f"{BY_NAME['coordination'].words} number $r$, "
                    f"{BY_NAME['constraint_ratio'].words} $R$")
    for ax in (ax_q, ax_v, ax_p, ax_c):
        _style(ax)
    for ax in (ax_q, ax_v, ax_c):
        ax.set_xlim(left=min(0.0, ax.get_xlim()[0]))
    lo, hi = ax_q.get_ylim()
    ax_q.set_ylim(lo, hi + 0.08 * (hi - lo))     # room for the peak notes
    _legend(ax_q)
    keys = [Line2D([], [], color="0.2", label="coordination number $2C/N$"),
            Line2D([], [], color="0.2", linestyle="--",
                   label="constraint ratio $R = \\frac{r}{3}(2 - S)$")]
    ax_c.legend(handles=keys, fontsize=8, loc="best")
    for ax, panel in zip((ax_q, ax_p, ax_v, ax_c), ("(a)", "(c)", "(b)", "(d)")):
        _empty_note(ax, absent, panel)
    eps_note = (r"$\varepsilon_1 = -e_{33}$ (axial), $\varepsilon_3 = -(e_{11}+e_{22})/2$ "
                "(lateral); strains against the cell when the deck began")
    fig.suptitle("Triaxial test\n" + eps_note, fontsize=10)
    return axes


# the compaction figure: its panels, the column each draws against the cycle (the mean stress
# compression positive), and what the axis says beside the column's words
_COMPACTION = (
    ("(a) mean stress", "mean_stress", -1.0,
     "$p = -(s_{11}+s_{22}+s_{33})/3$\n({unit} units, compression positive)"),
    ("(b) porosity", "porosity", 1.0, "{words} $n$ (overlaps ignored)"),
    ("(c) coordination number", "coordination", 1.0, "{words}: contacts per sphere $2C/N$"),
    ("(d) unbalanced force", "unbalanced_force", 1.0,
     "{words}:\nmean resultant / mean contact force"),
)


def _plot_compaction(fig, histories, labels, absent):
    axes = fig.subplots(2, 2, sharex=True)
    flat = [axes[0][0], axes[0][1], axes[1][0], axes[1][1]]
    colors = [f"C{k % 10}" for k in range(len(histories))]
    for k, (h, label, color) in enumerate(zip(histories, labels, colors)):
        for ax, (title, column, sign, _axis) in zip(flat, _COMPACTION):
            if not absent.has(k, h, (column,), title[:3]):
                continue
            y = sign * h[column]
            if column == "unbalanced_force":
                y = np.where(y > 0.0, y, np.nan)
            ax.plot(h["cycle"], y, color=color, label=label)
    for ax, (title, column, _sign, axis) in zip(flat, _COMPACTION):
        q = BY_NAME[column]
        ax.set_title(title, loc="left", fontsize=10)
        ax.set_ylabel(axis.replace("{words}", q.words).replace("{unit}", q.unit))
        _empty_note(ax, absent, title[:3])
    ax_u = flat[3]
    if any("unbalanced_force" in h and np.any(h["unbalanced_force"] > 0.0) for h in histories):
        ax_u.set_yscale("log")
    for ax in flat:
        ax.grid(True, alpha=0.3)
        if ax is not ax_u:
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useMathText=True)
    for ax in flat[2:]:
        ax.set_xlabel(BY_NAME["cycle"].words)
    _legend(flat[0])
    fig.suptitle("Compaction", fontsize=10)
    return axes


def _plot_columns(fig, histories, labels, columns):
    """One panel per column against the cycle, the values as the history holds them."""
    rows = len(columns) if len(columns) <= 3 else (len(columns) + 1) // 2
    cols = 1 if len(columns) <= 3 else 2
    axes = [fig.add_subplot(rows, cols, k + 1) for k in range(len(columns))]
    colors = [f"C{k % 10}" for k in range(len(histories))]
    for ax, column in zip(axes, columns):
        for h, label, color in zip(histories, labels, colors):
            ax.plot(h["cycle"], h[column], color=color, label=label)
        q = BY_NAME.get(column)
        title = column if q is None or q.words == column else f"{column}: {q.words}"
        ax.set_title(title, loc="left", fontsize=10)
        ax.set_ylabel(column if q is None else q.axis_label())
        ax.set_xlabel(BY_NAME["cycle"].words)
        _style(ax)
    _legend(axes[0])
    fig.suptitle("History columns against the cycle (as written: tension positive)",
                 fontsize=10)
    return axes


def _check_columns(columns, paths):
    """A column asked for by name must be a history column (of this trubal, or of the
    files given)."""
    known = None
    for c in columns:
        if c == "source":
            raise PlotError("--column source: the source column is text ('cycle' or 'print'), "
                            "not a number to plot")
        if c in BY_NAME:
            continue
        if known is None:
            known = {h for p in paths for h in read_header(p)}
        if c not in known:
            raise PlotError(f"--column {c}: no such history column; the columns are listed "
                            f"in docs/history.md (e.g. porosity, coordination_loaded)")


def plot_histories(paths, out=None, labels=None, kind=None, columns=None, notes=None):
    """Draw the histories in ``paths`` (one or more history CSV files) overlaid and save the
    figure to ``out`` (the format from its extension: .png, .svg, .pdf ...; None: not saved).
    ``kind`` is a layout of KINDS (default: "columns" when ``columns`` names history columns
    to draw against the cycle, else "triaxial").  A history that lacks a column a layout draws
    (one written before the column existed) is drawn without it, and a note saying so is
    appended to ``notes`` (a list); a column named in ``columns`` that a history lacks is a
    PlotError.  Returns the matplotlib Figure.  Raises PlotError for a file that cannot be
    plotted or a bad request."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = [os.fspath(p) for p in paths]
    columns = list(dict.fromkeys(columns or ()))
    if not paths:
        raise PlotError("give at least one history file")
    if kind is None:
        kind = "columns" if columns else "triaxial"
    if kind not in KINDS:
        raise PlotError(f"unknown kind {kind!r}: use one of {', '.join(KINDS)}")
    if kind == "columns" and not columns:
        raise PlotError("the columns figure needs the columns to draw: give --column NAME "
                        "(once per column)")
    if kind != "columns" and columns:
        raise PlotError(f"--column draws its own figure, the columns against the cycle; "
                        f"leave out --kind {kind}")
    if labels is None or len(labels) == 0:
        labels = [default_label(p) for p in paths]
    labels = list(labels)
    if len(labels) != len(paths):
        raise PlotError(f"{len(labels)} label(s) for {len(paths)} history file(s): give one "
                        f"--label per file, or none")
    if out is not None:
        out = os.fspath(out)
        ext = os.path.splitext(out)[1].lower().lstrip(".")
        fig_probe = _new_figure((1, 1))
        supported = fig_probe.canvas.get_supported_filetypes()
        if ext not in supported:
            raise PlotError(f"{out}: cannot tell the format from the extension "
                            f"{('.' + ext) if ext else '(none)'}; use .png, .svg or .pdf")
        folder = os.path.dirname(out)
        if folder and not os.path.isdir(folder):
            raise PlotError(f"{out}: the folder {folder} does not exist")
    _check_columns(columns, paths)
    histories = [load_history(p, columns) for p in paths]
    absent = _Absent(paths)
    if kind == "triaxial":
        fig = _new_figure((11.5, 8.5))
        _plot_triaxial(fig, histories, labels, absent)
    elif kind == "compaction":
        fig = _new_figure((11, 7.5))
        _plot_compaction(fig, histories, labels, absent)
    else:
        for path, h in zip(paths, histories):
            lacking = [c for c in columns if c not in h]
            if lacking:
                raise PlotError(f"{path}: the history has no column {', '.join(lacking)} "
                                f"(it was written by a trubal without it); leave out "
                                f"--column {lacking[0]}, or give a history that has it")
        fig = _new_figure((11, 3.0 * ((len(columns) + 1) // 2 if len(columns) > 3
                                      else len(columns)) + 1.0))
        _plot_columns(fig, histories, labels, columns)
    if notes is not None:
        notes.extend(absent.notes())
    if out is not None:
        try:
            fig.savefig(out, dpi=120)
        except OSError as e:
            raise PlotError(f"{out}: cannot write it: {e.strerror or e}") from None
    return fig


@click.command("plot")
@click.argument("histories", nargs=-1, required=True,
                type=click.Path(exists=True, dir_okay=False, readable=True))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="The figure to write: FILE.png, FILE.svg or FILE.pdf.")
@click.option("--label", "labels", multiple=True,
              help="A legend label, once per history file in order (default: the file name).")
@click.option("--kind", type=click.Choice(KINDS), default=None,
              help="triaxial (the default): q and volume change against shear strain, stress "
                   "path, coordination; compaction: p, porosity, coordination, unbalanced "
                   "force against cycle; columns: the --column ones against cycle.")
@click.option("--column", "columns", multiple=True, metavar="NAME",
              help="Draw this history column against the cycle (repeatable; the columns are "
                   "listed in docs/history.md). A history without it is an error.")
def plot_command(histories, output, labels, kind, columns):
    """Plot one or more history files (<deck>.history.csv) overlaid, in soil mechanics'
    sign convention (compression positive).  A history written before a column existed is
    drawn without it, with a note naming the column."""
    notes = []
    try:
        plot_histories(histories, output, labels=list(labels) or None, kind=kind,
                       columns=list(columns), notes=notes)
    except PlotError as e:
        raise click.ClickException(str(e)) from None
    for note in notes:
        click.echo(note, err=True)
    click.echo(f"wrote {output}")
