"""Pore-fluid lubrication between listed pairs (the VIScosity command).

Called by the step loop only while the viscosity is positive.  For every listed pair whose
surface gap h0 is at most HMAX it computes the normal fluid force of trubal.lubrication in the
pair's local frame (z from the centre of i to the centre of j) and applies it along the line
of centres: +f n on j, -f n on i.  It is not a solid contact: it never enters
``normal_force`` (the Coulomb limit) and never the contact spring.  The stress sum collects
F_on_j (x) d as for contacts.

Stability (docs/lubrication.md section 9): the squeeze term is a dashpot c(h) V that stiffens
as the gap closes.  Where c dt / m_share > 0.5 the normal squeeze is integrated implicitly with
``implicit_normal_gap_update``: its mean force f_avg over the step is applied in place of the
explicit squeeze, with the rest of the method's force (fz - c max(V, 0): the non-squeeze part)
added explicitly on top when it is positive (a shortfall of the method against the closed-form
squeeze, e.g. a database look-up clamped at the table's velocity range, is not subtracted, so
in this regime the squeeze is always the exact closed-form impulse), and that excess is capped
at what would bring the approach to rest within the step, so it cannot reverse it either.
``a_other`` is the pair's relative normal acceleration from the forces already on the spheres
this step (contacts, body forces).  In a
packing a sphere has several lubricated neighbours, so m_share = 1 / (Zi/mi + Zj/mj), with Z
the number of lubricated pairs of each sphere this step (the same share rule as the
stiffness-proportional dashpots): a lighter effective mass makes each pair's stopping impulse
smaller, so the pairs together cannot reverse a sphere's approach either.

Speed (docs/lubrication.md section 10): phase 1 computes the method's force of every pair
(one loop per method, so that the cheap methods carry none of the solver's code).  Pairs are
independent, so phase 1 may be split among threads in any way: in small scenes it runs beside
the serial contact pass (``contact_and_pair_forces``), in large ones after the parallel contact
pass over fixed chunks (``pair_forces``).  Phase 2 (``apply_pair_forces``) is serial, in list
order: the implicit update and the forces on the spheres, so the result does not depend on the
number of threads.  The direct method keeps each pair's pressure field in ``work`` and starts
the next step's solve from it (a warm start); the fields follow the pairs across
neighbour-list rebuilds (``inherit_pair_store``).

``work`` (built by :func:`make_work`): a header of ``LW_HEADER`` floats (layout, and the
measurements of the last step: fluid forces and their stress, read by
trubal.engine.simulation.Simulation.lubrication_measure), the chunks' scratch, then per pair
[valid, r0, field] for the direct method or the packed database table.
"""
import numba as nb
import numpy as np

from ..lubrication.closed_form import (implicit_normal_gap_update, squeeze_coefficient)
from ..lubrication.constants import (CAV_NONE, M_CLOSED, M_DATABASE, M_DIRECT, M_THESIS,
                                     P_CAV, P_DB_SCALING, P_HMAX, P_HMIN, P_NETWORK_TOL,
                                     P_SQUEEZE, P_WARM,
                                     SQUEEZE_NETWORK, ST_CAP, ST_OK, ST_OUT_OF_TABLE, W_HEADER,
                                     work_size)
from ..lubrication.dbkernel import similarity_lookup, thesis_lookup
from ..lubrication.reynolds import pair_force
from .contact import add_pair_force, contact_pass, lane_pairs
from .lanes import WIDTH, gather, lane, lanes_upto, sqrt
from .laws.kinematics import centre_velocity
from .periodic import branch_vector
from .squeeze_network import add_film, film_result, solve_films
from .sync import atomic_add

IMPLICIT_ABOVE = 0.5   # c dt / m_share above which the squeeze is integrated implicitly
# c dt (share_i + share_j) below which c dt > IMPLICIT_ABOVE / (share_i + share_j) is false
# whatever the roundings of either side
SURELY_EXPLICIT = IMPLICIT_ABOVE * (1.0 - 1e-12)
NETWORK_EXCESS = 10.0  # how far a method's force may raise a network film's c over the closed form
N_CHUNKS = 32          # fixed pieces of the pair list for the parallel pass (any thread count)

