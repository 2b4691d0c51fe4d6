"""Contact kinematics: what every pair law reads, written once.

The minimum image of the periodic cell (with the Lees-Edwards step) lives in periodic.py; here
are the relative velocities.  Scalars in, scalars out: inlined into the compiled passes, a
function that takes arrays makes numba count references to them at every pair.  Each takes
floats or four lanes of them (lanes.Vec4): a choice is ``sel``, not ``if``.
"""
import numba as nb

from ..lanes import any_, sel, sqrt


@nb.njit(cache=True, inline="always")
def centre_velocity(vix, viy, viz, vjx, vjy, vjz, dx, dy, dz, ed11, ed22, ed33, gdot):
    """Velocity of j's centre relative to i's, with the cell's affine field over the branch
    vector d (gdot = 2 ed12: the images slide in x across the y faces)."""
    return (vjx - vix + ed11 * dx + gdot * dy,
            vjy - viy + ed22 * dy,
            vjz - viz + ed33 * dz)


@nb.njit(cache=True, inline="always")
def contact_point_velocity(vx, vy, vz, wix, wiy, wiz, wjx, wjy, wjz, ri, rj, nx, ny, nz):
    """Velocity of j's contact point relative to i's: the centres' relative velocity less
    wj x (rj n) and wi x (ri n) (the contact point lies at ri n from i, -rj n from j)."""
    vx -= rj * (wjy * nz - wjz * ny) + ri * (wiy * nz - wiz * ny)
    vy -= rj * (wjz * nx - wjx * nz) + ri * (wiz * nx - wix * nz)
    vz -= rj * (wjx * ny - wjy * nx) + ri * (wix * ny - wiy * nx)
    return vx, vy, vz


@nb.njit(cache=True, inline="always")
def normal_and_tangent(vx, vy, vz, nx, ny, nz):
    """(v . n, the tangential part of v (3))."""
    vn = vx * nx + vy * ny + vz * nz
    return vn, vx - vn * nx, vy - vn * ny, vz - vn * nz


@nb.njit(cache=True, error_model="numpy", inline="always")
def turn_into_plane(sx, sy, sz, nx, ny, nz):
    """A vector carried from the last step (a shear force, a rolling moment) turned into the
    current tangent plane at its old size: its normal part taken off and the rest scaled back
    up.  sqrt(old / now) = sqrt(1 + q): a series when the tilt is small (always, in practice),
    none when the vector lay mostly along the normal (what is left then is rounding)."""
    old = sx * sx + sy * sy + sz * sz
    sn = sx * nx + sy * ny + sz * nz
    sx -= sn * nx
    sy -= sn * ny
    sz -= sn * nz
    now = sx * sx + sy * sy + sz * sz
    # (q is garbage where old or now is 0; those lanes keep f = 1)
    q = sn * sn / now
    f = 1.0 + q * (0.5 - 0.125 * q)
    steep = q >= 1e-3
    if any_(steep):
        f = sel(steep, sel(q < 1.0, sqrt(1.0 + q), 1.0), f)
    f = sel(old > 0.0, sel(now > 0.0, f, 1.0), 1.0)
    return sx * f, sy * f, sz * f
