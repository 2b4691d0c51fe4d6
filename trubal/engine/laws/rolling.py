"""Rolling resistance (the ROLling command): the elastic-plastic spring of Ai, Chen, Rotter &
Ooi (Powder Technology 206, 2011, their model C, without its viscous part).

A pair in contact carries a rolling moment M (the moment on j; -M acts on i).  Each step it
is turned into the current tangent plane (at its size) and incremented by the rolling spring
on the relative rolling rotation, the tangential part of (wj - wi) dt:
    M <- M - k_r (wj - wi)_t dt,      k_r = 2.25 kn mu_r^2 R*^2,    R* = Ri Rj / (Ri + Rj),
and capped at  |M| <= mu_r R* Fn  (full mobilisation: the spheres then roll at that moment).
kn is the pair's normal stiffness (Hertz: its tangent stiffness).  A spin common to both
spheres (a rotation of the whole assembly) changes nothing; the twist about the normal is not
resisted.  Without the viscous part, rolling oscillations die out by the scene's damping.
"""
import numba as nb
import numpy as np

from .base import HistoryField, Law, PairTable
from .kinematics import turn_into_plane

# the rolling spring as a translational one for the time step: m / k = I / k_r with
# I = 0.4 m r^2 and R* <= r (r the smaller radius): k <= 2.25 kn mu_r^2 / 0.4
TIME_STEP_FACTOR = 2.25 / 0.4


@nb.njit(cache=True, error_model="numpy", inline="always")
def rolling_moment(mx, my, mz, nx, ny, nz, wrx, wry, wrz, kn, mu_r, rstar, fn, dt):
    """The carried rolling moment on j after this step; (wrx, wry, wrz) = wj - wi."""
    mx, my, mz = turn_into_plane(mx, my, mz, nx, ny, nz)
    wn = wrx * nx + wry * ny + wrz * nz
    kr = 2.25 * kn * mu_r * mu_r * rstar * rstar
    mx -= kr * (wrx - wn * nx) * dt
    my -= kr * (wry - wn * ny) * dt
    mz -= kr * (wrz - wn * nz) * dt
    cap = mu_r * rstar * fn
    m2 = mx * mx + my * my + mz * mz
    if m2 > cap * cap:
        f = cap / np.sqrt(m2) if m2 > 0.0 else 0.0
        mx *= f
        my *= f
        mz *= f
    return mx, my, mz


def _summary(tables):
    mu_r = tables["rolling_friction"]
    if not np.any(mu_r > 0.0):
        return None
    return f"rolling resistance: mu_r up to {float(mu_r.max()):g}"


LAW = Law(
    name="rolling",
    description="rolling resistance: a rolling spring capped at mu_r R* Fn",
    tables=(PairTable("rolling_friction", "rolling friction coefficient mu_r", optional=True),),
    history=(HistoryField("rolling_moment", 3, -1.0, optional=True),),
    time_step_stiffness=lambda t: (TIME_STEP_FACTOR * t["rolling_friction"] ** 2
                                   * t["normal_stiffness"]),
    summary=_summary,
    active=lambda t: bool(np.any(t["rolling_friction"] > 0.0)),
)
