"""The contact pass: the drivers that run the contact laws (laws/) over the pair list.

Two drivers run the same per-pair function, laws.pair_law: the serial pass over whole rows
of the list (_rows), and the pass over the pairs that reach from one thread's block into
another's (cross_contacts).  Each holds only what a driver must: the pair's geometry (the
minimum image, the overlap), the reads of the spheres' arrays, and where the forces go.
Which laws act is the ``laws`` argument (laws.kernel_laws): a law the scene does not use is
None there, and numba compiles a pass without its code.

Forces are "on j from i"; the branch vector d points from i to j.  The stress sum collects
F (x) d over contacts; the cell stress is -sum/V (tension positive, TRUBAL's sign).  The
implicit dashpots need each sphere's contacts of the previous step (count_prev; counted into
count_next).
"""
import numba as nb
import numpy as np

from .lanes import (WIDTH, from_tuple, gather, gather_table, lane, lanes_from, sqrt, take,
                    zero_like)
from .laws import (NORMAL, SHEAR, T_FRICTION, T_NORMAL_STIFFNESS, T_SHEAR_STIFFNESS,
                   ContactLaws, carry, clear_pair, in_lanes, pair_law,
                   spring_and_dashpot_forces, touching_before)
from .laws.dashpots import IMPLICIT, implicit_share
from .laws.kinematics import centre_velocity, contact_point_velocity
from .laws.linear import spring_normal_force
from .periodic import branch_vector, minimum_image


# error_model='numpy': no zero-division checks in the hot loop (the step loop checks the stress
# for non-finite values every step instead).  _nrt=False: the drivers allocate nothing, and
# with reference counting numba would count the arrays pair_law takes at every pair.
@nb.njit(cache=True, error_model="numpy", inline="always")
def pair_contact(p, pos, vel, angvel, radius, surface_type, first, second, history, laws,
                 beta, dashpot_mode, mass, count_prev, lengths, shear_step, strain_rate, dt):
    """The contact of listed pair p for one step (a pair between blocks): updates its
    history and returns (state, force on j (3), moment on j (3), moment on i (3), branch
    vector (3), overlap / smaller radius) with state 0 apart, 1 sticking, 2 sliding."""
    i = np.uint64(first[p])
    j = np.uint64(second[p])
    dx, dy, dz = branch_vector(pos, i, j, lengths, shear_step)
    ri = radius[i]
    rj = radius[j]
    d2 = dx * dx + dy * dy + dz * dz
    reach = ri + rj
    if d2 >= reach * reach:
        if touching_before(history, p):
            clear_pair(history, p)
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, dx, dy, dz, 0.0
    dist = np.sqrt(d2)
    inv = 1.0 / dist
    nx, ny, nz = dx * inv, dy * inv, dz * inv
    overlap = reach - dist
    wix, wiy, wiz = angvel[i, 0], angvel[i, 1], angvel[i, 2]
    wjx, wjy, wjz = angvel[j, 0], angvel[j, 1], angvel[j, 2]
    vx, vy, vz = centre_velocity(vel[i, 0], vel[i, 1], vel[i, 2], vel[j, 0], vel[j, 1],
                                 vel[j, 2], dx, dy, dz, strain_rate[0], strain_rate[1],
                                 strain_rate[2], 2.0 * strain_rate[3])
    vx, vy, vz = contact_point_velocity(vx, vy, vz, wix, wiy, wiz, wjx, wjy, wjz, ri, rj,
                                        nx, ny, nz)
    share = 0.0
    if beta > 0.0 and dashpot_mode == IMPLICIT:
        share = implicit_share(count_prev[i], count_prev[j], mass[i], mass[j], dt)
    state, fx, fy, fz, mjx, mjy, mjz, mix, miy, miz = pair_law(
        p, i, j, np.uint64(surface_type[i]), np.uint64(surface_type[j]), history, laws, ri,
        rj, nx, ny, nz, overlap, vx, vy, vz, wix, wiy, wiz, wjx, wjy, wjz, beta, dashpot_mode,
        share, dt)
    return (state, fx, fy, fz, mjx, mjy, mjz, mix, miy, miz, dx, dy, dz,
            overlap / min(ri, rj))


