"""WALL: two servo-controlled rough walls normal to y, made of captured spheres.

The planes y = ybot and y = ytop capture every sphere they cut (|y - plane| < r): those
spheres form the bottom and top wall.  Spheres below the bottom wall or above the top one are
inactive: they take no part in contacts and do not move.  Each step the wall spheres are
given the wall's velocity (x from Xvel, y from the servo, z and every rotation zero); their
velocities are held, so the motion kernel leaves them as set.

Normal stress on a wall (tension positive, as every stress in trubal):
    bottom  sigma_b =  F_b / A,   top  sigma_t = -F_t / A,   A = Lx Lz,
with F the y component of the total contact (and body) force on the wall's spheres; forces
between spheres of the same wall cancel in the sum.  The servo works in velocity-increment
mode: each step the wall's y velocity moves by gain * (target - measured) towards closing the
walls when the target is more compressive than the measured stress, limited to +-vmax.

Member codes: 0 free, 1 bottom wall, 2 top wall, -1 inactive.
"""
import numba as nb
import numpy as np

FREE, BOTTOM, TOP, INACTIVE = 0, 1, 2, -1
# indices into the wall parameter array
W_GAIN, W_TARGET, W_VMAX, W_SERVO = 0, 1, 2, 3


def capture(position, radius, ybot, ytop):
    """Member codes for walls at ybot < ytop."""
    y = position[:, 1]
    member = np.zeros(y.shape[0], np.int8)
    member[y < ybot] = INACTIVE
    member[y > ytop] = INACTIVE
    member[np.abs(y - ytop) < radius] = TOP
    member[np.abs(y - ybot) < radius] = BOTTOM
    return member


def drop_pairs(start, first, second, member):
    """The neighbour list without pairs that involve an inactive sphere or that join the two
    walls (which could otherwise meet through the periodic y faces).  CSR order is kept."""
    mi = member[first]
    mj = member[second]
    keep = (mi != INACTIVE) & (mj != INACTIVE) & ~(((mi == BOTTOM) & (mj == TOP))
                                                    | ((mi == TOP) & (mj == BOTTOM)))
    if keep.all():
        return start, first, second
    first, second = first[keep], second[keep]
    n = start.shape[0] - 1
    counts = np.bincount(first, minlength=n)
    start = np.zeros(n + 1, np.int64)
    np.cumsum(counts, out=start[1:])
    return start, first, second


def held_components(fixity, member):
    """The fixity the motion kernel sees: the user's, plus every component of wall and
    inactive spheres."""
    fix = fixity.copy()
    fix[member != FREE] = 1
    return fix


@nb.njit(cache=True)
def wall_update(force, vel, angvel, member, wpos, wvel, wxvel, wstress, params, area, dt):
    """Measure the wall stresses, run the wall servo, set the wall spheres' velocities."""
    fb = 0.0
    ft = 0.0
    for i in range(member.shape[0]):
        if member[i] == 1:
            fb += force[i, 1]
        elif member[i] == 2:
            ft += force[i, 1]
    wstress[0] = fb / area
    wstress[1] = -ft / area
    if params[W_SERVO] > 0.0:
        gain = params[W_GAIN]
        target = params[W_TARGET]
        vmax = params[W_VMAX]
        vb = wvel[0] - gain * (target - wstress[0])
        vt = wvel[1] + gain * (target - wstress[1])
        wvel[0] = min(max(vb, -vmax), vmax)
        wvel[1] = min(max(vt, -vmax), vmax)
    for i in range(member.shape[0]):
        m = member[i]
        if m == 0:
            continue
        if m == 1 or m == 2:
            vel[i, 0] = wxvel[m - 1]
            vel[i, 1] = wvel[m - 1]
        else:
            vel[i, 0] = 0.0
            vel[i, 1] = 0.0
        vel[i, 2] = 0.0
        angvel[i, 0] = 0.0
        angvel[i, 1] = 0.0
        angvel[i, 2] = 0.0
    wpos[0] += wvel[0] * dt
    wpos[1] += wvel[1] * dt
