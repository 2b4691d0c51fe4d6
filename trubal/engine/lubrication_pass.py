"""Pore-fluid lubrication between listed pairs (the VIScosity command).

Called by the step loop after the contact pass and body forces, only while the viscosity is
positive.  For every listed pair whose surface gap h0 is at most HMAX it computes the normal
fluid force of trubal.lubrication (``pair_force``) in the pair's local frame (z from the
centre of i to the centre of j) and applies it along the line of centres: +f n on j, -f n on
i.  It is not a solid contact: it never enters ``normal_force`` (the Coulomb limit) and never
the contact spring.  The stress sum collects F_on_j (x) d as for contacts.

Stability (docs/lubrication.md section 9): the squeeze term is a dashpot c(h) V that stiffens
as the gap closes.  Where c dt / m_share > 0.5 the normal squeeze is integrated implicitly with
``implicit_normal_gap_update``: its mean force f_avg over the step is applied in place of the
explicit squeeze, with the rest of the method's force (fz - c max(V, 0): the non-squeeze part)
added explicitly on top when it is positive (a shortfall of the method against the closed-form
squeeze, e.g. a database look-up clamped at the table's velocity range, is not subtracted, so
in this regime the squeeze is always the exact closed-form impulse), and that excess is capped
at what would bring the approach to rest within the step, so it cannot reverse it either.  ``a_other`` is the pair's relative normal
acceleration from the forces already on the spheres this step (contacts, body forces).  In a
packing a sphere has several lubricated neighbours, so m_share = 1 / (Zi/mi + Zj/mj), with Z
the number of lubricated pairs of each sphere this step (the same share rule as the
stiffness-proportional dashpots): a lighter effective mass makes each pair's stopping impulse
smaller, so the pairs together cannot reverse a sphere's approach either.
"""
import numba as nb
import numpy as np

from ..lubrication.closed_form import (implicit_normal_gap_update, squeeze_coefficient,
                                       squeeze_force)
from ..lubrication.constants import M_CLOSED, P_HMAX, P_HMIN, ST_CAP, ST_OUT_OF_TABLE
from ..lubrication.reynolds import pair_force
from .periodic import branch_vector

IMPLICIT_ABOVE = 0.5   # c dt / m_share above which the squeeze is integrated implicitly