# header of the engine's lubrication work array
LW_HEADER = 32
LW_CHUNKS, LW_SCRATCH, LW_PAIRS, LW_SLOT, LW_TABLE = 0, 1, 2, 3, 4
# measurements of the last step (written by lubrication_pass)
LW_ACTIVE, LW_FSUM, LW_FMAX, LW_NFORCE = 8, 9, 10, 11
LW_STRESS = 12          # 9 entries: the fluid's share of the stress sum (F (x) d)
LW_FMAX_RUN = 21        # largest fluid force since the array was made


def make_work(method, grid, n_pairs, table=None):
    """The work array of the step loop: header, per-chunk scratch, per-pair fields or table."""
    if method == M_DATABASE:
        w = np.zeros(LW_HEADER + table.shape[0])
        w[LW_HEADER:] = table
        w[LW_TABLE] = LW_HEADER
        return w
    scratch = work_size(grid) if method in (M_DIRECT, M_THESIS) else 0
    slot = ((grid + 1) * (grid + 1) + 2) if method == M_DIRECT else 0
    w = np.zeros(LW_HEADER + N_CHUNKS * scratch + n_pairs * slot)
    w[LW_CHUNKS] = N_CHUNKS
    w[LW_SCRATCH] = scratch
    w[LW_PAIRS] = n_pairs
    w[LW_SLOT] = slot
    return w


@nb.njit(cache=True)
def inherit_pair_store(old, new, source):
    """Copy the stored pressure field of every pair present in both lists into ``new``;
    ``source`` maps each new pair to its old index (neighbors.pair_map)."""
    slot = int(new[LW_SLOT])
    if slot == 0 or int(old[LW_SLOT]) != slot:
        return 0
    base_old = LW_HEADER + int(old[LW_CHUNKS]) * int(old[LW_SCRATCH])
    base_new = LW_HEADER + int(new[LW_CHUNKS]) * int(new[LW_SCRATCH])
    kept = 0
    for q in range(source.shape[0]):
        p = source[q]
        if p >= 0 and old[base_old + p * slot] == 1.0:
            a = base_old + p * slot
            b = base_new + q * slot
            for k in range(slot):
                new[b + k] = old[a + k]
            kept += 1
    new[LW_FMAX_RUN] = old[LW_FMAX_RUN]
    return kept


@nb.njit(cache=True, inline="always")
def _pair(p, pos, radius, first, second, lengths, shear_step, hmax, fz_out, st_out):
    """Listed pair p for phase 1: (within HMAX, i, j, branch vector (3), unit normal (3),
    surface gap).  Its outputs start as 'beyond HMAX, no force'."""
    i = np.uint64(first[p])
    j = np.uint64(second[p])
    st_out[p] = -1
    fz_out[p] = 0.0
    dx, dy, dz = branch_vector(pos, i, j, lengths, shear_step)
    rr = radius[i] + radius[j]
    d2 = dx * dx + dy * dy + dz * dz
    reach = rr + hmax
    if d2 > reach * reach:
        return False, i, j, dx, dy, dz, 0.0, 0.0, 0.0, 0.0
    dist = np.sqrt(d2)
    inv = 1.0 / dist
    return dist - rr <= hmax, i, j, dx, dy, dz, dx * inv, dy * inv, dz * inv, dist - rr


@nb.njit(cache=True, inline="always")
def _normal_rate(vel, i, j, nx, ny, nz, dx, dy, dz, strain_rate):
    """dh0/dt: the relative velocity of j's centre (affine field included) along n."""
    vx, vy, vz = centre_velocity(vel[i, 0], vel[i, 1], vel[i, 2], vel[j, 0], vel[j, 1],
                                 vel[j, 2], dx, dy, dz, strain_rate[0], strain_rate[1],
                                 strain_rate[2], 2.0 * strain_rate[3])
    return vx * nx + vy * ny + vz * nz


