"""A small standalone stepper of trubal's formulation, with switches for YADE's choices.

Only for bench/validate.py: linear springs kn and ks, Coulomb's cap mu Fn, central
differences, velocities relative to the affine strain field of a periodic cell strained at
fixed normal rates, no damping, no gravity, every pair tested every step (no neighbour list).
Its order of operations is that of trubal's step (engine/stepper.py, contact.py, motion.py):
the contact forces with the cell and centres of the step, the stress, then the cell deforms
and the spheres move (each centre wrapped into the new cell).

The switches reproduce what YADE's Ig2_Sphere_Sphere_ScGeom, ScGeom and
Law2_ScGeom_FrictPhys_CundallStrack do differently (none is a trubal option):
    RATCHET  the translational relative velocity (fluctuation and field) times
             (r1 + r2) / distance (avoidGranularRatcheting);
    ARM      the contact moments at the lever arm r - overlap/2, not r;
    TWIST    the carried shear force turned by half a step's twist about the normal,
             s -= s x (dt/2 (n . (w1 + w2)) n);
    TILT     the carried shear force turned with the normal to first order,
             s -= s x (n_old x n), instead of trubal's projection back to its size;
    LAG      the field's relative velocity taken at the branch vector of the step before
             (YADE's absolute velocity carries the field's velocity at the centre before its
             last move; none in the first step).
The first three are the choices the thesis's eq. C.4 makes otherwise; TILT and LAG are
differences of the integration, found in the comparison.
"""
from __future__ import annotations

import numba as nb
import numpy as np

RATCHET, ARM, TWIST, TILT, LAG = 1, 2, 4, 8, 16
SWITCHES = {"ratchet": RATCHET, "arm": ARM, "twist": TWIST, "tilt": TILT, "lag": LAG}
YADE_THREE = RATCHET | ARM | TWIST
YADE_ALL = YADE_THREE | TILT | LAG


@nb.njit(cache=True)
def _branch(pos, i, j, lengths):
    """From sphere i to the nearest image of sphere j (centres are in the cell)."""
    d = np.empty(3)
    for a in range(3):
        x = pos[j, a] - pos[i, a]
        if x > 0.5 * lengths[a]:
            x -= lengths[a]
        elif x < -0.5 * lengths[a]:
            x += lengths[a]
        d[a] = x
    return d


