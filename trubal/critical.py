"""Critical-state analysis of a large-strain sweep: `trubal critical SUMMARY.csv -o FIG.png`.

Only runs that settled (see trubal.sweep: over the last 5% of axial strain the deviator varies
by less than 5% of its mean and the volumetric strain by less than 0.25%) count.  For each
settled run the residual deviator q and mean stress p (means over the last 10% of axial
strain, compression positive) and the void ratio at the end give one point of residual shear
strength against critical void ratio; one curve per viscosity.  The critical-state friction
angle comes from M = q/p: sin(phi) = 3M / (6 + M).
"""
from __future__ import annotations

import csv

import numpy as np


def load(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def analyse(rows, group="VIS"):
    done = [r for r in rows if r.get("status") == "done"]
    settled = [r for r in done if r.get("settled") == "True"]
    out = {"runs": len(rows), "finished": len(done), "settled": len(settled), "groups": {}}
    for r in settled:
        out["groups"].setdefault(r.get(group, ""), []).append(r)
    if settled:
        q = np.array([float(r["residual_deviator"]) for r in settled])
        p = np.array([float(r["residual_mean_stress"]) for r in settled])
        m = q / p
        phi = np.degrees(np.arcsin(3 * m / (6 + m)))
        out["friction_angle_deg"] = (float(phi.mean()), float(phi.std(ddof=1)) if phi.size > 1
                                     else 0.0)
        z = np.array([float(r["coordination_end"]) for r in settled])
        out["coordination"] = (float(z.mean()), float(z.std(ddof=1)) if z.size > 1 else 0.0)
    return out


def plot(rows, out_path, group="VIS"):
    from matplotlib.figure import Figure
    res = analyse(rows, group)
    fig = Figure(figsize=(6.5, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    for key in sorted(res["groups"], key=lambda k: float(k) if k else 0.0):
        rs = sorted(res["groups"][key], key=lambda r: float(r["void_ratio_end"]))
        e = [float(r["void_ratio_end"]) for r in rs]
        q = [float(r["residual_deviator"]) for r in rs]
        ax.plot(e, q, "o-", label=f"{group} = {key}")
    ax.set_xlabel("critical void ratio e (at the end of shearing)")
    ax.set_ylabel("residual deviator q (compression positive)")
    ax.set_title(f"{res['settled']} of {res['runs']} runs settled")
    if res["groups"]:
        ax.legend()
    fig.tight_layout()
    fig.savefig(out_path)
    return res


def _command():
    import click

    @click.command("critical")
    @click.argument("summary", type=click.Path(exists=True, dir_okay=False))
    @click.option("-o", "--output", default="critical-state.png", show_default=True)
    @click.option("--group", default="VIS", show_default=True,
                  help="Parameter that makes one curve each.")
    def critical_command(summary, output, group):
        """Residual shear strength against critical void ratio from a sweep's summary.csv."""
        rows = load(summary)
        if not rows or "settled" not in rows[0]:
            raise click.ClickException(f"{summary} is not a sweep summary (no 'settled' column)")
        res = plot(rows, output, group)
        click.echo(f"{res['settled']} of {res['runs']} runs settled ({res['finished']} finished)")
        if res["settled"]:
            a, s = res["friction_angle_deg"]
            z, zs = res["coordination"]
            click.echo(f"critical-state friction angle {a:.1f} +- {s:.1f} degrees; "
                       f"coordination {z:.2f} +- {zs:.2f}")
        else:
            click.echo("no run settled: shear further (more cycles) before reading a critical "
                       "state; nothing was fitted")
        click.echo(f"figure: {output}")

    return critical_command


critical_command = _command()