# The stress needs only the symmetric part of sum F (x) d (the step loop takes
# -(S + S^T) / 2V), so the pass keeps six sums, not nine: the diagonal and, off it, the sums of
# both orders (fx dy + fy dx, ...), three registers fewer in the hottest loop.
N_STRESS = 6


@nb.njit(cache=True, inline="always")
def _keep_stress(chunk_sums, c, s00, s11, s22, s01, s02, s12):
    sums = (s00, s11, s22, s01, s02, s12)
    for k in range(N_STRESS):
        chunk_sums[c, k] = sums[k]


@nb.njit(cache=True, inline="always")
def _add_row(force, moment, i, fx, fy, fz, mx, my, mz):
    """Sphere i's sums over its row of the list, added once."""
    sums = (fx, fy, fz, mx, my, mz)
    for k in range(3):
        force[i, k] += sums[k]
        moment[i, k] += sums[3 + k]


@nb.njit(cache=True)
def _reduce_stress(chunk_sums, stress_sum):
    """Add the chunks' stress sums in chunk order (the same order for any split).  The
    off-diagonal sums of both orders go above the diagonal, so -(S + S^T) / 2 is the stress."""
    for c in range(chunk_sums.shape[0]):
        stress_sum[0, 0] += chunk_sums[c, 0]
        stress_sum[1, 1] += chunk_sums[c, 1]
        stress_sum[2, 2] += chunk_sums[c, 2]
        stress_sum[0, 1] += chunk_sums[c, 3]
        stress_sum[0, 2] += chunk_sums[c, 4]
        stress_sum[1, 2] += chunk_sums[c, 5]


@nb.njit(cache=True, error_model="numpy", inline="always")
def lane_contacts(pp, pos, vel, angvel, radius, surface_type, first, second, history, tables,
                  beta, dashpot_mode, mass, count_prev, lengths, shear_step, strain_rate, dt):
    """pair_contact for the lanes.WIDTH listed pairs pp (a tuple) at once, one in each lane of
    a lanes vector, for the laws that run in lanes (laws.in_lanes: the linear springs and the
    dashpots).  Writes no history (keep_lane does): returns (apart, slid, force on j (3),
    moment on j (3), moment on i (3), branch vector (3), overlap, ri, rj, normal force, shear
    force to carry (3)); a lane that is apart holds garbage."""
    ii = take(first, pp)
    jj = take(second, pp)
    dx, dy, dz = minimum_image(gather(pos, jj, 0) - gather(pos, ii, 0),
                               gather(pos, jj, 1) - gather(pos, ii, 1),
                               gather(pos, jj, 2) - gather(pos, ii, 2),
                               lengths[0], lengths[1], lengths[2], shear_step)
    ri = from_tuple(take(radius, ii))
    rj = from_tuple(take(radius, jj))
    d2 = dx * dx + dy * dy + dz * dz
    reach = ri + rj
    apart = d2 >= reach * reach
    dist = sqrt(d2)
    inv = 1.0 / dist
    nx, ny, nz = dx * inv, dy * inv, dz * inv
    overlap = reach - dist
    wix, wiy, wiz = gather(angvel, ii, 0), gather(angvel, ii, 1), gather(angvel, ii, 2)
    wjx, wjy, wjz = gather(angvel, jj, 0), gather(angvel, jj, 1), gather(angvel, jj, 2)
    vx, vy, vz = centre_velocity(gather(vel, ii, 0), gather(vel, ii, 1), gather(vel, ii, 2),
                                 gather(vel, jj, 0), gather(vel, jj, 1), gather(vel, jj, 2),
                                 dx, dy, dz, strain_rate[0], strain_rate[1], strain_rate[2],
                                 2.0 * strain_rate[3])
    vx, vy, vz = contact_point_velocity(vx, vy, vz, wix, wiy, wiz, wjx, wjy, wjz, ri, rj,
                                        nx, ny, nz)
    share = zero_like(dx)
    if beta > 0.0 and dashpot_mode == IMPLICIT:
        share = implicit_share(from_tuple(take(count_prev, ii)),
                               from_tuple(take(count_prev, jj)), from_tuple(take(mass, ii)),
                               from_tuple(take(mass, jj)), dt)
    ti = take(surface_type, ii)
    tj = take(surface_type, jj)
    kn = gather_table(tables, T_NORMAL_STIFFNESS, ti, tj)
    fn = spring_normal_force(kn, overlap)
    slid, fx, fy, fz, cx, cy, cz, sx, sy, sz = spring_and_dashpot_forces(
        kn, gather_table(tables, T_SHEAR_STIFFNESS, ti, tj),
        gather_table(tables, T_FRICTION, ti, tj), fn, nx, ny, nz, vx, vy, vz,
        gather(history, pp, SHEAR), gather(history, pp, SHEAR + 1),
        gather(history, pp, SHEAR + 2), gather(history, pp, NORMAL), beta, dashpot_mode, share,
        dt)
    return (apart, slid, fx, fy, fz, -rj * cx, -rj * cy, -rj * cz, -ri * cx, -ri * cy,
            -ri * cz, dx, dy, dz, overlap, ri, rj, fn, sx, sy, sz)