@nb.njit(cache=True)
def _step(pos, vel, angvel, radius, step_mass, step_inertia, lengths, rate, kn, ks, mu, dt,
          switches, shear, normal_old, touching, before, lengths_before, have_before, force,
          moment):
    """One step; returns (stress (3, 3), contacts, sliding)."""
    n = pos.shape[0]
    force[:, :] = 0.0
    moment[:, :] = 0.0
    total = np.zeros((3, 3))
    n_c = 0
    n_s = 0
    for i in range(n):
        for j in range(i + 1, n):
            d = _branch(pos, i, j, lengths)
            ri = radius[i]
            rj = radius[j]
            d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
            reach = ri + rj
            if d2 >= reach * reach:
                if touching[i, j]:
                    touching[i, j] = False
                    shear[i, j, :] = 0.0
                continue
            dist = np.sqrt(d2)
            inv = 1.0 / dist
            nx, ny, nz = d[0] * inv, d[1] * inv, d[2] * inv
            overlap = reach - dist
            fn = kn * overlap
            # field's relative velocity: at this step's branch vector (trubal), or at the
            # branch vector before the spheres' last move (YADE)
            bx, by, bz = d[0], d[1], d[2]
            if switches & LAG and have_before:
                e = _branch(before, i, j, lengths_before)
                bx, by, bz = e[0], e[1], e[2]
            vx = vel[j, 0] - vel[i, 0] + rate[0] * bx
            vy = vel[j, 1] - vel[i, 1] + rate[1] * by
            vz = vel[j, 2] - vel[i, 2] + rate[2] * bz
            if switches & RATCHET:
                scale = reach / dist
                vx *= scale
                vy *= scale
                vz *= scale
            wix, wiy, wiz = angvel[i, 0], angvel[i, 1], angvel[i, 2]
            wjx, wjy, wjz = angvel[j, 0], angvel[j, 1], angvel[j, 2]
            vx -= rj * (wjy * nz - wjz * ny) + ri * (wiy * nz - wiz * ny)
            vy -= rj * (wjz * nx - wjx * nz) + ri * (wiz * nx - wix * nz)
            vz -= rj * (wjx * ny - wjy * nx) + ri * (wix * ny - wiy * nx)
            vn = vx * nx + vy * ny + vz * nz
            tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
            sx, sy, sz = shear[i, j, 0], shear[i, j, 1], shear[i, j, 2]
            if touching[i, j] and switches & TILT:
                ox, oy, oz = normal_old[i, j, 0], normal_old[i, j, 1], normal_old[i, j, 2]
                ax = oy * nz - oz * ny
                ay = oz * nx - ox * nz
                az = ox * ny - oy * nx
                sx, sy, sz = (sx - (sy * az - sz * ay), sy - (sz * ax - sx * az),
                              sz - (sx * ay - sy * ax))
            else:
                # trubal: into the new tangent plane, back to the carried size
                old = sx * sx + sy * sy + sz * sz
                sn = sx * nx + sy * ny + sz * nz
                sx -= sn * nx
                sy -= sn * ny
                sz -= sn * nz
                if old > 0.0:
                    now = sx * sx + sy * sy + sz * sz
                    if now > 0.0:
                        q = sn * sn / now
                        if q < 1e-3:
                            f = 1.0 + q * (0.5 - 0.125 * q)
                        elif q < 1.0:
                            f = np.sqrt(1.0 + q)
                        else:
                            f = 1.0
                        sx *= f
                        sy *= f
                        sz *= f
            if touching[i, j] and switches & TWIST:
                tw = 0.5 * dt * (nx * (wix + wjx) + ny * (wiy + wjy) + nz * (wiz + wjz))
                ax, ay, az = tw * nx, tw * ny, tw * nz
                sx, sy, sz = (sx - (sy * az - sz * ay), sy - (sz * ax - sx * az),
                              sz - (sx * ay - sy * ax))
            sx -= ks * tx * dt
            sy -= ks * ty * dt
            sz -= ks * tz * dt
            limit = mu * fn
            s2 = sx * sx + sy * sy + sz * sz
            if s2 > limit * limit:
                f = limit / np.sqrt(s2) if s2 > 0.0 else 0.0
                sx *= f
                sy *= f
                sz *= f
                n_s += 1
            shear[i, j, 0], shear[i, j, 1], shear[i, j, 2] = sx, sy, sz
            normal_old[i, j, 0], normal_old[i, j, 1], normal_old[i, j, 2] = nx, ny, nz
            touching[i, j] = True
            n_c += 1
            fx = fn * nx + sx
            fy = fn * ny + sy
            fz = fn * nz + sz
            force[j, 0] += fx
            force[j, 1] += fy
            force[j, 2] += fz
            force[i, 0] -= fx
            force[i, 1] -= fy
            force[i, 2] -= fz
            # moments of the tangential part about each centre: -arm (n x Ft)
            fdn = fx * nx + fy * ny + fz * nz
            ftx = fx - fdn * nx
            fty = fy - fdn * ny
            ftz = fz - fdn * nz
            cx = ny * ftz - nz * fty
            cy = nz * ftx - nx * ftz
            cz = nx * fty - ny * ftx
            arm_i, arm_j = ri, rj
            if switches & ARM:
                arm_i = ri - 0.5 * overlap
                arm_j = rj - 0.5 * overlap
            moment[j, 0] -= arm_j * cx
            moment[j, 1] -= arm_j * cy
            moment[j, 2] -= arm_j * cz
            moment[i, 0] -= arm_i * cx
            moment[i, 1] -= arm_i * cy
            moment[i, 2] -= arm_i * cz
            total[0, 0] += fx * d[0]
            total[0, 1] += fx * d[1]
            total[0, 2] += fx * d[2]
            total[1, 0] += fy * d[0]
            total[1, 1] += fy * d[1]
            total[1, 2] += fy * d[2]
            total[2, 0] += fz * d[0]
            total[2, 1] += fz * d[1]
            total[2, 2] += fz * d[2]
    volume = lengths[0] * lengths[1] * lengths[2]
    stress = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            stress[a, b] = -0.5 * (total[a, b] + total[b, a]) / volume
    # the cell deforms, then the spheres move with their velocities and the field's
    before[:, :] = pos
    lengths_before[:] = lengths
    for a in range(3):
        lengths[a] *= 1.0 + rate[a] * dt
    for i in range(n):
        for a in range(3):
            vel[i, a] = vel[i, a] + force[i, a] * step_mass[i]
            angvel[i, a] = angvel[i, a] + moment[i, a] * step_inertia[i]
        for a in range(3):
            x = pos[i, a]
            x = x + vel[i, a] * dt + rate[a] * x * dt
            if x >= lengths[a] or x < 0.0:
                x = x - np.floor(x / lengths[a]) * lengths[a]
                if x >= lengths[a]:
                    x = 0.0
            pos[i, a] = x
    return stress, n_c, n_s


