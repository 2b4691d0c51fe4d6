"""The Hertz-Mindlin contact law of the HERTZ command (no partial slip), with Coulomb friction.

For a pair whose properties are G (shear modulus) and nu (Poisson's ratio) of one size type,
with R* = Ri Rj / (Ri + Rj) and E* = G / (1 - nu) (two spheres of the same solid):
    normal force   Fn = 4/3 E* sqrt(R*) overlap^(3/2)          (total form, as the linear law)
    contact radius a  = (3 Fn R* / (4 E*))^(1/3)  = sqrt(R* overlap)
    shear stiffness   ks = 4 G a / (2 - nu)  = 8 G* a with G* = G / (2 (2 - nu))
The contact pass (contact.py, through laws.pair_law) does the rest as for the linear law: the shear force is carried,
turned and incremented by -ks v_t dt, with
ks taken from the current normal force (Mindlin's tangent stiffness at zero tangential
load: no partial slip, no micro-slip softening), and capped at mu Fn.

Which properties a pair uses: those of the size type of the pair's first sphere (the one with
the lower number); when that type has no HERTZ properties, those of the second sphere's type;
when neither has, the pair keeps the linear springs of Normal and SHear.

Stiffness-proportional dashpots, when on, use the tangent stiffnesses dFn/d(overlap) =
3/2 Fn / overlap and ks.
"""
import numba as nb
import numpy as np

from .base import Law


@nb.njit(cache=True, inline="always")
def hertz_stiffness(g, nu, ri, rj, overlap, kn_linear, ks_linear):
    """(normal stiffness for the dashpot, shear stiffness, normal force) of a pair at this
    overlap, for the shear modulus g and Poisson's ratio nu its solids have (see the module
    text for which); g <= 0 (no HERTZ values) keeps the linear springs.  Scalars only: numba
    counts references to every array an inlined function takes, at every contact."""
    if g <= 0.0:
        return kn_linear, ks_linear, kn_linear * overlap
    rstar = ri * rj / (ri + rj)
    estar = g / (1.0 - nu)
    fn = 4.0 / 3.0 * estar * np.sqrt(rstar) * overlap * np.sqrt(overlap)
    a = np.sqrt(rstar * overlap)
    return 1.5 * fn / overlap, 4.0 * g * a / (2.0 - nu), fn


def hertz_tangent_stiffness(gmod, poiss, rstar, fn):
    """(normal, shear) tangent stiffnesses of the Hertz-Mindlin law at normal force fn."""
    estar = gmod / (1.0 - poiss)
    k = 4.0 / 3.0 * estar * np.sqrt(rstar)
    overlap = (fn / k) ** (2.0 / 3.0)
    a = np.sqrt(rstar * overlap)
    return 1.5 * k * np.sqrt(overlap), 4.0 * gmod * a / (2.0 - poiss)


LAW = Law(
    name="hertz",
    description="Hertz-Mindlin normal and shear stiffness (per size type), Coulomb friction",
)
