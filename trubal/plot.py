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
coordination number and unbalanced force against the cycle.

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

from .history import COLUMNS

KINDS = ("triaxial", "compaction")
_SOURCES = ("cycle", "print")
_NUMERIC = [c for c in COLUMNS if c != "source"]
# the columns the figures draw: a history written before a later column was added (or after
# one the figures do not use was dropped) still plots
PLOTTED = ("cycle", "s11", "s22", "s33", "mean_stress", "e11", "e22", "e33",
           "volumetric_strain", "porosity", "coordination", "constraint_ratio",
           "unbalanced_force")


class PlotError(Exception):
    """A history that cannot be plotted, or a bad request; the message is for the user."""


def default_label(path) -> str:
    name = os.path.basename(os.fspath(path))
    for suffix in (".history.csv", ".csv"):
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return name


def load_history(path) -> dict:
    """The plotted rows of a history file as columns of floats (see the module notes)."""
    path = os.fspath(path)
    try:
        fh = open(path, newline="", encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise PlotError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise PlotError(f"{path}: is a folder, not a history file") from None
    except OSError as e:
        raise PlotError(f"{path}: cannot read it: {e.strerror}") from None
    with fh:
        reader = csv.reader(fh)
        try:
            header = next(reader, None)
        except csv.Error as e:
            raise PlotError(f"{path}: not a TRUBAL history file ({e})") from None
        if not header:
            raise PlotError(f"{path}: empty file, not a TRUBAL history file")
        header = [h.strip() for h in header]
        missing = [c for c in ("source", *PLOTTED) if c not in header]
        if missing:
            shown = ", ".join(missing[:6]) + (" ..." if len(missing) > 6 else "")
            raise PlotError(f"{path}: not a TRUBAL history file (columns missing: {shown}); "
                            f"give the <deck>.history.csv that 'trubal run' writes")
        numeric = [c for c in _NUMERIC if c in header]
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


def triaxial_quantities(h: dict) -> dict:
    """The plotted quantities, compression positive (strains in %)."""
    eps_1 = -h["e33"]
    eps_3 = -0.5 * (h["e11"] + h["e22"])
    return {
        "eps_q": 100.0 * 2.0 / 3.0 * (eps_1 - eps_3),
        "eps_v": -100.0 * h["volumetric_strain"],
        "q": -(h["s33"] - 0.5 * (h["s11"] + h["s22"])),
        "p": -(h["s11"] + h["s22"] + h["s33"]) / 3.0,
        "coordination": h["coordination"],
        "constraint_ratio": h["constraint_ratio"],
    }


def _new_figure(size):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _style(ax):
    ax.grid(True, alpha=0.3)
    ax.ticklabel_format(axis="both", style="sci", scilimits=(-3, 4), useMathText=True)


def _plot_triaxial(fig, histories, labels):
    from matplotlib.lines import Line2D
    ax_q = fig.add_subplot(2, 2, 1)
    ax_p = fig.add_subplot(2, 2, 2)           # (c) is against p: its own x axis
    ax_v = fig.add_subplot(2, 2, 3, sharex=ax_q)
    ax_c = fig.add_subplot(2, 2, 4, sharex=ax_q)
    axes = [ax_q, ax_p, ax_v, ax_c]
    colors = [f"C{k % 10}" for k in range(len(histories))]
    for h, label, color in zip(histories, labels, colors):
        t = triaxial_quantities(h)
        ax_q.plot(t["eps_q"], t["q"], color=color, label=label)
        if t["q"].size:
            k = int(np.nanargmax(t["q"]))
            ax_q.scatter([t["eps_q"][k]], [t["q"][k]], color=color, s=18, zorder=3)
            ax_q.annotate(f"peak q = {t['q'][k]:.5g} at {t['eps_q'][k]:.2f}%",
                          (t["eps_q"][k], t["q"][k]), textcoords="offset points",
                          xytext=(0, 7), ha="center", fontsize=7, color=color)
        ax_v.plot(t["eps_q"], t["eps_v"], color=color, label=label)
        ax_p.plot(t["p"], t["q"], color=color, label=label)
        ax_c.plot(t["eps_q"], t["coordination"], color=color, label=f"{label}: coordination")
        ax_c.plot(t["eps_q"], t["constraint_ratio"], color=color, linestyle="--",
                  label=f"{label}: constraint ratio")
    strain = r"shear strain $\varepsilon_q = \frac{2}{3}(\varepsilon_1 - \varepsilon_3)$ (%)"
    ax_q.set_title("(a) deviator stress against shear strain", loc="left", fontsize=10)
    ax_q.set_ylabel("deviator $q = -(s_{33} - (s_{11}+s_{22})/2)$\n"
                    "(stress units, compression positive)")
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
    ax_c.set_ylabel("coordination number $r$, constraint ratio $R$")
    for ax in (ax_q, ax_v, ax_p, ax_c):
        _style(ax)
    for ax in (ax_q, ax_v, ax_c):
        ax.set_xlim(left=min(0.0, ax.get_xlim()[0]))
    lo, hi = ax_q.get_ylim()
    ax_q.set_ylim(lo, hi + 0.08 * (hi - lo))     # room for the peak notes
    ax_q.legend(fontsize=8, loc="best")
    keys = [Line2D([], [], color="0.2", label="coordination number $2C/N$"),
            Line2D([], [], color="0.2", linestyle="--",
                   label="constraint ratio $R = \\frac{r}{3}(2 - S)$")]
    ax_c.legend(handles=keys, fontsize=8, loc="best")
    eps_note = (r"$\varepsilon_1 = -e_{33}$ (axial), $\varepsilon_3 = -(e_{11}+e_{22})/2$ "
                "(lateral); strains against the cell when the deck began")
    fig.suptitle("Triaxial test\n" + eps_note, fontsize=10)
    return axes


def _plot_compaction(fig, histories, labels):
    axes = fig.subplots(2, 2, sharex=True)
    (ax_p, ax_n), (ax_c, ax_u) = axes
    colors = [f"C{k % 10}" for k in range(len(histories))]
    for h, label, color in zip(histories, labels, colors):
        cyc = h["cycle"]
        ax_p.plot(cyc, -h["mean_stress"], color=color, label=label)
        ax_n.plot(cyc, h["porosity"], color=color, label=label)
        ax_c.plot(cyc, h["coordination"], color=color, label=label)
        unb = np.where(h["unbalanced_force"] > 0.0, h["unbalanced_force"], np.nan)
        ax_u.plot(cyc, unb, color=color, label=label)
    ax_p.set_title("(a) mean stress", loc="left", fontsize=10)
    ax_p.set_ylabel("$p = -(s_{11}+s_{22}+s_{33})/3$\n(stress units, compression positive)")
    ax_n.set_title("(b) porosity", loc="left", fontsize=10)
    ax_n.set_ylabel("porosity $n$ (overlaps ignored)")
    ax_c.set_title("(c) coordination number", loc="left", fontsize=10)
    ax_c.set_ylabel("contacts per sphere $2C/N$")
    ax_u.set_title("(d) unbalanced force", loc="left", fontsize=10)
    ax_u.set_ylabel("mean resultant / mean contact force")
    if any(np.any(h["unbalanced_force"] > 0.0) for h in histories):
        ax_u.set_yscale("log")
    for ax in (ax_p, ax_n, ax_c, ax_u):
        ax.grid(True, alpha=0.3)
        if ax is not ax_u:
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useMathText=True)
    for ax in (ax_c, ax_u):
        ax.set_xlabel("cycle")
    ax_p.legend(fontsize=8, loc="best")
    fig.suptitle("Compaction", fontsize=10)
    return axes