@nb.njit(cache=True, inline="always")
def _local_motion(vel, angvel, i, j, nx, ny, nz, dx, dy, dz, strain_rate):
    """The pair's motion in its local frame (z = n, ex perpendicular to n, ey = n x ex):
    (w, ux, uy, wx1, wy1, wx2, wy2), relative velocity of j's centre and both spin vectors."""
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
    vx, vy, vz = centre_velocity(vel[i, 0], vel[i, 1], vel[i, 2], vel[j, 0], vel[j, 1],
                                 vel[j, 2], dx, dy, dz, strain_rate[0], strain_rate[1],
                                 strain_rate[2], 2.0 * strain_rate[3])
    w = vx * nx + vy * ny + vz * nz
    ux = vx * ex + vy * ey + vz * ez
    uy = vx * fx_ + vy * fy_ + vz * fz_
    wx1 = angvel[i, 0] * ex + angvel[i, 1] * ey + angvel[i, 2] * ez
    wy1 = angvel[i, 0] * fx_ + angvel[i, 1] * fy_ + angvel[i, 2] * fz_
    wx2 = angvel[j, 0] * ex + angvel[j, 1] * ey + angvel[j, 2] * ez
    wy2 = angvel[j, 0] * fx_ + angvel[j, 1] * fy_ + angvel[j, 2] * fz_
    return w, ux, uy, wx1, wy1, wx2, wy2


@nb.njit(cache=True, inline="always")
def entrainment(vx, vy, vz, nx, ny, nz, ri, rj, wix, wiy, wiz, wjx, wjy, wjz):
    """(dh0/dt, |U|) of a pair from the relative velocity v of j's centre and the spins:
    the approach rate and the entrainment speed of the consistent kinematics,
    U = f v_t - n x (R_i omega_i - R_j omega_j) with f = (R_j - R_i)/(R_i + R_j), the vector
    form of the local components in dbkernel.db_lookup (no frame needs building).  Floats or
    lanes vectors."""
    w = vx * nx + vy * ny + vz * nz
    fr = (rj - ri) / (ri + rj)
    ox = ri * wix - rj * wjx
    oy = ri * wiy - rj * wjy
    oz = ri * wiz - rj * wjz
    ux = fr * (vx - w * nx) - (ny * oz - nz * oy)
    uy = fr * (vy - w * ny) - (nz * ox - nx * oz)
    uz = fr * (vz - w * nz) - (nx * oy - ny * ox)
    return w, sqrt(ux * ux + uy * uy + uz * uz)


@nb.njit(cache=True, inline="always")
def _keep(geo, p, nx, ny, nz, dx, dy, dz, h0, w, coefficient):
    row = (nx, ny, nz, dx, dy, dz, h0, w, coefficient)
    for k in range(9):
        geo[p, k] = row[k]


@nb.njit(cache=True)
def _closed_forces(lo, hi, pos, vel, radius, first, second, lengths, shear_step, strain_rate,
                   eta, params, fz_out, st_out, geo):
    """Phase 1 of the closed-form method over pairs lo..hi: only the approach speed matters."""
    hmax = params[P_HMAX]
    hmin = params[P_HMIN]
    cavitation = int(params[P_CAV]) != CAV_NONE
    for p in range(np.uint64(lo), np.uint64(hi)):     # (unsigned: no negative-index test)
        near, i, j, dx, dy, dz, nx, ny, nz, h0 = _pair(p, pos, radius, first, second, lengths,
                                                       shear_step, hmax, fz_out, st_out)
        if not near:
            continue
        w = _normal_rate(vel, i, j, nx, ny, nz, dx, dy, dz, strain_rate)
        coef = squeeze_coefficient(radius[i], radius[j], h0, eta, hmin)
        # squeeze_force: c V, or none for a separating pair with cavitation
        fz_out[p] = coef * -w if (w < 0.0 or not cavitation) else 0.0
        st_out[p] = ST_OK
        _keep(geo, p, nx, ny, nz, dx, dy, dz, h0, w, coef)


