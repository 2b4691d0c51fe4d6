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

from .contact import CHUNK
from .periodic import wrap_centre


@nb.njit(cache=True, error_model="numpy")
def _advance_range(lo, hi, pos, vel, angvel, rotation, mass, inertia, step_per_mass, force,
                   moment, fixity, has_fixity, alpha, dt, strain_rate, drift, planar, lengths,
                   shear_step):
    """advance() for spheres lo to hi - 1: (largest squared drift, twice their kinetic energy).
    ``step_per_mass``: dt / mass and dt / inertia of each sphere, divided once for a run (two
    divisions a sphere were a sixth of this loop)."""
    ed11, ed22, ed33 = strain_rate[0], strain_rate[1], strain_rate[2]
    gdot = 2.0 * strain_rate[3]
    c1 = 1.0 - 0.5 * alpha * dt
    c2 = 1.0 / (1.0 + 0.5 * alpha * dt)
    lx, ly, lz = lengths[0], lengths[1], lengths[2]
    worst = 0.0
    kinetic = 0.0
    # each sphere's values are read once into locals and stored once: numba's arrays may
    # alias, so a value read again after a store to another array is loaded again
    for i in range(np.uint64(lo), np.uint64(hi)):     # (unsigned: no negative-index test)
        m = mass[i]
        inert = inertia[i]
        am = step_per_mass[i, 0]
        ai = step_per_mass[i, 1]
        vx, vy, vz = vel[i, 0], vel[i, 1], vel[i, 2]
        wx, wy, wz = angvel[i, 0], angvel[i, 1], angvel[i, 2]
        # (a held component keeps its velocity; has_fixity is the same for every sphere)
        if not (has_fixity and fixity[i, 0]):
            vx = (vx * c1 + force[i, 0] * am) * c2
        if not (has_fixity and fixity[i, 1]):
            vy = (vy * c1 + force[i, 1] * am) * c2
        if not (has_fixity and fixity[i, 2]):
            vz = (vz * c1 + force[i, 2] * am) * c2
        if not (has_fixity and fixity[i, 3]):
            wx = (wx * c1 + moment[i, 0] * ai) * c2
        if not (has_fixity and fixity[i, 4]):
            wy = (wy * c1 + moment[i, 1] * ai) * c2
        if not (has_fixity and fixity[i, 5]):
            wz = (wz * c1 + moment[i, 2] * ai) * c2
        if planar:
            vz = 0.0
            wx = 0.0
            wy = 0.0
        vel[i, 0], vel[i, 1], vel[i, 2] = vx, vy, vz
        angvel[i, 0], angvel[i, 1], angvel[i, 2] = wx, wy, wz
        ux, uy, uz = vx * dt, vy * dt, vz * dt
        x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
        x = x + ux + (ed11 * x + gdot * y) * dt
        y = y + uy + ed22 * y * dt
        z = z + uz + ed33 * z * dt
        # one test (no short-circuit branches) for the usual centre still inside the cell
        if (x >= lx) | (x < 0.0) | (y >= ly) | (y < 0.0) | (z >= lz) | (z < 0.0):
            x, y, z = wrap_centre(x, y, z, lx, ly, lz, shear_step)
        pos[i, 0], pos[i, 1], pos[i, 2] = x, y, z
        rotation[i, 0] += wx * dt
        rotation[i, 1] += wy * dt
        rotation[i, 2] += wz * dt
        sx = drift[i, 0] + ux
        sy = drift[i, 1] + uy
        sz = drift[i, 2] + uz
        drift[i, 0], drift[i, 1], drift[i, 2] = sx, sy, sz
        d2 = sx ** 2 + sy ** 2 + sz ** 2
        if d2 > worst:
            worst = d2
        kinetic += m * (vx ** 2 + vy ** 2 + vz ** 2) + inert * (wx ** 2 + wy ** 2 + wz ** 2)
    return worst, kinetic


@nb.njit(cache=True)
def advance(pos, vel, angvel, rotation, mass, inertia, step_per_mass, force, moment, fixity,
            has_fixity, alpha, dt, lengths, shear_step, strain_rate, drift, planar):
    """Update velocities and positions, the centres wrapped into the cell of widths
    ``lengths`` and shear step ``shear_step`` (the cell after this step); return the largest
    squared drift since the list build and the kinetic energy of the new (half-step)
    velocities relative to the strain field."""
    worst, kinetic = _advance_range(0, pos.shape[0], pos, vel, angvel, rotation, mass, inertia,
                                    step_per_mass, force, moment, fixity, has_fixity, alpha, dt,
                                    strain_rate, drift, planar, lengths, shear_step)
    return worst, 0.5 * kinetic


# The threaded update runs over the contact pass's blocks: each thread moves the spheres whose
# forces it has just summed, still in its own cache (a thread's share of fixed 256-sphere
# chunks did not match its block).  The kinetic energy is summed per CHUNK of spheres (the
# contact pass's stress chunk, on which the blocks are cut), the chunks in order, so the sum
# does not depend on the blocks.


@nb.njit(cache=True, parallel=True)
def advance_blocks(bounds, parts, pos, vel, angvel, rotation, mass, inertia, step_per_mass,
                   force, moment, fixity, has_fixity, alpha, dt, lengths, shear_step,
                   strain_rate, drift, planar):
    """advance() over the blocks ``bounds`` (contact.block_bounds, on multiples of CHUNK) in
    parallel, with the serial positions and velocities for any blocks; ``parts``: scratch of
    (number of CHUNKs, 2).  (Allocated by the caller: an np.zeros in this function would be a
    parallel loop of its own, another thread start, 4 us a step.)"""
    n = pos.shape[0]
    blocks = bounds.shape[0] - 1
    for b in nb.prange(blocks):
        for c in range(bounds[b] // CHUNK, (bounds[b + 1] + CHUNK - 1) // CHUNK):
            parts[c, 0], parts[c, 1] = _advance_range(
                c * CHUNK, min(n, (c + 1) * CHUNK), pos, vel, angvel, rotation, mass, inertia,
                step_per_mass, force, moment, fixity, has_fixity, alpha, dt, strain_rate, drift,
                planar, lengths, shear_step)
    return chunk_totals(parts)


@nb.njit(cache=True)
def chunk_totals(parts):
    """The chunks' (largest squared drift, kinetic energy), added in chunk order."""
    worst = 0.0
    kinetic = 0.0
    for c in range(parts.shape[0]):
        worst = max(worst, parts[c, 0])
        kinetic += parts[c, 1]
    return worst, 0.5 * kinetic