def plot_histories(paths, out=None, labels=None, kind="triaxial"):
    """Draw the histories in ``paths`` (one or more history CSV files) overlaid and save the
    figure to ``out`` (the format from its extension: .png, .svg, .pdf ...; None: not saved).
    Returns the matplotlib Figure.  Raises PlotError for a file that cannot be plotted or a
    bad request."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = [os.fspath(p) for p in paths]
    if not paths:
        raise PlotError("give at least one history file")
    if kind not in KINDS:
        raise PlotError(f"unknown kind {kind!r}: use one of {', '.join(KINDS)}")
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
    histories = [load_history(p) for p in paths]
    if kind == "triaxial":
        fig = _new_figure((11.5, 8.5))
        _plot_triaxial(fig, histories, labels)
    else:
        fig = _new_figure((11, 7.5))
        _plot_compaction(fig, histories, labels)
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
@click.option("--kind", type=click.Choice(KINDS), default="triaxial", show_default=True,
              help="triaxial: q and volume change against shear strain, stress path, "
                   "coordination; compaction: p, porosity, coordination, unbalanced force "
                   "against cycle.")
def plot_command(histories, output, labels, kind):
    """Plot one or more history files (<deck>.history.csv) overlaid, in soil mechanics'
    sign convention (compression positive)."""
    try:
        plot_histories(histories, output, labels=list(labels) or None, kind=kind)
    except PlotError as e:
        raise click.ClickException(str(e)) from None
    click.echo(f"wrote {output}")