@nb.njit(cache=True, error_model="numpy")
def _table_forces(lo, hi, pos, vel, angvel, radius, first, second, lengths, shear_step,
                  strain_rate, eta, params, table, fz_out, st_out, geo):
    """Phase 1 of the database method over pairs lo..hi: one table look-up per pair, four
    pairs at a time in lanes (engine/lanes.py) for the similarity scaling, one at a time for
    the thesis's; a lane holds the bits the pair would get alone."""
    hmax = params[P_HMAX]
    hmin = params[P_HMIN]
    if int(params[P_DB_SCALING]) == 1:
        for p in range(np.uint64(lo), np.uint64(hi)):   # (unsigned: no negative-index test)
            near, i, j, dx, dy, dz, nx, ny, nz, h0 = _pair(p, pos, radius, first, second,
                                                           lengths, shear_step, hmax, fz_out,
                                                           st_out)
            if not near:
                continue
            c_unit = squeeze_coefficient(radius[i], radius[j], h0, 1.0, hmin)
            w, ux, uy, wx1, wy1, wx2, wy2 = _local_motion(vel, angvel, i, j, nx, ny, nz,
                                                          dx, dy, dz, strain_rate)
            fz, st = thesis_lookup(table, radius[i], radius[j], h0, w, abs(wx2 - wx1),
                                   abs(wy2 - wy1), eta, hmin)
            fz_out[p] = fz
            st_out[p] = st
            _keep(geo, p, nx, ny, nz, dx, dy, dz, h0, w, eta * c_unit)
        return
    p = np.uint64(lo)
    end = np.uint64(hi)
    while p < end:
        ii, jj, dx, dy, dz, ri, rj, d2 = lane_pairs(lanes_upto(p, end - np.uint64(1)), pos,
                                                    radius, first, second, lengths, shear_step)
        rr = ri + rj
        reach = rr + hmax
        dist = sqrt(d2)
        inv = 1.0 / dist
        nx, ny, nz = dx * inv, dy * inv, dz * inv
        h0 = dist - rr
        # (as _pair: beyond the reach, or a gap above HMAX)
        near = (d2 <= reach * reach) & (h0 <= hmax)
        c_unit = squeeze_coefficient(ri, rj, h0, 1.0, hmin)
        vx, vy, vz = centre_velocity(gather(vel, ii, 0), gather(vel, ii, 1), gather(vel, ii, 2),
                                     gather(vel, jj, 0), gather(vel, jj, 1), gather(vel, jj, 2),
                                     dx, dy, dz, strain_rate[0], strain_rate[1],
                                     strain_rate[2], 2.0 * strain_rate[3])
        w, u = entrainment(vx, vy, vz, nx, ny, nz, ri, rj, gather(angvel, ii, 0),
                           gather(angvel, ii, 1), gather(angvel, ii, 2), gather(angvel, jj, 0),
                           gather(angvel, jj, 1), gather(angvel, jj, 2))
        fz, flagged = similarity_lookup(table, ri, rj, h0, w, u, eta, hmin, c_unit)
        coef = eta * c_unit
        for k in range(WIDTH):
            q = p + np.uint64(k)
            if q >= end:
                break
            if lane(near, k):
                fz_out[q] = lane(fz, k)
                st_out[q] = ST_OUT_OF_TABLE if lane(flagged, k) else ST_OK
                _keep(geo, q, lane(nx, k), lane(ny, k), lane(nz, k), lane(dx, k), lane(dy, k),
                      lane(dz, k), lane(h0, k), lane(w, k), lane(coef, k))
            else:
                st_out[q] = -1
                fz_out[q] = 0.0
        p += np.uint64(WIDTH)