@nb.njit(cache=True)
def _run(cycles, keep, pos, vel, angvel, radius, mass, inertia, lengths, rate, kn, ks, mu, dt,
         switches, stress_out, counts_out, centres_out):
    n = pos.shape[0]
    shear = np.zeros((n, n, 3))
    normal_old = np.zeros((n, n, 3))
    touching = np.zeros((n, n), np.bool_)
    before = np.zeros((n, 3))
    lengths_before = np.zeros(3)
    force = np.zeros((n, 3))
    moment = np.zeros((n, 3))
    # dt / m and dt / I once, as trubal's motion does
    step_mass = dt / mass
    step_inertia = dt / inertia
    k = 0
    for c in range(cycles):
        s, n_c, n_s = _step(pos, vel, angvel, radius, step_mass, step_inertia, lengths, rate,
                            kn, ks, mu, dt, switches, shear, normal_old, touching, before,
                            lengths_before, c > 0, force, moment)
        stress_out[c] = s
        counts_out[c, 0] = n_c
        counts_out[c, 1] = n_s
        if k < keep.shape[0] and keep[k] == c + 1:
            centres_out[k] = pos
            k += 1


def run(start, switches=0, cycles=None):
    """Step the exported start (bench/validate.export_start) ``cycles`` times with the given
    switches; the same record as validate.run_trubal (stress, contacts, sliding, centres)."""
    cycles = start["cycles"] if cycles is None else cycles
    keep = np.array(sorted(k for k in start["keep_centres"] if k <= cycles), np.int64)
    pos = np.array(start["position"], float)
    vel = np.array(start.get("velocity", np.zeros_like(pos)), float)
    n = pos.shape[0]
    stress = np.zeros((cycles, 3, 3))
    counts = np.zeros((cycles, 2), np.int64)
    centres = np.zeros((keep.shape[0], n, 3))
    _run(cycles, keep, pos, vel, np.zeros((n, 3)), np.array(start["radius"], float),
         np.array(start["mass"], float), np.array(start["inertia"], float),
         np.array(start["lengths"], float), np.array(start["strain_rate"], float),
         float(start["kn"]), float(start["ks"]), float(start["mu"]), float(start["dt"]),
         int(switches), stress, counts, centres)
    return {"stress": stress.tolist(), "contacts": counts[:, 0].tolist(),
            "sliding": counts[:, 1].tolist(),
            "centres": {str(int(k)): centres[m].tolist() for m, k in enumerate(keep)}}