@nb.njit(cache=True, error_model="numpy", inline="always")
def keep_lane(history, p, k, apart, slid, fn, sx, sy, sz):
    """What pair p, lane k of lane_contacts, carries to the next step (a pair apart forgets
    all); its state: 0 apart, 1 sticking, 2 sliding."""
    if lane(apart, k):
        if touching_before(history, p):
            clear_pair(history, p)
        return 0
    sliding = lane(slid, k)
    carry(history, p, lane(sx, k), lane(sy, k), lane(sz, k), lane(fn, k), sliding)
    return 2 if sliding else 1


@nb.njit(cache=True, error_model="numpy", inline="always")
def _join(run, p, state, own, fx, fy, fz, m_jx, m_jy, m_jz, m_ix, m_iy, m_iz, dx, dy, dz, r,
          first, second, counting, count_next, force, moment, chunk_sums):
    """The serial pass's bookkeeping of listed pair p in list order, whoever computed it
    (state 0: apart): its first sphere's row sums and its chunk's stress in ``run`` (returned
    updated), its second sphere's force and moment when ``own``, the counts."""
    (cur, chunk, fix, fiy, fiz, mix, miy, miz, s00, s11, s22, s01, s02, s12, n_contacts,
     n_sliding, worst) = run
    if first[p] != cur:
        if cur >= 0:
            _add_row(force, moment, cur, fix, fiy, fiz, mix, miy, miz)
            fix = fiy = fiz = mix = miy = miz = 0.0
        cur = first[p]
        if cur // CHUNK != chunk:
            if chunk >= 0:
                _keep_stress(chunk_sums, chunk, s00, s11, s22, s01, s02, s12)
            chunk = cur // CHUNK
            s00 = s11 = s22 = s01 = s02 = s12 = 0.0
    if state != 0:
        n_contacts += 1
        if state == 2:
            n_sliding += 1
        if r > worst:
            worst = r
        i = np.uint64(first[p])
        if counting:
            count_next[i] += 1
        if own:
            j = np.uint64(second[p])
            if counting:
                count_next[j] += 1
            force[j, 0] += fx
            force[j, 1] += fy
            force[j, 2] += fz
            moment[j, 0] += m_jx
            moment[j, 1] += m_jy
            moment[j, 2] += m_jz
        # sphere i's row sums and the chunk's stress, whoever computed the pair
        fix -= fx
        fiy -= fy
        fiz -= fz
        mix += m_ix
        miy += m_iy
        miz += m_iz
        s00 += fx * dx
        s11 += fy * dy
        s22 += fz * dz
        s01 += fx * dy + fy * dx
        s02 += fx * dz + fz * dx
        s12 += fy * dz + fz * dy
    return (cur, chunk, fix, fiy, fiz, mix, miy, miz, s00, s11, s22, s01, s02, s12, n_contacts,
            n_sliding, worst)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _join_cross(run, p, first, second, counting, count_next, force, moment, chunk_sums,
                cross_slot, cross):
    """_join for a pair reaching into another block: computed before this pass, read from
    its row of the buffer."""
    q = np.uint64(cross_slot[p])
    return _join(run, p, int(cross[q, X_STATE]), False, cross[q, 0], cross[q, 1], cross[q, 2],
                 0.0, 0.0, 0.0, cross[q, X_MI], cross[q, X_MI + 1], cross[q, X_MI + 2],
                 cross[q, X_D], cross[q, X_D + 1], cross[q, X_D + 2], cross[q, X_RATIO], first,
                 second, counting, count_next, force, moment, chunk_sums)