@nb.njit(cache=True)
def _solver_forces(lo, hi, lane, pos, vel, angvel, radius, first, second, lengths, shear_step,
                   strain_rate, eta, method, grid, params, work, fz_out, st_out, geo):
    """Phase 1 of the direct and thesis methods over pairs lo..hi, with the scratch of lane
    ``lane``: one Reynolds solve per pair, warm-started from the pair's field."""
    hmax = params[P_HMAX]
    npairs = first.shape[0]
    nchunk = int(work[LW_CHUNKS])
    scratch = int(work[LW_SCRATCH])
    slot = int(work[LW_SLOT])
    store = LW_HEADER + nchunk * scratch
    warm = method == M_DIRECT and slot > 0 and int(work[LW_PAIRS]) == npairs \
        and params[P_WARM] != 0.0
    nn = (grid + 1) * (grid + 1)
    hmin = params[P_HMIN]
    mwork = work[LW_HEADER + lane * scratch:LW_HEADER + (lane + 1) * scratch]
    for p in range(lo, hi):
        near, i, j, dx, dy, dz, nx, ny, nz, h0 = _pair(p, pos, radius, first, second, lengths,
                                                       shear_step, hmax, fz_out, st_out)
        if not near:
            if warm:
                work[store + p * slot] = 0.0
            continue
        w, ux, uy, wx1, wy1, wx2, wy2 = _local_motion(vel, angvel, i, j, nx, ny, nz, dx, dy,
                                                      dz, strain_rate)
        if warm:
            # the pair's own field from the previous step (the frame turns with the pair
            # by a tiny angle per step: the field is a start value only)
            a = store + p * slot
            mwork[0] = grid
            mwork[1] = work[a + 1]
            mwork[2] = work[a]
            for k in range(nn):
                mwork[W_HEADER + k] = work[a + 2 + k]
        else:
            mwork[2] = 0.0
        fz, _fx, _fy, it, _res, st = pair_force(method, radius[i], radius[j], h0, w, ux, uy,
                                                 wx1, wy1, wx2, wy2, eta, grid, params,
                                                 mwork)
        if warm:
            a = store + p * slot
            work[a] = mwork[2]
            work[a + 1] = mwork[1]
            for k in range(nn):
                work[a + 2 + k] = mwork[W_HEADER + k]
        fz_out[p] = fz
        st_out[p] = st
        _keep(geo, p, nx, ny, nz, dx, dy, dz, h0, w,
              squeeze_coefficient(radius[i], radius[j], h0, eta, hmin))


@nb.njit(cache=True)
def pair_forces_range(lo, hi, lane, pos, vel, angvel, radius, first, second, lengths,
                      shear_step, strain_rate, eta, method, grid, params, work, fz_out, st_out,
                      geo):
    """Phase 1 over pairs lo..hi (lane: which scratch of the work array a solver may use):
    each pair's fluid force fz_out, status st_out (-1: beyond HMAX) and what phase 2 needs of
    it in geo.  Pairs are independent of each other: how the list is split among lanes
    changes nothing in the results."""
    if method == M_DIRECT or method == M_THESIS:
        _solver_forces(lo, hi, lane, pos, vel, angvel, radius, first, second, lengths,
                       shear_step, strain_rate, eta, method, grid, params, work, fz_out, st_out,
                       geo)
    elif method == M_DATABASE:
        _table_forces(lo, hi, pos, vel, angvel, radius, first, second, lengths, shear_step,
                      strain_rate, eta, params, work[LW_HEADER:], fz_out, st_out, geo)
    else:
        _closed_forces(lo, hi, pos, vel, radius, first, second, lengths, shear_step,
                       strain_rate, eta, params, fz_out, st_out, geo)


@nb.njit(cache=True, parallel=True)
def pair_forces(pos, vel, angvel, radius, first, second, lengths, shear_step, strain_rate,
                eta, method, grid, params, work, fz_out, st_out, geo):
    """Phase 1 over the whole list, in parallel over N_CHUNKS fixed pieces."""
    npairs = first.shape[0]
    per = (npairs + N_CHUNKS - 1) // N_CHUNKS
    for c in nb.prange(N_CHUNKS):
        pair_forces_range(c * per, min(npairs, (c + 1) * per), c, pos, vel, angvel, radius,
                          first, second, lengths, shear_step, strain_rate, eta, method, grid,
                          params, work, fz_out, st_out, geo)


PIECE = 64    # listed pairs phase 1 hands out at a time beside the contact pass


