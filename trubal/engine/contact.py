"""The contact pass: the drivers that run the contact laws (laws/) over the pair list.

One driver, pair_chunks, runs the laws over chunks of the list: laws.pair_law one pair at
a time (pair_contact), or four at a time in vector lanes (lane_contacts) where the laws allow.
It holds only what a driver must: the pair's geometry (the minimum image, the overlap), the
reads of the spheres' arrays, the tallies, and where the forces go (both spheres at once on
one thread; a row per pair for the threads' sphere sums).
Which laws act is the ``laws`` argument (laws.kernel_laws): a law the scene does not use is
None there, and numba compiles a pass without its code.

Forces are "on j from i"; the branch vector d points from i to j.  The stress sum collects
F (x) d over contacts; the cell stress is -sum/V (tension positive, TRUBAL's sign).  The
implicit dashpots need each sphere's contacts of the previous step (count_prev; counted into
count_next).
"""
import numba as nb
import numpy as np

from .lanes import (WIDTH, from_tuple, gather, gather_table, lane, lanes_below, lanes_upto,
                    sel, sqrt, take, zero_like, zeros)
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
    """The contact of listed pair p for one step, alone (lane_contacts: four at once):
    updates its history and returns (state, force on j (3), moment on j (3), moment on i (3),
    branch vector (3), overlap / smaller radius) with state 0 apart, 1 sticking, 2 sliding."""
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


@nb.njit(cache=True, inline="always")
def lane_pairs(pp, pos, radius, first, second, lengths, shear_step):
    """The lanes.WIDTH listed pairs pp (a tuple) in lanes: their spheres (two index tuples),
    the branch vector from i to the nearest image of j (3), both radii and the squared
    distance."""
    ii = take(first, pp)
    jj = take(second, pp)
    dx, dy, dz = minimum_image(gather(pos, jj, 0) - gather(pos, ii, 0),
                               gather(pos, jj, 1) - gather(pos, ii, 1),
                               gather(pos, jj, 2) - gather(pos, ii, 2),
                               lengths[0], lengths[1], lengths[2], shear_step)
    ri = from_tuple(take(radius, ii))
    rj = from_tuple(take(radius, jj))
    return ii, jj, dx, dy, dz, ri, rj, dx * dx + dy * dy + dz * dz


@nb.njit(cache=True, error_model="numpy", inline="always")
def lane_contacts(pp, pos, vel, angvel, radius, surface_type, first, second, history, tables,
                  beta, dashpot_mode, mass, count_prev, lengths, shear_step, strain_rate, dt):
    """pair_contact for the lanes.WIDTH listed pairs pp (a tuple) at once, one in each lane of
    a lanes vector, for the laws that run in lanes (laws.in_lanes: the linear springs and the
    dashpots).  Writes no history (keep_lane does): returns (apart, slid, force on j (3),
    moment on j (3), moment on i (3), branch vector (3), overlap, ri, rj, normal force, shear
    force to carry (3)); a lane that is apart holds garbage."""
    ii, jj, dx, dy, dz, ri, rj, d2 = lane_pairs(pp, pos, radius, first, second, lengths,
                                                shear_step)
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


# ----- the pass over the list -------------------------------------------------------------
# The list is sorted by first sphere (start[i]..start[i + 1] are sphere i's pairs), and cut into
# pair chunks by first sphere: pair chunk c holds the pairs of the spheres of chunk c (CHUNK
# spheres, the chunks motion moves by), fixed by the list alone.  Each pair chunk is computed by
# one thread, WIDTH pairs at a time (the lanes start on the chunk's first pair), and its tallies
# -- the stress sum F (x) d, the contacts, those sliding, the largest overlap -- are kept per
# chunk and lane; the chunks' tallies are then added in chunk and lane order.  So the tallies
# never depend on how the chunks are shared out among threads.
CHUNK = 64      # spheres per pair chunk, and per kinetic-energy sum in motion
# The stress needs only the symmetric part of sum F (x) d (the step loop takes
# -(S + S^T) / 2V): six sums, the diagonal and, off it, the sums of both orders (fx dy + fy dx).
N_STRESS = 6
T_CONTACTS, T_SLIDING, T_WORST = N_STRESS, N_STRESS + 1, N_STRESS + 2
N_TALLY = N_STRESS + 3
# The spheres' sums.  A sphere's force (and moment) is its incoming sum, over the pairs in
# which it is the second sphere, in list order, plus its outgoing sum, over its own pairs, in
# list order, each added from zero.  A pair's second sphere lies after its first, so every
# incoming pair of a sphere lies in an earlier pair chunk or earlier in its own: one thread
# adds each pair's share to its second sphere as it goes, keeps the chunk's outgoing sums
# apart (``outgoing``), and adds them onto its spheres at the chunk's end.  The threads' pass
# keeps each pair's share of its second sphere in a row of ``results`` and sets each sphere's
# force to its outgoing sum; sphere_sums then adds each sphere's incoming rows, in the same
# order, in front of it: the same bits.
R_MOMENT_J = 3       # a row: the force on j (3), the moment on j (3),
R_TOUCHING = 6       # and, where the contacts are counted (the implicit dashpots), 1.0 or 0.0
N_RESULT = 6         # columns without the count (result_columns)