@nb.njit(cache=True, error_model="numpy", _nrt=False)
def _rows(p_lo, p_hi, hi, pos, vel, angvel, radius, surface_type, first, second, history,
          laws, beta, dashpot_mode, mass, count_prev, count_next, lengths, shear_step,
          strain_rate, dt, force, moment, chunk_sums, cross_slot, cross):
    """The serial pass over pairs p_lo..p_hi (whole rows of the list).  A pair whose second
    sphere lies at or beyond ``hi`` belongs to another thread's block: its contact was computed
    beforehand into row cross_slot[p] of ``cross`` (contact_pass_blocks), and its second
    sphere got its share there; here it only joins its row's sums.  The stress of each CHUNK of
    first spheres goes to chunk_sums[chunk].

    Where the laws run in lanes (laws.in_lanes), the pairs are computed lanes.WIDTH at a time
    (lane_contacts) and then joined one by one in list order, so the sums are the same.

    Returns (number of contacts, number sliding, largest overlap / smaller radius)."""
    counting = beta > 0.0 and dashpot_mode == IMPLICIT
    # the list runs sphere by sphere (first is sorted): sphere i's sums stay in registers until
    # its pairs end (``run``: the row's sphere and chunk, its force and moment sums, the
    # chunk's stress, the counts), instead of a store and a reload per pair; the stress is
    # summed per CHUNK of first spheres, and the chunks' sums in chunk order afterwards, so that
    # the blocks of several threads give the serial pass's bits.  Unsigned indices spare numba's
    # negative-index test (a range from a variable start keeps it on every array read).
    run = (-1, -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0)
    p = np.uint64(p_lo)
    end = np.uint64(p_hi)
    lanes = in_lanes(laws)
    tables = laws[0]
    # (one loop, so that each pass is inlined once: numba's inliner trips over a second copy)
    while p < end:
        if lanes and p + np.uint64(WIDTH) <= end:
            (apart, slid, fx, fy, fz, m_jx, m_jy, m_jz, m_ix, m_iy, m_iz, dx, dy, dz, overlap,
             ri, rj, fn, sx, sy, sz) = lane_contacts(
                lanes_from(p), pos, vel, angvel, radius, surface_type, first, second, history,
                tables, beta, dashpot_mode, mass, count_prev, lengths, shear_step, strain_rate,
                dt)
            for k in range(WIDTH):
                q = p + np.uint64(k)
                if second[q] >= hi:
                    run = _join_cross(run, q, first, second, counting, count_next, force,
                                      moment, chunk_sums, cross_slot, cross)
                    continue
                state = keep_lane(history, q, k, apart, slid, fn, sx, sy, sz)
                if state == 0:
                    run = _join(run, q, 0, True, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                0.0, 0.0, 0.0, 0.0, first, second, counting, count_next, force,
                                moment, chunk_sums)
                else:
                    run = _join(run, q, state, True, lane(fx, k), lane(fy, k), lane(fz, k),
                                lane(m_jx, k), lane(m_jy, k), lane(m_jz, k), lane(m_ix, k),
                                lane(m_iy, k), lane(m_iz, k), lane(dx, k), lane(dy, k),
                                lane(dz, k), lane(overlap, k) / min(lane(ri, k), lane(rj, k)),
                                first, second, counting, count_next, force, moment, chunk_sums)
            p += np.uint64(WIDTH)
        else:
            if second[p] >= hi:
                run = _join_cross(run, p, first, second, counting, count_next, force, moment,
                                  chunk_sums, cross_slot, cross)
            else:
                (state, fx1, fy1, fz1, m_jx1, m_jy1, m_jz1, m_ix1, m_iy1, m_iz1, dx1, dy1, dz1,
                 r) = pair_contact(p, pos, vel, angvel, radius, surface_type, first, second,
                                   history, laws, beta, dashpot_mode, mass, count_prev,
                                   lengths, shear_step, strain_rate, dt)
                run = _join(run, p, state, True, fx1, fy1, fz1, m_jx1, m_jy1, m_jz1, m_ix1,
                            m_iy1, m_iz1, dx1, dy1, dz1, r, first, second, counting,
                            count_next, force, moment, chunk_sums)
            p += np.uint64(1)
    (cur, chunk, fix, fiy, fiz, mix, miy, miz, s00, s11, s22, s01, s02, s12, n_contacts,
     n_sliding, worst) = run
    if cur >= 0:
        _add_row(force, moment, cur, fix, fiy, fiz, mix, miy, miz)
    if chunk >= 0:
        _keep_stress(chunk_sums, chunk, s00, s11, s22, s01, s02, s12)
    return n_contacts, n_sliding, worst