@nb.njit(cache=True, parallel=True)
def contact_and_pair_forces(pos, vel, angvel, radius, surface_type, start, first, second,
                            history, laws, beta, dashpot_mode, mass, count_prev, count_next,
                            lengths, shear_step, strain_rate, dt, force, moment, stress_sum,
                            eta, method, grid, params, work, lanes, fz_out, st_out, geo,
                            result):
    """The serial contact pass and phase 1 at once, on separate threads (small scenes, whose
    contact pass runs on one thread): neither reads what the other writes, so the split
    among lanes changes nothing in the results, only the time.  Lane 0 runs the contact pass,
    and every lane takes PIECEs of phase 1 as it comes free (an atomic counter: the cost of
    a pair differs by method and by state, and one core of a shared machine is often slower
    than the other); ``lanes``: the number of threads (at most N_CHUNKS are used).
    ``result`` gets the contact pass's (contacts, sliding, worst overlap)."""
    npairs = first.shape[0]
    lanes = min(max(lanes, 1), N_CHUNKS)
    pieces = (npairs + PIECE - 1) // PIECE
    # (np.empty and a plain store: np.zeros here would be a parallel loop of its own, another
    # start of the threads every step)
    counter = np.empty(1, np.int64)
    counter[0] = 0
    for lane in nb.prange(lanes):
        if lane == 0:
            n_c, n_s, worst = contact_pass(
                pos, vel, angvel, radius, surface_type, start, first, second, history, laws,
                beta, dashpot_mode, mass, count_prev, count_next, lengths, shear_step,
                strain_rate, dt, force, moment, stress_sum)
            result[0] = n_c
            result[1] = n_s
            result[2] = worst
        while True:
            c = atomic_add(counter, 0, 1)
            if c >= pieces:
                break
            pair_forces_range(c * PIECE, min(npairs, (c + 1) * PIECE), lane, pos, vel, angvel,
                              radius, first, second, lengths, shear_step, strain_rate, eta,
                              method, grid, params, work, fz_out, st_out, geo)


@nb.njit(cache=True, inline="always")
def _push_pair(force, i, j, f, nx, ny, nz, dx, dy, dz, stress):
    """Force f along n on j (and -f n on i), and the stress sum ``stress`` (9 entries, row
    by row) with its F (x) d added."""
    gx, gy, gz = f * nx, f * ny, f * nz
    add_pair_force(force, i, j, gx, gy, gz)
    return (stress[0] + gx * dx, stress[1] + gx * dy, stress[2] + gx * dz,
            stress[3] + gy * dx, stress[4] + gy * dy, stress[5] + gy * dz,
            stress[6] + gz * dx, stress[7] + gz * dy, stress[8] + gz * dz)