def result_columns(counting):
    """The columns of the threads' ``results`` rows: R_TOUCHING too when counting."""
    return N_RESULT + 1 if counting else N_RESULT


@nb.njit(cache=True, inline="always")
def stress_terms(fx, fy, fz, dx, dy, dz):
    """A contact's terms of the N_STRESS sums of F (x) d (floats, or lanes vectors)."""
    return (fx * dx, fy * dy, fz * dz, fx * dy + fy * dx, fx * dz + fz * dx, fy * dz + fz * dy)


@nb.njit(cache=True)
def tally_shape(n_spheres):
    """The shape of the pair chunks' tallies of a list over n_spheres."""
    return ((n_spheres + CHUNK - 1) // CHUNK, N_TALLY, WIDTH)


@nb.njit(cache=True, inline="always")
def chunk_pairs(c, start):
    """The listed pairs lo..hi - 1 of pair chunk c, and its spheres s_lo..s_hi - 1."""
    n = np.uint64(start.shape[0] - 1)
    s_lo = c * np.uint64(CHUNK)
    s_hi = min(n, s_lo + np.uint64(CHUNK))
    return np.uint64(start[s_lo]), np.uint64(start[s_hi]), s_lo, s_hi


@nb.njit(cache=True, inline="always")
def add_pair_force(force, i, j, fx, fy, fz):
    """(fx, fy, fz) onto sphere j, and its opposite onto i."""
    force[j, 0] += fx
    force[j, 1] += fy
    force[j, 2] += fz
    force[i, 0] -= fx
    force[i, 1] -= fy
    force[i, 2] -= fz


@nb.njit(cache=True, inline="always")
def add_row(a, i, x, y, z):
    """(x, y, z) onto row i of a."""
    a[i, 0] += x
    a[i, 1] += y
    a[i, 2] += z


N_OUTGOING = 6   # a sphere's outgoing sums: force, moment


@nb.njit(cache=True, inline="always")
def _add_outgoing(outgoing, r, fx, fy, fz, mx, my, mz):
    """A pair's share of its first sphere, row r of the chunk's ``outgoing`` sums: -f, and its
    moment on that sphere."""
    outgoing[r, 0] -= fx
    outgoing[r, 1] -= fy
    outgoing[r, 2] -= fz
    outgoing[r, 3] += mx
    outgoing[r, 4] += my
    outgoing[r, 5] += mz


@nb.njit(cache=True, error_model="numpy", inline="always")
def _share(q, i, j, fx, fy, fz, mjx, mjy, mjz, touched, counting, count_next, force, moment,
           results):
    """Pair q's share of its second sphere j (+0 for a pair apart): added to it (``results``
    None), or kept in its row of ``results``; and its contact counted for its first, i."""
    if results is None:
        add_row(force, j, fx, fy, fz)
        add_row(moment, j, mjx, mjy, mjz)
        if counting:
            count_next[j] += int(touched)
    else:
        results[q, 0] = fx
        results[q, 1] = fy
        results[q, 2] = fz
        results[q, R_MOMENT_J] = mjx
        results[q, R_MOMENT_J + 1] = mjy
        results[q, R_MOMENT_J + 2] = mjz
        if counting:
            results[q, R_TOUCHING] = touched
    if counting:
        count_next[i] += int(touched)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _keep_lanes(p, hi, s_lo, first, second, history, apart, slid, fn, sx, sy, sz, tx, ty, tz,
                ax, ay, az, bx, by, bz, touched, counting, count_next, force, moment, results,
                outgoing):
    """What lane_contacts gave pairs p.. (below hi) carry and share: each pair's history,
    its share of its second sphere (_share) and of its first (_add_outgoing)."""
    for k in range(WIDTH):
        q = p + np.uint64(k)
        if q >= hi:
            break
        keep_lane(history, q, k, apart, slid, fn, sx, sy, sz)
        i = np.uint64(first[q])
        kx, ky, kz = lane(tx, k), lane(ty, k), lane(tz, k)
        _add_outgoing(outgoing, i - s_lo, kx, ky, kz, lane(bx, k), lane(by, k), lane(bz, k))
        _share(q, i, np.uint64(second[q]), kx, ky, kz, lane(ax, k), lane(ay, k), lane(az, k),
               lane(touched, k), counting, count_next, force, moment, results)


@nb.njit(cache=True, error_model="numpy", _nrt=False)
def pair_chunks(c_lo, c_hi, pos, vel, angvel, radius, surface_type, start, first, second,
                history, laws, beta, dashpot_mode, mass, count_prev, count_next, lengths,
                shear_step, strain_rate, dt, force, moment, results, tally, outgoing):
    """The contacts of the pairs of pair chunks c_lo..c_hi - 1 for one step: each pair's
    history updated, its share of its second sphere added (``results`` None) or kept in its
    row, and each sphere's outgoing sum added to it (``results`` None) or set in place; each
    chunk's tallies in tally[chunk] (per lane; tally_shape); ``outgoing``: (CHUNK, N_OUTGOING)
    scratch, the calling thread's own.  Where the laws run in lanes (laws.in_lanes) the pairs
    are computed lanes.WIDTH at a time (lane_contacts)."""
    counting = beta > 0.0 and dashpot_mode == IMPLICIT
    lanes = in_lanes(laws)
    tables = laws[0]
    # (unsigned indices spare numba's negative-index test on every array read)
    for c in range(np.uint64(c_lo), np.uint64(c_hi)):
        lo, hi, s_lo, s_hi = chunk_pairs(c, start)
        for r in range(s_hi - s_lo):
            for a in range(N_OUTGOING):
                outgoing[r, a] = 0.0
            if counting and results is not None:
                count_next[s_lo + r] = 0
        if lanes:
            s00 = s11 = s22 = s01 = s02 = s12 = worst = n_c = n_s = zeros()
            p = lo
            while p < hi:
                (apart, slid, fx, fy, fz, mjx, mjy, mjz, mix, miy, miz, dx, dy, dz, overlap,
                 ri, rj, fn, sx, sy, sz) = lane_contacts(
                    lanes_upto(p, hi - np.uint64(1)), pos, vel, angvel, radius, surface_type,
                    first, second, history, tables, beta, dashpot_mode, mass, count_prev,
                    lengths, shear_step, strain_rate, dt)
                touch = lanes_below(p, hi) & ~apart
                # (a lane apart or past the end adds +0 to the tallies: a sum from +0 is never
                # -0, so adding +0 or -0 leaves it as it is)
                tx = sel(touch, fx, 0.0)
                ty = sel(touch, fy, 0.0)
                tz = sel(touch, fz, 0.0)
                e00, e11, e22, e01, e02, e12 = stress_terms(tx, ty, tz, dx, dy, dz)
                s00 += e00
                s11 += e11
                s22 += e22
                s01 += e01
                s02 += e02
                s12 += e12
                touched = sel(touch, 1.0, 0.0)
                n_c += touched
                n_s += sel(touch & slid, 1.0, 0.0)
                ratio = overlap / sel(rj < ri, rj, ri)
                worst = sel(touch & (ratio > worst), ratio, worst)
                # what each lane shares out, zeros for a lane apart or past the end: every
                # lane is added or kept, with no branch on whether its pair touches (which
                # listed pairs do not is random); adding +0 to a sum from +0 changes no bit
                ax, ay, az = sel(touch, mjx, 0.0), sel(touch, mjy, 0.0), sel(touch, mjz, 0.0)
                bx, by, bz = sel(touch, mix, 0.0), sel(touch, miy, 0.0), sel(touch, miz, 0.0)
                # (the loop is written twice, counting and not: a test on `counting` inside
                # it made the whole pass slower; docs/performance.md)
                if counting:
                    _keep_lanes(p, hi, s_lo, first, second, history, apart, slid, fn, sx, sy,
                                sz, tx, ty, tz, ax, ay, az, bx, by, bz, touched, True,
                                count_next, force, moment, results, outgoing)
                else:
                    _keep_lanes(p, hi, s_lo, first, second, history, apart, slid, fn, sx, sy,
                                sz, tx, ty, tz, ax, ay, az, bx, by, bz, touched, False,
                                count_next, force, moment, results, outgoing)
                p += np.uint64(WIDTH)
            sums = (s00, s11, s22, s01, s02, s12, n_c, n_s, worst)
            for t in range(N_TALLY):
                for k in range(WIDTH):
                    tally[c, t, k] = lane(sums[t], k)
        else:
            for t in range(N_TALLY):
                for k in range(WIDTH):
                    tally[c, t, k] = 0.0
            for p in range(lo, hi):
                (state, fx1, fy1, fz1, mjx1, mjy1, mjz1, mix1, miy1, miz1, dx1, dy1, dz1,
                 r) = pair_contact(p, pos, vel, angvel, radius, surface_type, first, second,
                                   history, laws, beta, dashpot_mode, mass, count_prev,
                                   lengths, shear_step, strain_rate, dt)
                if state != 0:
                    # the tallies of the lane this pair would have had
                    k = (p - lo) % np.uint64(WIDTH)
                    terms = stress_terms(fx1, fy1, fz1, dx1, dy1, dz1)
                    for t in range(N_STRESS):
                        tally[c, t, k] += terms[t]
                    tally[c, T_CONTACTS, k] += 1.0
                    if state == 2:
                        tally[c, T_SLIDING, k] += 1.0
                    if r > tally[c, T_WORST, k]:
                        tally[c, T_WORST, k] = r
                # (a pair apart: pair_contact's zeros)
                i = np.uint64(first[p])
                _add_outgoing(outgoing, i - s_lo, fx1, fy1, fz1, mix1, miy1, miz1)
                _share(p, i, np.uint64(second[p]), fx1, fy1, fz1, mjx1, mjy1, mjz1,
                       1.0 if state != 0 else 0.0, counting, count_next, force, moment,
                       results)
        # the chunk's spheres' outgoing sums: added to their incoming sums, which are whole
        # now (every incoming pair of a sphere lies before its own), or kept in place for
        # sphere_sums to add the incoming in front
        for r in range(s_hi - s_lo):
            i = s_lo + r
            if results is None:
                for a in range(3):
                    force[i, a] += outgoing[r, a]
                    moment[i, a] += outgoing[r, 3 + a]
            else:
                for a in range(3):
                    force[i, a] = outgoing[r, a]
                    moment[i, a] = outgoing[r, 3 + a]


@nb.njit(cache=True)
def tally_totals(tally, stress_sum):
    """Add the chunks' tallies in chunk and lane order into stress_sum (the off-diagonal sums
    of both orders above the diagonal, so -(S + S^T) / 2 is the stress); returns (contacts,
    sliding, largest overlap / smaller radius)."""
    n_c = 0.0
    n_s = 0.0
    worst = 0.0
    for c in range(tally.shape[0]):
        for k in range(WIDTH):
            stress_sum[0, 0] += tally[c, 0, k]
            stress_sum[1, 1] += tally[c, 1, k]
            stress_sum[2, 2] += tally[c, 2, k]
            stress_sum[0, 1] += tally[c, 3, k]
            stress_sum[0, 2] += tally[c, 4, k]
            stress_sum[1, 2] += tally[c, 5, k]
            n_c += tally[c, T_CONTACTS, k]
            n_s += tally[c, T_SLIDING, k]
            if tally[c, T_WORST, k] > worst:
                worst = tally[c, T_WORST, k]
    return int(n_c), int(n_s), worst


@nb.njit(cache=True, error_model="numpy")
def contact_pass(pos, vel, angvel, radius, surface_type, start, first, second, history, laws,
                 beta, dashpot_mode, mass, count_prev, count_next, lengths, shear_step,
                 strain_rate, dt, force, moment, stress_sum):
    """Accumulate contact forces and moments for one step, on one thread.  ``start``,
    ``first``, ``second``: the pair list, sorted by first sphere (neighbors); ``history``: the
    pairs' history (laws.HISTORY_COLUMNS); ``laws``: laws.kernel_laws().

    Returns (number of contacts, number sliding, largest overlap / smaller radius)."""
    tally = np.zeros(tally_shape(start.shape[0] - 1))
    pair_chunks(0, tally.shape[0], pos, vel, angvel, radius, surface_type, start, first,
                second, history, laws, beta, dashpot_mode, mass, count_prev, count_next,
                lengths, shear_step, strain_rate, dt, force, moment, None, tally,
                np.empty((CHUNK, N_OUTGOING)))
    return tally_totals(tally, stress_sum)


# ----- threads --------------------------------------------------------------------------
# Several threads share the pair chunks (pair_chunks: each pair's share of its second sphere
# into its row of ``results``), then add the incoming rows of the spheres (sphere_sums) chunk
# by chunk: contact_pass_blocks gives each thread an even share of both (chunk_share,
# block_bounds); stepper._run_blocks starts each thread on those shares and lets it take what
# is left of another's.


def block_bounds(n, blocks):
    """Sphere ranges of ``blocks`` blocks, on multiples of CHUNK, as even as they can be."""
    edges = [min(n, int(round(k * n / blocks / CHUNK)) * CHUNK) for k in range(blocks)]
    return np.maximum.accumulate(np.array(edges + [n], np.int64))


@nb.njit(cache=True, inline="always")
def chunk_share(b, blocks, n_chunks):
    """The pair chunks thread b of ``blocks`` computes."""
    return b * n_chunks // blocks, (b + 1) * n_chunks // blocks


@nb.njit(cache=True, error_model="numpy", _nrt=False)
def sphere_sums(lo, hi, incoming_start, incoming, results, counting, count_next, force,
                moment):
    """The force and moment of spheres lo..hi - 1: their incoming sums, from the rows of
    ``results`` of the pairs in which each is the second sphere, in list order, added in front
    of the outgoing sums pair_chunks left in force and moment.  With ``counting``, count_next
    gets their incoming contacts too."""
    for i in range(np.uint64(lo), np.uint64(hi)):
        fx = fy = fz = mx = my = mz = 0.0
        touching = 0.0
        for t in range(np.uint64(incoming_start[i]), np.uint64(incoming_start[i + 1])):
            p = np.uint64(incoming[t])
            fx += results[p, 0]
            fy += results[p, 1]
            fz += results[p, 2]
            mx += results[p, R_MOMENT_J]
            my += results[p, R_MOMENT_J + 1]
            mz += results[p, R_MOMENT_J + 2]
            if counting:
                touching += results[p, R_TOUCHING]
        force[i, 0] = fx + force[i, 0]
        force[i, 1] = fy + force[i, 1]
        force[i, 2] = fz + force[i, 2]
        moment[i, 0] = mx + moment[i, 0]
        moment[i, 1] = my + moment[i, 1]
        moment[i, 2] = mz + moment[i, 2]
        if counting:
            count_next[i] += int(touching)


@nb.njit(cache=True, error_model="numpy", parallel=True)
def contact_pass_blocks(bounds, incoming_start, incoming, results, tally,
                        pos, vel, angvel, radius, surface_type, start, first, second, history,
                        laws, beta, dashpot_mode, mass, count_prev, count_next, lengths,
                        shear_step, strain_rate, dt, force, moment, stress_sum):
    """contact_pass on a thread per block of ``bounds`` (block_bounds), with its bits; it sets
    force and moment (contact_pass adds to them).  ``incoming``: the pairs of each sphere as
    second sphere, in list order (neighbors.reverse_index); ``results``: (pairs,
    result_columns) scratch; ``tally``: tally_shape scratch.  Returns what contact_pass
    returns."""
    blocks = bounds.shape[0] - 1
    counting = beta > 0.0 and dashpot_mode == IMPLICIT
    # (numba's parallel loops cannot take a tuple within a tuple: laws is unpacked outside
    # them and packed again inside)
    tables, hertz_arrays, roll = laws
    outgoing = np.empty((blocks, CHUNK, N_OUTGOING))
    for b in nb.prange(blocks):
        c_lo, c_hi = chunk_share(b, blocks, tally.shape[0])
        pair_chunks(c_lo, c_hi, pos, vel, angvel, radius, surface_type, start, first, second,
                    history, ContactLaws(tables, hertz_arrays, roll), beta, dashpot_mode, mass,
                    count_prev, count_next, lengths, shear_step, strain_rate, dt, force,
                    moment, results, tally, outgoing[b])
    for b in nb.prange(blocks):
        sphere_sums(bounds[b], bounds[b + 1], incoming_start, incoming, results, counting,
                    count_next, force, moment)
    return tally_totals(tally, stress_sum)
