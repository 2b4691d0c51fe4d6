"""TRUBAL's contact law (thesis C.1): linear normal and shear springs, Coulomb friction.

Normal force  Fn = kn * overlap  (the total form; TRUBAL's incremental form gives the same
for linear springs except for the overlap already present at the step a contact forms).
Shear force   carried from step to step (the force on j), turned into the current contact
plane, incremented by -ks * (tangential relative displacement of the contact point) and
capped at mu * Fn.
"""
import numba as nb
import numpy as np

from ..lanes import any_, sel, sqrt
from .base import HistoryField, Law, PairTable


@nb.njit(cache=True, inline="always")
def spring_normal_force(kn, overlap):
    return kn * overlap


@nb.njit(cache=True, error_model="numpy", inline="always")
def coulomb_shear(sx, sy, sz, ks, tx, ty, tz, dt, mu, fn):
    """The carried shear force (already turned into the contact plane) after this step's
    tangential displacement t dt, capped at mu Fn: (sx, sy, sz, slid)."""
    sx -= ks * tx * dt
    sy -= ks * ty * dt
    sz -= ks * tz * dt
    limit = mu * fn
    s2 = sx * sx + sy * sy + sz * sz
    slid = s2 > limit * limit
    if any_(slid):
        f = sel(s2 > 0.0, limit / sqrt(s2), 0.0)
        sx = sel(slid, sx * f, sx)
        sy = sel(slid, sy * f, sy)
        sz = sel(slid, sz * f, sz)
    return sx, sy, sz, slid


LAW = Law(
    name="linear",
    description="linear normal and shear springs with Coulomb friction",
    tables=(PairTable("normal_stiffness", "normal spring stiffness kn, force / length"),
            PairTable("shear_stiffness", "shear spring stiffness ks, force / length"),
            PairTable("friction", "Coulomb friction coefficient mu")),
    history=(HistoryField("shear_force", 3, -1.0),
             HistoryField("normal_force", 1, 1.0),
             HistoryField("sliding", 1, 1.0, np.uint8)),
    time_step_stiffness=lambda t: t["normal_stiffness"] + t["shear_stiffness"],
)