@nb.njit(cache=True)
def apply_pair_forces(radius, mass, first, second, dt, eta, method, params, work, lub_share,
                      force, stress_sum, fz_all, st_all, geo, vel, fixity, has_fixity, planar,
                      alpha, network):
    """Phase 2: the implicit update where the squeeze is stiff, then the forces on the
    spheres and their stress, in list order.  With P_SQUEEZE network the stiff films are
    gathered and solved together after the others (squeeze_network.solve_films; ``network``:
    its scratch, squeeze_network.scratch).  Returns (active pairs, iteration-cap hits,
    out-of-table look-ups, implicit updates, the network's conjugate-gradient iterations,
    1 if its solve did not converge)."""
    hmax = params[P_HMAX]
    hmin = params[P_HMIN]
    npairs = first.shape[0]
    # phase 2 (serial, list order): each pair's share of its spheres' masses (from the number
    # of lubricated pairs of each sphere this step), then the implicit update and the forces
    share = lub_share
    share[:] = 0.0
    for p in range(npairs):
        if st_all[p] >= 0:
            share[first[p]] += 1.0
            share[second[p]] += 1.0
    for i in range(share.shape[0]):
        share[i] = max(share[i], 1.0) / mass[i]
    n_active = 0
    n_cap = 0
    n_out = 0
    n_implicit = 0
    n_force = 0
    together = int(params[P_SQUEEZE]) == SQUEEZE_NETWORK
    net_sph, films, ends = network
    n_films = 0
    fsum = 0.0
    fmax = 0.0
    stress = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)    # the fluid's F (x) d, row by row
    for p in range(npairs):
        st = st_all[p]
        if st < 0:
            continue
        i = np.uint64(first[p])
        j = np.uint64(second[p])
        ri = radius[i]
        rj = radius[j]
        h0 = geo[p, 6]
        fz = fz_all[p]
        n_active += 1
        if st & ST_CAP:
            n_cap += 1
        if st & ST_OUT_OF_TABLE:
            n_out += 1
        coef = geo[p, 8]      # the pair's squeeze coefficient c, from phase 1
        nx, ny, nz = geo[p, 0], geo[p, 1], geo[p, 2]
        if coef * dt * (share[i] + share[j]) < SURELY_EXPLICIT:
            f = fz     # (the test below is surely false: its division is spared)
        else:
            m_share = 1.0 / (share[i] + share[j])
            if coef * dt > IMPLICIT_ABOVE * m_share and together:
                # kept for the network solve after the loop.  The film's force is c (-w) at the
                # new velocities.  Where the method's force at the step's velocities is larger,
                # its excess raises c (up to NETWORK_EXCESS times): like the pair update, the
                # excess may stop the approach but never turn it into separation, so a stiff
                # film pushes only while its pair approaches; a shortfall against the closed
                # form is not taken off the exact squeeze
                n_implicit += 1
                w = geo[p, 7]
                c_film = coef
                if method != M_CLOSED and w < 0.0 and fz > coef * -w:
                    c_film = min(fz / -w, NETWORK_EXCESS * coef)
                add_film(films, ends, n_films, nx, ny, nz, c_film, -c_film * w, i, j, p)
                n_films += 1
                continue
            elif coef * dt > IMPLICIT_ABOVE * m_share:
                n_implicit += 1
                w = geo[p, 7]
                a_other = ((force[j, 0] * nx + force[j, 1] * ny + force[j, 2] * nz)
                           / mass[j]
                           - (force[i, 0] * nx + force[i, 1] * ny + force[i, 2] * nz)
                           / mass[i])
                _h, w_new, f_avg = implicit_normal_gap_update(ri, rj, m_share, h0, w, a_other,
                                                              dt, eta, hmin, hmax)
                f = f_avg
                if method != M_CLOSED:
                    # the method's force beyond the squeeze (rotation, sliding); a shortfall (a
                    # coarse grid, a look-up clamped at the table's edge) is not taken off the
                    # exact squeeze impulse
                    extra = fz - (coef * -w if w < 0.0 else 0.0)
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
        n_force += 1
        fsum += f
        if f > fmax:
            fmax = f
        stress = _push_pair(force, i, j, f, nx, ny, nz, geo[p, 3], geo[p, 4], geo[p, 5], stress)
    net_iterations = 0
    net_failed = 0
    if n_films > 0:
        net_iterations, ok = solve_films(films, ends, n_films, net_sph, vel, mass, force, fixity,
                                         has_fixity, planar, alpha, dt, params[P_NETWORK_TOL])
        if not ok:
            net_failed = 1
        for m in range(n_films):
            p, f, nx, ny, nz = film_result(films, ends, m)
            if f == 0.0:
                continue
            i = np.uint64(first[p])
            j = np.uint64(second[p])
            n_force += 1
            fsum += f
            if f > fmax:
                fmax = f
            stress = _push_pair(force, i, j, f, nx, ny, nz, geo[p, 3], geo[p, 4], geo[p, 5],
                                stress)
    s00, s01, s02, s10, s11, s12, s20, s21, s22 = stress
    stress_sum[0, 0] += s00
    stress_sum[0, 1] += s01
    stress_sum[0, 2] += s02
    stress_sum[1, 0] += s10
    stress_sum[1, 1] += s11
    stress_sum[1, 2] += s12
    stress_sum[2, 0] += s20
    stress_sum[2, 1] += s21
    stress_sum[2, 2] += s22
    work[LW_STRESS + 0] = s00
    work[LW_STRESS + 1] = s01
    work[LW_STRESS + 2] = s02
    work[LW_STRESS + 3] = s10
    work[LW_STRESS + 4] = s11
    work[LW_STRESS + 5] = s12
    work[LW_STRESS + 6] = s20
    work[LW_STRESS + 7] = s21
    work[LW_STRESS + 8] = s22
    work[LW_ACTIVE] = n_active
    work[LW_NFORCE] = n_force
    work[LW_FSUM] = fsum
    work[LW_FMAX] = fmax
    if fmax > work[LW_FMAX_RUN]:
        work[LW_FMAX_RUN] = fmax
    return n_active, n_cap, n_out, n_implicit, net_iterations, net_failed