@nb.njit(cache=True)
def lubrication_pass(pos, vel, angvel, radius, mass, first, second, lengths, shear_step,
                     strain_rate, dt, eta, method, grid, params, work, lub_count,
                     force, stress_sum):
    """Add the fluid forces of one step.

    Returns (active pairs, iteration-cap hits, out-of-table look-ups, implicit updates)."""
    hmax = params[P_HMAX]
    hmin = params[P_HMIN]
    ed11, ed22, ed33 = strain_rate[0], strain_rate[1], strain_rate[2]
    gdot = 2.0 * strain_rate[3]
    # pass 1: lubricated pairs per sphere (for each pair's share of the spheres' mass)
    lub_count[:] = 0
    for p in range(first.shape[0]):
        i = first[p]
        j = second[p]
        dx, dy, dz = branch_vector(pos, i, j, lengths, shear_step)
        reach = radius[i] + radius[j] + hmax
        if dx * dx + dy * dy + dz * dz <= reach * reach:
            lub_count[i] += 1
            lub_count[j] += 1
    n_active = 0
    n_cap = 0
    n_out = 0
    n_implicit = 0
    for p in range(first.shape[0]):
        i = first[p]
        j = second[p]
        dx, dy, dz = branch_vector(pos, i, j, lengths, shear_step)
        ri = radius[i]
        rj = radius[j]
        d2 = dx * dx + dy * dy + dz * dz
        reach = ri + rj + hmax
        if d2 > reach * reach:
            continue
        dist = np.sqrt(d2)
        h0 = dist - ri - rj
        if h0 > hmax:
            continue
        inv = 1.0 / dist
        nx, ny, nz = dx * inv, dy * inv, dz * inv
        # local frame: ex perpendicular to n, ey = n x ex
        if abs(nx) < 0.9:
            ax, ay, az = 1.0, 0.0, 0.0
        else:
            ax, ay, az = 0.0, 1.0, 0.0
        an = ax * nx + ay * ny + az * nz
        ex, ey, ez = ax - an * nx, ay - an * ny, az - an * nz
        s = 1.0 / np.sqrt(ex * ex + ey * ey + ez * ez)
        ex *= s
        ey *= s
        ez *= s
        fx_, fy_, fz_ = ny * ez - nz * ey, nz * ex - nx * ez, nx * ey - ny * ex
        # relative velocity of j's centre, affine field included
        vx = vel[j, 0] - vel[i, 0] + ed11 * dx + gdot * dy
        vy = vel[j, 1] - vel[i, 1] + ed22 * dy
        vz = vel[j, 2] - vel[i, 2] + ed33 * dz
        w = vx * nx + vy * ny + vz * nz
        ux = vx * ex + vy * ey + vz * ez
        uy = vx * fx_ + vy * fy_ + vz * fz_
        wx1 = angvel[i, 0] * ex + angvel[i, 1] * ey + angvel[i, 2] * ez
        wy1 = angvel[i, 0] * fx_ + angvel[i, 1] * fy_ + angvel[i, 2] * fz_
        wx2 = angvel[j, 0] * ex + angvel[j, 1] * ey + angvel[j, 2] * ez
        wy2 = angvel[j, 0] * fx_ + angvel[j, 1] * fy_ + angvel[j, 2] * fz_
        fz, _fx, _fy, _it, _res, st = pair_force(method, ri, rj, h0, w, ux, uy, wx1, wy1,
                                                 wx2, wy2, eta, grid, params, work)
        n_active += 1
        if st & ST_CAP:
            n_cap += 1
        if st & ST_OUT_OF_TABLE:
            n_out += 1
        m_share = 1.0 / (max(lub_count[i], 1) / mass[i] + max(lub_count[j], 1) / mass[j])
        c = squeeze_coefficient(ri, rj, h0, eta, hmin)
        if c * dt > IMPLICIT_ABOVE * m_share:
            n_implicit += 1
            a_other = ((force[j, 0] * nx + force[j, 1] * ny + force[j, 2] * nz) / mass[j]
                       - (force[i, 0] * nx + force[i, 1] * ny + force[i, 2] * nz) / mass[i])
            _h, w_new, f_avg = implicit_normal_gap_update(ri, rj, m_share, h0, w, a_other, dt,
                                                          eta, hmin, hmax)
            f = f_avg
            if method != M_CLOSED:
                # the method's force beyond the squeeze (rotation, sliding); a shortfall (a
                # coarse grid, a look-up clamped at the table's edge) is not taken off the
                # exact squeeze impulse
                extra = fz - squeeze_force(ri, rj, h0, w, eta, hmin, hmax, True)
                if extra > 0.0:
                    # ... and the excess may at most remove the approach left after the
                    # squeeze impulse, never turn it into separation
                    room = -w_new * m_share / dt
                    if extra > room:
                        extra = room if room > 0.0 else 0.0
                    f += extra
        else:
            f = fz
        if f == 0.0:
            continue
        gx, gy, gz = f * nx, f * ny, f * nz
        force[j, 0] += gx
        force[j, 1] += gy
        force[j, 2] += gz
        force[i, 0] -= gx
        force[i, 1] -= gy
        force[i, 2] -= gz
        stress_sum[0, 0] += gx * dx
        stress_sum[0, 1] += gx * dy
        stress_sum[0, 2] += gx * dz
        stress_sum[1, 0] += gy * dx
        stress_sum[1, 1] += gy * dy
        stress_sum[1, 2] += gy * dz
        stress_sum[2, 0] += gz * dx
        stress_sum[2, 1] += gz * dy
        stress_sum[2, 2] += gz * dz
    return n_active, n_cap, n_out, n_implicit
