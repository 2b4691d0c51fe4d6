"""Motion by central differences (thesis C.1.2) with optional mass-proportional damping.

Velocities live at half steps and are relative to the affine strain field; positions move with
velocity plus the field's velocity at the sphere, so a sphere at rest in the field keeps its
place relative to the cell.  With damping coefficient alpha (m a = F - alpha m v):
    v(n+1/2) = [v(n-1/2) (1 - alpha dt/2) + F dt / m] / (1 + alpha dt/2).
Held (fixed) velocity components are not updated.  Gravity, when switched on, is added to the
forces before this kernel by the gravity module.  Each moved centre is wrapped back into the
cell (periodic.wrap_centre, with the cell's widths after this step) in the same pass.
"""
import numba as nb
import numpy as np

from .periodic import wrap_centre


@nb.njit(cache=True, error_model="numpy")
def _advance_range(lo, hi, pos, vel, angvel, rotation, mass, inertia, force, moment, fixity,
                   has_fixity, alpha, dt, strain_rate, drift, planar, lengths, shear_step):
    """advance() for spheres lo to hi - 1: (largest squared drift, twice their kinetic energy)."""
    ed11, ed22, ed33 = strain_rate[0], strain_rate[1], strain_rate[2]
    gdot = 2.0 * strain_rate[3]
    c1 = 1.0 - 0.5 * alpha * dt
    c2 = 1.0 / (1.0 + 0.5 * alpha * dt)
    lx, ly, lz = lengths[0], lengths[1], lengths[2]
    worst = 0.0
    kinetic = 0.0
    for i in range(np.uint64(lo), np.uint64(hi)):     # (unsigned: no negative-index test)
        am = dt / mass[i]
        ai = dt / inertia[i]
        for k in range(3):
            if has_fixity and fixity[i, k]:
                continue
            vel[i, k] = (vel[i, k] * c1 + force[i, k] * am) * c2
        for k in range(3):
            if has_fixity and fixity[i, 3 + k]:
                continue
            angvel[i, k] = (angvel[i, k] * c1 + moment[i, k] * ai) * c2
        if planar:
            vel[i, 2] = 0.0
            angvel[i, 0] = 0.0
            angvel[i, 1] = 0.0
        ux, uy, uz = vel[i, 0] * dt, vel[i, 1] * dt, vel[i, 2] * dt
        x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
        pos[i, 0], pos[i, 1], pos[i, 2] = wrap_centre(
            x + ux + (ed11 * x + gdot * y) * dt, y + uy + ed22 * y * dt, z + uz + ed33 * z * dt,
            lx, ly, lz, shear_step)
        rotation[i, 0] += angvel[i, 0] * dt
        rotation[i, 1] += angvel[i, 1] * dt
        rotation[i, 2] += angvel[i, 2] * dt
        drift[i, 0] += ux
        drift[i, 1] += uy
        drift[i, 2] += uz
        d2 = drift[i, 0] ** 2 + drift[i, 1] ** 2 + drift[i, 2] ** 2
        if d2 > worst:
            worst = d2
        kinetic += mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2) + inertia[i] * (
            angvel[i, 0] ** 2 + angvel[i, 1] ** 2 + angvel[i, 2] ** 2)
    return worst, kinetic


@nb.njit(cache=True)
def advance(pos, vel, angvel, rotation, mass, inertia, force, moment, fixity, has_fixity,
            alpha, dt, lengths, shear_step, strain_rate, drift, planar):
    """Update velocities and positions, the centres wrapped into the cell of widths
    ``lengths`` and shear step ``shear_step`` (the cell after this step); return the largest
    squared drift since the list build and the kinetic energy of the new (half-step)
    velocities relative to the strain field."""
    worst, kinetic = _advance_range(0, pos.shape[0], pos, vel, angvel, rotation, mass, inertia,
                                    force, moment, fixity, has_fixity, alpha, dt, strain_rate,
                                    drift, planar, lengths, shear_step)
    return worst, 0.5 * kinetic


CHUNK = 256      # spheres per work item of the threaded update: fixed, whatever the threads


@nb.njit(cache=True, parallel=True)
def advance_parallel(pos, vel, angvel, rotation, mass, inertia, force, moment, fixity,
                     has_fixity, alpha, dt, lengths, shear_step, strain_rate, drift, planar):
    """advance() over fixed chunks of spheres in parallel (large scenes): the same positions
    and velocities; the chunks' kinetic energies are summed in chunk order, so the result does
    not depend on the number of threads (only its rounding differs from the serial sum)."""
    n = pos.shape[0]
    n_chunks = (n + CHUNK - 1) // CHUNK
    part = np.zeros((n_chunks, 2))
    for c in nb.prange(n_chunks):
        part[c, 0], part[c, 1] = _advance_range(c * CHUNK, min(n, (c + 1) * CHUNK), pos, vel,
                                                angvel, rotation, mass, inertia, force, moment,
                                                fixity, has_fixity, alpha, dt, strain_rate,
                                                drift, planar, lengths, shear_step)
    worst = 0.0
    kinetic = 0.0
    for c in range(n_chunks):
        worst = max(worst, part[c, 0])
        kinetic += part[c, 1]
    return worst, 0.5 * kinetic
