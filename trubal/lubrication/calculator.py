"""``trubal lub``: evaluate the lubrication force of one pair from the shell.

The lead registers :data:`lub_command` as the ``lub`` sub-command.
"""

import json
import math

import click

from .constants import (METHOD_NAMES, ST_BAD_INPUT, ST_CAP, ST_INACTIVE,
                        ST_OUT_OF_TABLE)


def _status_words(st):
    words = []
    if st & ST_INACTIVE:
        words.append("inactive (gap above HMAX)")
    if st & ST_CAP:
        words.append("iteration cap hit")
    if st & ST_OUT_OF_TABLE:
        words.append("outside the database table (clamped)")
    if st & ST_BAD_INPUT:
        words.append("bad input")
    return ", ".join(words) or "ok"


def _finite(ctx, param, value):
    if value is not None and not math.isfinite(value):
        raise click.BadParameter("must be a finite number")
    return value


def _positive(ctx, param, value):
    _finite(ctx, param, value)
    if value <= 0.0:
        raise click.BadParameter("must be > 0")
    return value


@click.command("lub")
@click.option("--r1", type=float, default=10.0, show_default=True,
              callback=_positive, help="radius of sphere 1")
@click.option("--r2", type=float, default=10.0, show_default=True,
              callback=_positive, help="radius of sphere 2")
@click.option("--h0", type=float, default=0.5, show_default=True,
              callback=_finite, help="surface gap (negative: overlap)")
@click.option("--w", type=float, default=-1.0, show_default=True,
              callback=_finite,
              help="dh0/dt: relative normal velocity, negative approaching")
@click.option("--ux", type=float, default=0.0, callback=_finite,
              help="tangential velocity of centre 2 minus centre 1, x")
@click.option("--uy", type=float, default=0.0, callback=_finite,
              help="tangential velocity of centre 2 minus centre 1, y")
@click.option("--wx1", type=float, default=0.0, callback=_finite,
              help="angular velocity of sphere 1 about x")
@click.option("--wy1", type=float, default=0.0, callback=_finite,
              help="angular velocity of sphere 1 about y")
@click.option("--wx2", type=float, default=0.0, callback=_finite,
              help="angular velocity of sphere 2 about x")
@click.option("--wy2", type=float, default=0.0, callback=_finite,
              help="angular velocity of sphere 2 about y")
@click.option("--eta", type=float, default=1.0, show_default=True,
              callback=_positive, help="viscosity")
@click.option("--method", type=click.Choice(list(METHOD_NAMES)),
              default="direct", show_default=True)
@click.option("--grid", type=click.IntRange(2, 1000), default=20,
              show_default=True, help="n for the n x n grid")
@click.option("--hmin", type=float, default=0.1, show_default=True,
              callback=_positive, help="film of the flattened contact")
@click.option("--hmax", type=float, default=1.0, show_default=True,
              callback=_positive, help="upper end of the active range")
@click.option("--radius-scaling", type=click.Choice(["exact", "thesis"]),
              default="exact", show_default=True,
              help="database radius scaling")
@click.option("--json", "as_json", is_flag=True,
              help="print one JSON object")
@click.option("--pressure-csv", type=click.Path(dir_okay=False, writable=True),
              help="write the nodal pressure field (x, y, p) as CSV")
@click.option("--pressure-png", type=click.Path(dir_okay=False, writable=True),
              help="write a picture of the pressure field")
def lub_command(r1, r2, h0, w, ux, uy, wx1, wy1, wx2, wy2, eta, method, grid,
                hmin, hmax, radius_scaling, as_json, pressure_csv,
                pressure_png):
    """Lubrication force on sphere 2 for one pair (local frame: z from the
    centre of sphere 1 to the centre of sphere 2; fz > 0 pushes apart)."""
    from .constants import default_params
    from .reynolds import solve_pair

    if hmin >= hmax:
        raise click.UsageError("--hmin must be smaller than --hmax")
    if (pressure_csv or pressure_png) and method not in ("direct", "thesis"):
        raise click.UsageError("a pressure field exists only for the "
                               "direct and thesis methods")
    params = default_params(hmin=hmin, hmax=hmax,
                            db_scaling=0 if radius_scaling == "exact" else 1)
    sol = solve_pair(r1=r1, r2=r2, h0=h0, w=w, ux=ux, uy=uy, wx1=wx1,
                     wy1=wy1, wx2=wx2, wy2=wy2, eta=eta, method=method,
                     grid=grid, params=params)
    if sol.status & ST_BAD_INPUT:
        raise click.UsageError("the solver rejected this input "
                               "(e.g. h0 <= 0 needs HMIN > 0)")
    if pressure_csv and sol.pressure is not None:
        with open(pressure_csv, "w") as fh:
            fh.write("x,y,p\n")
            for i, y in enumerate(sol.x):
                for j, x in enumerate(sol.x):
                    fh.write(f"{x:.9g},{y:.9g},{sol.pressure[i, j]:.9g}\n")
    if pressure_png and sol.pressure is not None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5, 4))
        im = ax.pcolormesh(sol.x, sol.x, sol.pressure, shading="auto")
        fig.colorbar(im, ax=ax, label="p")
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_title(f"{method}, h0={h0:g}, fz={sol.fz:.4g}")
        fig.tight_layout()
        fig.savefig(pressure_png, dpi=100)
        plt.close(fig)
    if as_json:
        click.echo(json.dumps({
            "fz": sol.fz, "fx": sol.fx, "fy": sol.fy,
            "iterations": sol.iterations, "residual": sol.residual,
            "status": sol.status, "status_text": _status_words(sol.status),
            "method": method, "grid": grid, "r0": sol.r0,
        }))
        return
    click.echo(f"method {method}  grid {grid}x{grid}  disc r0 {sol.r0:.6g}")
    click.echo(f"fz {sol.fz: .6e}   (normal, > 0 repulsive)")
    click.echo(f"fx {sol.fx: .6e}   fy {sol.fy: .6e}   (thesis components)")
    click.echo(f"iterations {sol.iterations}  residual {sol.residual:.3e}  "
               f"status {_status_words(sol.status)}")
