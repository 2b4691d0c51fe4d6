"""Stiffness-proportional contact dashpots (the DAmping command's stiffness part), in the ways
DEM codes have written them.  One scalar function, inlined into both contact passes.

Every variant gives, for a contact of stiffnesses kn, ks and relative velocity (vn along the
normal, t in the tangent plane), a force on j of  -(cn n + g)  beside the springs:

- IMPLICIT (trubal's default): cn = beta kn vn, g = beta ks t, each integrated semi-implicitly
  against the share of the two spheres' mass it acts on (see contact.py), so that a stiff
  dashpot can at most stop the relative motion.
- BALL (Cundall & Strack, 1979): the same dashpots, explicit, and no shear dashpot while the
  contact slides.
- NORMAL: the explicit normal dashpot alone.
- INCREMENT: beta times the rate of change of the spring force as the step computed it,
  -(dF_elastic / dt): for a linear spring that sticks, the explicit dashpot of BALL; for a
  sliding contact only what its capped force still changes; for Hertz the tangent stiffness.
"""
import numba as nb

from ..lanes import sel, zero_like
from .base import Law

IMPLICIT, BALL, NORMAL, INCREMENT = 0, 1, 2, 3
DEFAULT = NORMAL
VARIANTS = {"implicit": IMPLICIT, "ball": BALL, "normal": NORMAL, "increment": INCREMENT}
NAMES = {v: k for k, v in VARIANTS.items()}


@nb.njit(cache=True, inline="always")
def dashpot_force(mode, beta, kn, ks, vn, tx, ty, tz, share, sliding, dfn, dsx, dsy, dsz,
                  dt):
    """(cn, gx, gy, gz): the dashpot's normal size and tangential vector, both to be taken
    from the force on j.  ``share``: dt (Zi/mi + Zj/mj), used by IMPLICIT only; ``sliding``:
    whether the contact slid this step; (dfn, dsx, dsy, dsz): this step's increment of the
    normal and of the (capped) shear spring force, used by INCREMENT only."""
    if mode == IMPLICIT:
        cn = beta * kn
        cn = cn * vn / (1.0 + cn * share)
        cs = beta * ks
        cs = cs / (1.0 + 3.5 * cs * share)
        return cn, cs * tx, cs * ty, cs * tz
    if mode == INCREMENT:
        c = beta / dt
        return -c * dfn, -c * dsx, -c * dsy, -c * dsz
    cn = beta * kn * vn
    zero = zero_like(cn)
    if mode == NORMAL:
        return cn, zero, zero, zero
    cs = beta * ks
    return cn, sel(sliding, zero, cs * tx), sel(sliding, zero, cs * ty), sel(sliding, zero,
                                                                              cs * tz)


# The largest load an explicit dashpot may put on the lightest pair, per variant:
#   load = g beta k dt (1/m + 1/m),  g = 1 + r^2 m / I = 3.5 for a shear dashpot (it also turns
# both spheres), 1 for a normal one; k the stiffest spring of the types present.
# One contact alone is stable up to 2; a sphere in a dense packing shares its mass among
# several.  Measured on the thesis's packings (docs/physics.md, "Dashpot variants"): quiet
# up to the first load, pumping energy from the second on -- normal 0.62 / 0.93, ball 0.73 /
# 0.87, increment 0.55 / 0.73 -- so the limits sit below the first loud load.
EXPLICIT_DASHPOT_LIMITS = (float("inf"), 0.7, 0.7, 0.55)     # IMPLICIT, BALL, NORMAL, INCREMENT


def explicit_dashpot_load(mode, beta, kn, ks, dt, lightest_mass):
    """The load of mode's explicit dashpots on two spheres of the lightest mass (0 for
    IMPLICIT, which bounds itself)."""
    if mode == IMPLICIT:
        return 0.0
    normal = beta * kn * dt * 2.0 / lightest_mass
    if mode == NORMAL:
        return normal
    return max(normal, 3.5 * beta * ks * dt * 2.0 / lightest_mass)


LAW = Law(
    name="dashpots",
    description="stiffness-proportional contact dashpots (the damping's stiffness part)",
)


@nb.njit(cache=True)
def counts_contacts(beta, mode):
    """Whether the dashpots need each sphere's contacts of the last step (implicit_share):
    the implicit ones, with the damping's stiffness part on."""
    return beta > 0.0 and mode == IMPLICIT


@nb.njit(cache=True, inline="always")
def implicit_share(count_i, count_j, mass_i, mass_j, dt):
    """dt (Zi/mi + Zj/mj): the implicit dashpots' share of the two spheres' mass, from their
    numbers of contacts in the last step (at least 1); floats or lanes."""
    return (sel(count_i > 1, count_i, 1) / mass_i + sel(count_j > 1, count_j, 1) / mass_j) * dt