@nb.njit(cache=True, error_model="numpy")
def contact_pass(pos, vel, angvel, radius, surface_type, first, second, history, laws,
                 beta, dashpot_mode, mass, count_prev, count_next, lengths, shear_step,
                 strain_rate, dt, force, moment, stress_sum):
    """Accumulate contact forces and moments for one step, on one thread.  ``history``: the
    pairs' history (laws.HISTORY_COLUMNS); ``laws``: laws.kernel_laws().

    Returns (number of contacts, number sliding, largest overlap / smaller radius)."""
    n = pos.shape[0]
    chunk_sums = np.zeros(((n + CHUNK - 1) // CHUNK, N_STRESS))
    result = _rows(0, first.shape[0], n, pos, vel, angvel, radius, surface_type, first, second,
                   history, laws, beta, dashpot_mode, mass, count_prev, count_next, lengths,
                   shear_step, strain_rate, dt, force, moment, chunk_sums,
                   np.zeros(0, np.int64), np.zeros((0, N_CROSS)))
    _reduce_stress(chunk_sums, stress_sum)
    return result


# ----- threads --------------------------------------------------------------------------
# Several threads split the spheres into blocks of whole CHUNKs (space order makes a block a
# slab of the cell).  The few pairs whose second sphere lies in a later block are computed
# first, into a buffer; then each block adds those to its own spheres (in list order, which
# puts them before anything of its own block) and runs the serial pass over its rows.  Every
# sum then runs in the serial pass's order, so any number of blocks gives the serial bits.
# 64 spheres: fine enough to cut the blocks evenly (at 3,000 spheres on two threads a 256-sphere
# grain left one block 10% more work than the other)
CHUNK = 64       # spheres per stress sum: fixed, so the grouping never depends on threads
# work of a pair between blocks in the pass of its first sphere's block (read from the buffer
# and joined) and in its second sphere's (added), in units of a pair computed in the pass
W_JOIN, W_INCOMING = 0.4, 0.1
# per pair reaching into a later block: force on j (3), moment on j (3), moment on i (3),
# state, branch vector (3), overlap / smaller radius
X_MJ, X_MI, X_STATE, X_D, X_RATIO = 3, 6, 9, 10, 13
N_CROSS = 14


def _cross(bounds, first, second):
    """Which pairs reach from their first sphere's block into a later block."""
    block = np.searchsorted(bounds, first, side="right") - 1
    return second >= bounds[block + 1]


def block_bounds(start, first, second, blocks):
    """Sphere ranges of ``blocks`` blocks, on multiples of CHUNK, with about the same work in
    each: a block's own pairs to compute, and W_JOIN and W_INCOMING of each pair between blocks
    it joins or adds (those pairs are computed apart, shared out evenly: contact_pass_blocks)."""
    n = start.shape[0] - 1
    edges = np.array([min(n, int(round(k * n / blocks / CHUNK)) * CHUNK)
                      for k in range(blocks)] + [n], np.int64)
    bounds = np.maximum.accumulate(edges)
    if blocks == 1 or n == 0 or first.shape[0] == 0:
        return bounds
    # once more with the work each chunk of spheres has in the block pass: its own pairs, and
    # the pairs between blocks it joins (first sphere) or adds (second sphere)
    cross = _cross(bounds, first, second)
    n_chunks = (n + CHUNK - 1) // CHUNK
    work = (np.bincount(first[~cross] // CHUNK, minlength=n_chunks)
            + W_JOIN * np.bincount(first[cross] // CHUNK, minlength=n_chunks)
            + W_INCOMING * np.bincount(second[cross] // CHUNK, minlength=n_chunks))
    done = np.concatenate([[0.0], np.cumsum(work)])
    cuts = np.searchsorted(done, np.arange(1, blocks) * done[-1] / blocks)
    edges = np.concatenate([[0], np.minimum(cuts * CHUNK, n), [n]]).astype(np.int64)
    return np.maximum.accumulate(edges)


def cross_slots(bounds, start, first, second):
    """(slot, pairs): for each pair its row in the buffer of pairs between blocks (-1 if its
    second sphere lies in its first's block), and those pairs' list indices."""
    cross = _cross(bounds, first, second)
    pairs = np.flatnonzero(cross).astype(np.int64)
    slot = np.full(first.shape[0], -1, np.int64)
    slot[pairs] = np.arange(pairs.shape[0])
    return slot, pairs


# The two phases of one block, called from contact_pass_blocks' parallel loops and from the
# step loop's single parallel loop (stepper._run_blocks).  _nrt=False: pair_contact is inlined
# at numba's IR level, and outside a parallel loop numba then counted references to the dozen
# arrays it passes at every pair (125 ns a pair against 50); neither function allocates.
@nb.njit(cache=True, error_model="numpy", _nrt=False)
def cross_contacts(b, blocks, cross_pairs, cross, pos, vel, angvel, radius, surface_type,
                   first, second, history, laws, beta, dashpot_mode, mass, count_prev, lengths,
                   shear_step, strain_rate, dt):
    """Phase 1, block b's share: the pairs reaching into a later block, computed once and
    kept in ``cross`` for both of their spheres (shared out evenly among the blocks: they all
    belong to the earlier ones)."""
    n_cross = cross_pairs.shape[0]
    per = (n_cross + blocks - 1) // blocks
    q = np.uint64(b * per)
    end = np.uint64(min(n_cross, (b + 1) * per))
    lanes = in_lanes(laws)
    tables = laws[0]
    while q < end:
        if lanes and q + np.uint64(WIDTH) <= end:
            (apart, slid, fx, fy, fz, mjx, mjy, mjz, mix, miy, miz, dx, dy, dz, overlap, ri, rj,
             fn, sx, sy, sz) = lane_contacts(
                take(cross_pairs, lanes_from(q)), pos, vel, angvel, radius, surface_type,
                first, second, history, tables, beta, dashpot_mode, mass, count_prev, lengths,
                shear_step, strain_rate, dt)
            for k in range(WIDTH):
                qk = q + np.uint64(k)
                state = keep_lane(history, np.uint64(cross_pairs[qk]), k, apart, slid, fn, sx,
                                  sy, sz)
                if state == 0:
                    row = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, lane(dx, k),
                           lane(dy, k), lane(dz, k), 0.0)
                else:
                    row = (lane(fx, k), lane(fy, k), lane(fz, k), lane(mjx, k), lane(mjy, k),
                           lane(mjz, k), lane(mix, k), lane(miy, k), lane(miz, k), float(state),
                           lane(dx, k), lane(dy, k), lane(dz, k),
                           lane(overlap, k) / min(lane(ri, k), lane(rj, k)))
                for c in range(N_CROSS):
                    cross[qk, c] = row[c]
            q += np.uint64(WIDTH)
        else:
            p = np.uint64(cross_pairs[q])
            (state1, fx1, fy1, fz1, mjx1, mjy1, mjz1, mix1, miy1, miz1, dx1, dy1, dz1,
             r1) = pair_contact(p, pos, vel, angvel, radius, surface_type, first, second,
                                history, laws, beta, dashpot_mode, mass, count_prev, lengths,
                                shear_step, strain_rate, dt)
            row1 = (fx1, fy1, fz1, mjx1, mjy1, mjz1, mix1, miy1, miz1, float(state1), dx1, dy1,
                    dz1, r1)
            for c in range(N_CROSS):
                cross[q, c] = row1[c]
            q += np.uint64(1)


@nb.njit(cache=True, error_model="numpy", _nrt=False)
def block_rows(b, bounds, start, incoming_start, incoming, cross_slot, cross,
               pos, vel, angvel, radius, surface_type, first, second, history, laws,
               beta, dashpot_mode, mass, count_prev, count_next,
               lengths, shear_step, strain_rate, dt, force, moment, chunk_sums, block_stats):
    """Phase 2, block b: its spheres' shares of the pairs between blocks first (after phase 1
    of every block), then its own rows; its contacts, sliding and worst overlap go to
    block_stats[b]."""
    lo = bounds[b]
    hi = bounds[b + 1]
    own = start[lo]
    for k in range(np.uint64(lo), np.uint64(hi)):
        # (the block clears its own spheres: the step loop leaves that to this pass)
        force[k, :] = 0.0
        moment[k, :] = 0.0
        for t in range(np.uint64(incoming_start[k]), np.uint64(incoming_start[k + 1])):
            p = incoming[t]
            if p >= own:
                break
            q = np.uint64(cross_slot[p])
            if cross[q, X_STATE] == 0.0:
                continue
            force[k, 0] += cross[q, 0]
            force[k, 1] += cross[q, 1]
            force[k, 2] += cross[q, 2]
            moment[k, 0] += cross[q, X_MJ]
            moment[k, 1] += cross[q, X_MJ + 1]
            moment[k, 2] += cross[q, X_MJ + 2]
            if beta > 0.0 and dashpot_mode == IMPLICIT:
                count_next[k] += 1
    n_c, n_s, worst = _rows(own, start[hi], hi, pos, vel, angvel, radius, surface_type,
                            first, second, history, laws, beta, dashpot_mode, mass, count_prev,
                            count_next, lengths, shear_step, strain_rate, dt, force, moment,
                            chunk_sums, cross_slot, cross)
    block_stats[b, 0] = n_c
    block_stats[b, 1] = n_s
    block_stats[b, 2] = worst


@nb.njit(cache=True)
def block_totals(block_stats):
    """The blocks' (contacts, sliding, worst overlap) together."""
    n_c = 0
    n_s = 0
    worst = 0.0
    for b in range(block_stats.shape[0]):
        n_c += int(block_stats[b, 0])
        n_s += int(block_stats[b, 1])
        worst = max(worst, block_stats[b, 2])
    return n_c, n_s, worst


@nb.njit(cache=True, error_model="numpy", parallel=True)
def contact_pass_blocks(bounds, start, incoming_start, incoming, cross_slot, cross_pairs, cross,
                        pos, vel, angvel, radius, surface_type, first, second, history, laws,
                        beta, dashpot_mode, mass, count_prev, count_next, lengths, shear_step,
                        strain_rate, dt, force, moment, stress_sum, chunk_sums, block_stats):
    """contact_pass over the blocks ``bounds`` (block_bounds) in parallel, with its bits; it
    sets force and moment (contact_pass adds to them).
    ``incoming``: the pairs of each sphere as second sphere, in list order
    (neighbors.reverse_index); ``cross_slot``, ``cross_pairs``: from cross_slots for these
    bounds; ``cross``: their buffer.  Returns what contact_pass returns."""
    blocks = bounds.shape[0] - 1
    # (numba's parallel loops cannot take a tuple within a tuple: laws is unpacked outside
    # them and packed again inside)
    tables, hertz_arrays, roll = laws
    for b in nb.prange(blocks):
        cross_contacts(b, blocks, cross_pairs, cross, pos, vel, angvel, radius, surface_type,
                       first, second, history, ContactLaws(tables, hertz_arrays, roll), beta,
                       dashpot_mode, mass, count_prev, lengths, shear_step, strain_rate, dt)
    for b in nb.prange(blocks):
        block_rows(b, bounds, start, incoming_start, incoming, cross_slot, cross,
                   pos, vel, angvel, radius, surface_type, first, second, history,
                   ContactLaws(tables, hertz_arrays, roll),
                   beta, dashpot_mode, mass, count_prev, count_next, lengths, shear_step,
                   strain_rate, dt, force, moment, chunk_sums, block_stats)
    _reduce_stress(chunk_sums, stress_sum)
    return block_totals(block_stats)
