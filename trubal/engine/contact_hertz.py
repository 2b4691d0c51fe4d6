"""The Hertz-Mindlin contact law of the HERTZ command (no partial slip), with Coulomb friction.

For a pair whose properties are G (shear modulus) and nu (Poisson's ratio) of one size type,
with R* = Ri Rj / (Ri + Rj) and E* = G / (1 - nu) (two spheres of the same solid):
    normal force   Fn = 4/3 E* sqrt(R*) overlap^(3/2)          (total form, as the linear law)
    contact radius a  = (3 Fn R* / (4 E*))^(1/3)  = sqrt(R* overlap)
    shear stiffness   ks = 4 G a / (2 - nu)  = 8 G* a with G* = G / (2 (2 - nu))
The shear force is carried, turned and incremented by -ks v_t dt as in the linear law, with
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

from .periodic import branch_vector


@nb.njit(cache=True)
def hertz_contact_pass(pos, vel, angvel, radius, size_type, surface_type, first, second,
                       shear_force, normal_force, sliding,
                       kn_table, ks_table, mu_table, gmod, poiss, beta, mass,
                       count_prev, count_next, lengths, shear_step, strain_rate, dt,
                       force, moment, stress_sum):
    """Accumulate Hertz-Mindlin contact forces and moments for one step.

    Returns (number of contacts, number sliding, largest overlap / smaller radius)."""
    ed11, ed22, ed33 = strain_rate[0], strain_rate[1], strain_rate[2]
    gdot = 2.0 * strain_rate[3]
    n_contacts = 0
    n_sliding = 0
    worst = 0.0
    for p in range(first.shape[0]):
        i = first[p]
        j = second[p]
        dx, dy, dz = branch_vector(pos, i, j, lengths, shear_step)
        ri = radius[i]
        rj = radius[j]
        d2 = dx * dx + dy * dy + dz * dz
        reach = ri + rj
        if d2 >= reach * reach:
            if normal_force[p] != 0.0 or sliding[p] != 0:
                shear_force[p, 0] = 0.0
                shear_force[p, 1] = 0.0
                shear_force[p, 2] = 0.0
                normal_force[p] = 0.0
                sliding[p] = 0
            continue
        dist = np.sqrt(d2)
        inv = 1.0 / dist
        nx, ny, nz = dx * inv, dy * inv, dz * inv
        overlap = reach - dist
        ti = surface_type[i]
        tj = surface_type[j]
        mu = mu_table[ti, tj]
        # the pair's solid: size type of the first sphere, else of the second
        t = size_type[i]
        if gmod[t] <= 0.0:
            t = size_type[j]
        g = gmod[t]
        if g > 0.0:
            nu = poiss[t]
            rstar = ri * rj / reach
            estar = g / (1.0 - nu)
            fn = 4.0 / 3.0 * estar * np.sqrt(rstar) * overlap * np.sqrt(overlap)
            a = np.sqrt(rstar * overlap)
            ks = 4.0 * g * a / (2.0 - nu)
            kn = 1.5 * fn / overlap
        else:
            kn = kn_table[ti, tj]
            ks = ks_table[ti, tj]
            fn = kn * overlap
        wix, wiy, wiz = angvel[i, 0], angvel[i, 1], angvel[i, 2]
        wjx, wjy, wjz = angvel[j, 0], angvel[j, 1], angvel[j, 2]
        vx = vel[j, 0] - vel[i, 0] + ed11 * dx + gdot * dy
        vy = vel[j, 1] - vel[i, 1] + ed22 * dy
        vz = vel[j, 2] - vel[i, 2] + ed33 * dz
        vx -= rj * (wjy * nz - wjz * ny) + ri * (wiy * nz - wiz * ny)
        vy -= rj * (wjz * nx - wjx * nz) + ri * (wiz * nx - wix * nz)
        vz -= rj * (wjx * ny - wjy * nx) + ri * (wix * ny - wiy * nx)
        vn = vx * nx + vy * ny + vz * nz
        tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        sx, sy, sz = shear_force[p, 0], shear_force[p, 1], shear_force[p, 2]
        old = sx * sx + sy * sy + sz * sz
        sn = sx * nx + sy * ny + sz * nz
        sx -= sn * nx
        sy -= sn * ny
        sz -= sn * nz
        if old > 0.0:
            now = sx * sx + sy * sy + sz * sz
            if now > 0.0:
                f = np.sqrt(old / now)
                sx *= f
                sy *= f
                sz *= f
        sx -= ks * tx * dt
        sy -= ks * ty * dt
        sz -= ks * tz * dt
        limit = mu * fn
        s2 = sx * sx + sy * sy + sz * sz
        slide = 0
        if s2 > limit * limit:
            f = limit / np.sqrt(s2) if s2 > 0.0 else 0.0
            sx *= f
            sy *= f
            sz *= f
            slide = 1
            n_sliding += 1
        shear_force[p, 0] = sx
        shear_force[p, 1] = sy
        shear_force[p, 2] = sz
        normal_force[p] = fn
        sliding[p] = slide
        n_contacts += 1
        r = overlap / min(ri, rj)
        if r > worst:
            worst = r
        fx = fn * nx + sx
        fy = fn * ny + sy
        fz = fn * nz + sz
        if beta > 0.0:
            share = (max(count_prev[i], 1) / mass[i] + max(count_prev[j], 1) / mass[j]) * dt
            cn = beta * kn
            cn = cn * vn / (1.0 + cn * share)
            cs = beta * ks
            cs = cs / (1.0 + 3.5 * cs * share)
            fx -= cn * nx + cs * tx
            fy -= cn * ny + cs * ty
            fz -= cn * nz + cs * tz
            count_next[i] += 1
            count_next[j] += 1
        force[j, 0] += fx
        force[j, 1] += fy
        force[j, 2] += fz
        force[i, 0] -= fx
        force[i, 1] -= fy
        force[i, 2] -= fz
        fdn = fx * nx + fy * ny + fz * nz
        ftx = fx - fdn * nx
        fty = fy - fdn * ny
        ftz = fz - fdn * nz
        cx = ny * ftz - nz * fty
        cy = nz * ftx - nx * ftz
        cz = nx * fty - ny * ftx
        moment[i, 0] -= ri * cx
        moment[i, 1] -= ri * cy
        moment[i, 2] -= ri * cz
        moment[j, 0] -= rj * cx
        moment[j, 1] -= rj * cy
        moment[j, 2] -= rj * cz
        stress_sum[0, 0] += fx * dx
        stress_sum[0, 1] += fx * dy
        stress_sum[0, 2] += fx * dz
        stress_sum[1, 0] += fy * dx
        stress_sum[1, 1] += fy * dy
        stress_sum[1, 2] += fy * dz
        stress_sum[2, 0] += fz * dx
        stress_sum[2, 1] += fz * dy
        stress_sum[2, 2] += fz * dz
    return n_contacts, n_sliding, worst


def hertz_tangent_stiffness(gmod, poiss, rstar, fn):
    """(normal, shear) tangent stiffnesses of the Hertz-Mindlin law at normal force fn."""
    estar = gmod / (1.0 - poiss)
    k = 4.0 / 3.0 * estar * np.sqrt(rstar)
    overlap = (fn / k) ** (2.0 / 3.0)
    a = np.sqrt(rstar * overlap)
    return 1.5 * k * np.sqrt(overlap), 4.0 * gmod * a / (2.0 - poiss)
