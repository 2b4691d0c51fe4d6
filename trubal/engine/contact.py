"""The contact pass: the drivers that run the contact laws (laws/) over the pair list.

One driver, segment_pairs, runs the laws over a segment's pairs: laws.pair_law one pair at
a time (pair_contact), or four at a time in vector lanes (lane_contacts) where the laws allow.
It holds only what a driver must: the pair's geometry (the minimum image, the overlap), the
reads of the spheres' arrays, the tallies, and where the forces go (both spheres at once
within a segment; a row per pair reaching into a later segment, for sphere_sums).
Which laws act is the ``laws`` argument (laws.kernel_laws): a law the scene does not use is
None there, and numba compiles a pass without its code.

Forces are "on j from i"; the branch vector d points from i to j.  The stress sum collects
F (x) d over contacts; the cell stress is -sum/V (tension positive, TRUBAL's sign).  The
implicit dashpots need each sphere's contacts of the previous step (count_prev; counted into
count_next).  A scene without them passes None for both, and numba compiles the passes without
any counting (contact_share, count_contact, clear_count: the counts' branches slowed the pass
even untaken; docs/performance.md).
"""
import numba as nb
import numpy as np
from numba.core import types
from numba.extending import overload

from .lanes import (WIDTH, from_tuple, gather, gather_table, lane, lanes_below, lanes_upto,
                    sel, sqrt, take, zeros)
from .laws import (NORMAL, SHEAR, T_FRICTION, T_NORMAL_STIFFNESS, T_SHEAR_STIFFNESS,
                   ContactLaws, carry, clear_pair, in_lanes, pair_law,
                   spring_and_dashpot_forces, touching_before)
from .laws.dashpots import implicit_share
from .laws.kinematics import centre_velocity, contact_point_velocity
from .laws.linear import spring_normal_force
from .periodic import branch_vector, minimum_image
from .records import BlockBuffers


# ----- the implicit dashpots' contact counts: None when the scene has none ------------------
# (overloads numba compiles apart, which LLVM inlines: with inline="always", numba's own
# inlining of them into pair_contact gave wrong numbers, Hertz's normal forces all zero;
# tests/test_threads.py)
def contact_share(count_prev, i, j, mass, dt):
    """The implicit dashpots' share (dashpots.implicit_share) of pair (i, j), or of the lanes'
    pairs (i, j index tuples); 0 without counts."""
    raise NotImplementedError("compiled code only")


@overload(contact_share)
def _contact_share(count_prev, i, j, mass, dt):
    in_lanes = isinstance(i, types.UniTuple)
    if isinstance(count_prev, types.NoneType):
        if in_lanes:
            return lambda count_prev, i, j, mass, dt: zeros()
        return lambda count_prev, i, j, mass, dt: 0.0
    if in_lanes:
        return lambda count_prev, i, j, mass, dt: implicit_share(
            from_tuple(take(count_prev, i)), from_tuple(take(count_prev, j)),
            from_tuple(take(mass, i)), from_tuple(take(mass, j)), dt)
    return lambda count_prev, i, j, mass, dt: implicit_share(count_prev[i], count_prev[j],
                                                             mass[i], mass[j], dt)


def count_contact(count_next, i, touched):
    """Count a contact (touched: 1 or 0) of sphere i; nothing without counts."""
    raise NotImplementedError("compiled code only")


@overload(count_contact)
def _count_contact(count_next, i, touched):
    if isinstance(count_next, types.NoneType):
        return lambda count_next, i, touched: None

    def add(count_next, i, touched):
        count_next[i] += int(touched)
    return add


def clear_count(count_next, i):
    """Sphere i's count from zero; nothing without counts."""
    raise NotImplementedError("compiled code only")


@overload(clear_count)
def _clear_count(count_next, i):
    if isinstance(count_next, types.NoneType):
        return lambda count_next, i: None

    def clear(count_next, i):
        count_next[i] = 0
    return clear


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
    share = contact_share(count_prev, i, j, mass, dt)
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
    dashpots).  Writes no history (_keep_pair does): returns (apart, slid, force on j (3),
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
    share = contact_share(count_prev, ii, jj, mass, dt)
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


# ----- the pass over the list -------------------------------------------------------------
# The list is sorted by first sphere (start[i]..start[i + 1] are sphere i's pairs), and a
# pair's second sphere lies after its first.  The spheres are cut into segments
# (segment_bounds: runs of whole CHUNKs, as many as the number of spheres says, cut where
# the list's pairs are shared evenly): one
# thread computes all the pairs of a segment's spheres, in list order.  A sphere's force (and
# moment) is the sum of two sums, each from zero and in list order:
#   its cross sum, over the pairs in which it is the second sphere and the first lies in an
#   earlier segment, plus
#   its own sum, over the other pairs it is in (those with an earlier sphere of its segment,
#   then its own pairs).
# The pass adds each pair's share to both its spheres at once, as they come, where both lie in
# the segment; a cross pair's share of its second sphere goes to a row of ``results`` (the
# cross pairs' rows follow one another in list order: cross_rows), which sphere_sums adds in
# front of the sphere's own sum.  In space order the segments are slabs of the cell, so
# cross pairs are the fewer (a segment's last layer of spheres and its wrap across the cell).
# Pair chunks, CHUNK spheres' pairs, keep the tallies -- the stress sum F (x) d, the contacts,
# those sliding, the largest overlap -- per chunk and lane, WIDTH pairs at a time (the lanes
# start on the chunk's first pair); the chunks' tallies are then added in chunk and lane order.
# So no number depends on how many threads share the segments.
CHUNK = 64           # spheres per pair chunk, and per kinetic-energy sum in motion
SEGMENT_MIN = 500    # spheres a segment has (about) at least, where there are two or more
MAX_SEGMENTS = 8     # (a power of two: a machine's 1, 2, 4 or 8 threads share them evenly)
# The stress needs only the symmetric part of sum F (x) d (the step loop takes
# -(S + S^T) / 2V): six sums, the diagonal and, off it, the sums of both orders (fx dy + fy dx).
N_STRESS = 6
T_CONTACTS, T_SLIDING, T_WORST = N_STRESS, N_STRESS + 1, N_STRESS + 2
N_TALLY = N_STRESS + 3
R_MOMENT_J = 3       # a cross pair's row: the force on j (3), the moment on j (3),
R_TOUCHING = 6       # and, where the contacts are counted (the implicit dashpots), 1.0 or 0.0
N_RESULT = 6         # columns without the count (result_columns)


@nb.njit(cache=True)
def result_columns(counting):
    """The columns of the cross pairs' ``results`` rows: R_TOUCHING too when counting."""
    return N_RESULT + 1 if counting else N_RESULT


@nb.njit(cache=True)
def block_bounds(n, blocks):
    """Sphere ranges of ``blocks`` blocks, on multiples of CHUNK, as even as they can be
    (each edge k n / blocks rounded to the nearest CHUNK, halves up)."""
    edges = np.empty(blocks + 1, np.int64)
    for k in range(blocks):
        edges[k] = min(n, (2 * k * n + blocks * CHUNK) // (2 * blocks * CHUNK) * CHUNK)
    edges[blocks] = n
    for k in range(1, blocks + 1):
        edges[k] = max(edges[k], edges[k - 1])
    return edges


@nb.njit(cache=True)
def segment_count(n):
    """How many segments n spheres are cut into: the largest power of two up to MAX_SEGMENTS
    that would leave each SEGMENT_MIN spheres or more if the spheres were shared evenly; one
    below 2 SEGMENT_MIN."""
    k = 1
    while 2 * k <= MAX_SEGMENTS and n >= 2 * k * SEGMENT_MIN:
        k *= 2
    return k


@nb.njit(cache=True)
def segment_bounds(start):
    """The segments of the list ``start`` (sphere i's pairs are start[i]..start[i + 1] - 1):
    segment g is spheres bounds[g]..bounds[g + 1] - 1, segment_count of them, cut on whole
    CHUNKs where the pairs are shared most evenly (each edge the CHUNK edge nearest to
    g / count of the pairs, the first of two as near).  By pairs, not spheres: the first
    segment lists its pairs across the cell's wrap too, and the last none, so even counts
    of spheres left the first about a third more pairs than the last, and the thread that
    had it kept the other waiting.  A function of the list alone (never of the thread
    count), like every number the segments decide."""
    n = start.shape[0] - 1
    count = segment_count(n)
    total = start[n]
    if count == 1 or total == 0:
        return block_bounds(n, count)
    edges = np.zeros(count + 1, np.int64)
    edges[count] = n
    chunks = (n + CHUNK - 1) // CHUNK
    c = 0
    for g in range(1, count):
        target = g * total / count
        # the CHUNK edge c CHUNK (c < chunks) whose start is nearest to target
        while c + 1 < chunks and start[(c + 1) * CHUNK] <= target:
            c += 1
        best = c
        if c + 1 < chunks and target - start[c * CHUNK] > start[(c + 1) * CHUNK] - target:
            best = c + 1
        edges[g] = max(best * CHUNK, edges[g - 1])
    return edges


@nb.njit(cache=True)
def cross_rows(n, first, second, segments):
    """Where the cross pairs' shares are kept: (rows_before, incoming_start, incoming), the
    number of cross pairs before each segment's (and all of them, last), and each sphere's
    rows, in list order (CSR: sphere i's are incoming[incoming_start[i]:incoming_start[i + 1]]).
    The rows are numbered in list order."""
    parts = segments.shape[0] - 1
    rows_before = np.zeros(parts + 1, np.int64)
    incoming_start = np.zeros(n + 1, np.int64)
    # a cross pair reaches from its first sphere's segment g into a later one
    cross = np.zeros(first.shape[0], np.bool_)
    g = 0
    for p in range(first.shape[0]):      # (first is sorted)
        while first[p] >= segments[g + 1]:
            g += 1
        cross[p] = second[p] >= segments[g + 1]
        if cross[p]:
            rows_before[g + 1] += 1
            incoming_start[second[p] + 1] += 1
    for k in range(parts):
        rows_before[k + 1] += rows_before[k]
    for k in range(n):
        incoming_start[k + 1] += incoming_start[k]
    fill = incoming_start[:-1].copy()
    incoming = np.empty(incoming_start[n], np.int64)
    row = 0
    for p in range(first.shape[0]):
        if cross[p]:
            k = second[p]
            incoming[fill[k]] = row
            fill[k] += 1
            row += 1
    return rows_before, incoming_start, incoming


def block_buffers(start, first, second, blocks, columns):
    """The threads' records.BlockBuffers for a list (``start``, ``first``, ``second``) and
    ``blocks`` sphere blocks: its segments, their cross rows, and scratch for rows of
    ``columns`` (result_columns), the pair chunks' tallies and motion's chunks.  Made once
    per list, as a run makes them at each rebuild."""
    n = start.shape[0] - 1
    segments = segment_bounds(start)
    rows_before, incoming_start, incoming = cross_rows(n, first, second, segments)
    return BlockBuffers(block_bounds(n, blocks), start, incoming_start, incoming,
                        np.zeros((incoming.shape[0], columns)), np.zeros(tally_shape(n)),
                        np.zeros(((n + CHUNK - 1) // CHUNK, 2)), segments, rows_before)


@nb.njit(cache=True, inline="always")
def stress_terms(fx, fy, fz, dx, dy, dz):
    """A contact's terms of the N_STRESS sums of F (x) d (floats, or lanes vectors)."""
    return (fx * dx, fy * dy, fz * dz, fx * dy + fy * dx, fx * dz + fz * dx, fy * dz + fz * dy)


@nb.njit(cache=True)
def tally_shape(n_spheres):
    """The shape of the pair chunks' tallies of a list over n_spheres."""
    return ((n_spheres + CHUNK - 1) // CHUNK, N_TALLY, WIDTH)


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


@nb.njit(cache=True, error_model="numpy", inline="always")
def _share(q, row, i, j, seg_hi, fx, fy, fz, mjx, mjy, mjz, mix, miy, miz, touched,
           counting, count_next, force, moment, results):
    """Pair q's shares (+0 for a pair apart): its first sphere i's, added to it; its second
    sphere j's, added to it where j lies in the segment (below seg_hi), else kept
    (_share_cross, in ``row``); and its contact counted.  Returns the next cross row."""
    force[i, 0] -= fx
    force[i, 1] -= fy
    force[i, 2] -= fz
    add_row(moment, i, mix, miy, miz)
    count_contact(count_next, i, touched)
    if j < seg_hi:
        add_row(force, j, fx, fy, fz)
        add_row(moment, j, mjx, mjy, mjz)
        count_contact(count_next, j, touched)
        return row
    return _share_cross(row, j, fx, fy, fz, mjx, mjy, mjz, touched, counting, count_next,
                        results)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _share_cross(row, j, fx, fy, fz, mjx, mjy, mjz, touched, counting, count_next, results):
    """A cross pair's share of its second sphere: kept in row ``row`` of ``results`` (the
    cross pairs' rows follow one another, in list order: written in a stream, not spread
    over a row per listed pair).  Returns the next row."""
    results[row, 0] = fx
    results[row, 1] = fy
    results[row, 2] = fz
    results[row, R_MOMENT_J] = mjx
    results[row, R_MOMENT_J + 1] = mjy
    results[row, R_MOMENT_J + 2] = mjz
    if counting:
        results[row, R_TOUCHING] = touched
    return row + np.uint64(1)


@nb.njit(cache=True, error_model="numpy", _nrt=False)
def _keep_pair(q, row, seg_hi, apart, slid, fn, sx, sy, sz, fx, fy, fz, mjx, mjy, mjz, mix,
               miy, miz, touched, counting, first, second, history, count_next, force, moment,
               results):
    """What pair q carries to the next step (a pair apart forgets all) and its shares
    (_share), from its lane's numbers; returns the next cross row.  (A function of its own,
    which LLVM inlines: four copies inlined by numba took 15 s more to compile.)"""
    if apart:
        if touching_before(history, q):
            clear_pair(history, q)
    else:
        carry(history, q, sx, sy, sz, fn, slid)
    return _share(q, row, np.uint64(first[q]), np.uint64(second[q]), seg_hi, fx, fy, fz, mjx,
                  mjy, mjz, mix, miy, miz, touched, counting, count_next, force, moment,
                  results)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _keep_one(k, p, row, seg_hi, first, second, history, apart, slid, fn, sx, sy, sz, tx,
              ty, tz, ax, ay, az, bx, by, bz, touched, counting, count_next, force, moment,
              results):
    return _keep_pair(p + np.uint64(k), row, seg_hi, lane(apart, k), lane(slid, k),
                      lane(fn, k), lane(sx, k), lane(sy, k), lane(sz, k), lane(tx, k),
                      lane(ty, k), lane(tz, k), lane(ax, k), lane(ay, k), lane(az, k),
                      lane(bx, k), lane(by, k), lane(bz, k), lane(touched, k), counting,
                      first, second, history, count_next, force, moment, results)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _keep_lanes(p, hi, row, seg_hi, first, second, history, apart, slid, fn, sx, sy, sz, tx,
                ty, tz, ax, ay, az, bx, by, bz, touched, counting, count_next, force, moment,
                results):
    """What lane_contacts gave pairs p.. (below hi) carry and share: each pair's history and
    its shares of its spheres (_share), in list order; returns the next cross row.  (Written
    out lane by lane: as a loop with a larger body, LLVM left it rolled, each lane read back
    from memory, and the pass was 10-15% slower; docs/performance.md.)"""
    row = _keep_one(0, p, row, seg_hi, first, second, history, apart, slid, fn, sx, sy, sz,
                    tx, ty, tz, ax, ay, az, bx, by, bz, touched, counting, count_next, force,
                    moment, results)
    if p + np.uint64(1) >= hi:
        return row
    row = _keep_one(1, p, row, seg_hi, first, second, history, apart, slid, fn, sx, sy, sz,
                    tx, ty, tz, ax, ay, az, bx, by, bz, touched, counting, count_next, force,
                    moment, results)
    if p + np.uint64(2) >= hi:
        return row
    row = _keep_one(2, p, row, seg_hi, first, second, history, apart, slid, fn, sx, sy, sz,
                    tx, ty, tz, ax, ay, az, bx, by, bz, touched, counting, count_next, force,
                    moment, results)
    if p + np.uint64(3) >= hi:
        return row
    return _keep_one(3, p, row, seg_hi, first, second, history, apart, slid, fn, sx, sy,
                     sz, tx, ty, tz, ax, ay, az, bx, by, bz, touched, counting, count_next,
                     force, moment, results)


@nb.njit(cache=True, error_model="numpy", _nrt=False)
def segment_pairs(g, segments, pos, vel, angvel, radius, surface_type, start, first, second,
                  history, laws, beta, dashpot_mode, mass, count_prev, count_next, lengths,
                  shear_step, strain_rate, dt, force, moment, results, tally, rows_before):
    """The contacts of the pairs of segment g's spheres for one step: each pair's history
    updated, the segment's spheres' own sums set in force and moment, each cross pair's share
    of its second sphere kept in a row of ``results`` (the segment's from rows_before[g], in
    list order: cross_rows); the segment's spheres' contact counts (counting) set likewise;
    each pair chunk's tallies in tally[chunk] (per lane; tally_shape).  Where the laws run
    in lanes (laws.in_lanes) the pairs are computed lanes.WIDTH at a time (lane_contacts)."""
    counting = count_next is not None
    lanes = in_lanes(laws)
    tables = laws[0]
    n = np.uint64(start.shape[0] - 1)
    # (unsigned indices spare numba's negative-index test on every array read)
    seg_lo = np.uint64(segments[g])
    seg_hi = np.uint64(segments[g + 1])
    row = np.uint64(rows_before[g])
    for i in range(seg_lo, seg_hi):
        for a in range(3):
            force[i, a] = 0.0
            moment[i, a] = 0.0
        clear_count(count_next, i)
    chunk = np.uint64(CHUNK)
    for c in range(seg_lo // chunk, (seg_hi + chunk - np.uint64(1)) // chunk):
        lo = np.uint64(start[c * chunk])
        hi = np.uint64(start[min(n, (c + np.uint64(1)) * chunk)])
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
                row = _keep_lanes(p, hi, row, seg_hi, first, second, history, apart, slid,
                                  fn, sx, sy, sz, tx, ty, tz, ax, ay, az, bx, by, bz,
                                  touched, counting, count_next, force, moment, results)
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
                row = _share(p, row, np.uint64(first[p]), np.uint64(second[p]), seg_hi, fx1,
                             fy1, fz1, mjx1, mjy1, mjz1, mix1, miy1, miz1,
                             1.0 if state != 0 else 0.0, counting, count_next, force, moment,
                             results)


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


@nb.njit(cache=True, error_model="numpy", _nrt=False)
def sphere_sums(lo, hi, incoming_start, incoming, results, counting, count_next, force,
                moment):
    """The force and moment of spheres lo..hi - 1: their cross sums, from the rows of
    ``results`` of their cross pairs (``incoming``: each sphere's rows, in list order), added in
    front of the own sums the pass left in force and moment.  With ``counting``, count_next
    gets their cross pairs' contacts too."""
    for i in range(np.uint64(lo), np.uint64(hi)):
        a = np.uint64(incoming_start[i])
        b = np.uint64(incoming_start[i + 1])
        if a == b:
            continue
        fx = fy = fz = mx = my = mz = 0.0
        touching = 0.0
        for t in range(a, b):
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
        count_contact(count_next, i, touching)


@nb.njit(cache=True, error_model="numpy")
def contact_pass(pos, vel, angvel, radius, surface_type, start, first, second, history, laws,
                 beta, dashpot_mode, mass, count_prev, count_next, lengths, shear_step,
                 strain_rate, dt, force, moment, stress_sum, buffers=None):
    """Set every sphere's contact force and moment for one step, on one thread.  ``start``,
    ``first``, ``second``: the pair list, sorted by first sphere (neighbors); ``history``: the
    pairs' history (laws.HISTORY_COLUMNS); ``laws``: laws.kernel_laws(); ``count_prev``,
    ``count_next``: None, or (for the implicit dashpots) each sphere's contacts of the last
    step and, set here, of this one; ``buffers``: None, or
    the threads' records.BlockBuffers, whose cross rows the pass then uses (the same bits
    either way).

    Returns (number of contacts, number sliding, largest overlap / smaller radius)."""
    n = pos.shape[0]
    tally = np.zeros(tally_shape(n))
    counting = count_next is not None
    if buffers is None:
        # (rows made for this call; one segment, as below THREADED_FROM, has no cross pair)
        segments = segment_bounds(start)
        if segments.shape[0] > 2:
            rows_before, incoming_start, incoming = cross_rows(n, first, second, segments)
        else:
            rows_before = np.zeros(2, np.int64)
            incoming_start = rows_before
            incoming = rows_before[:0]
        results = np.empty((incoming.shape[0], result_columns(counting)))
    else:
        segments = buffers.segments
        rows_before = buffers.rows_before
        incoming_start = buffers.incoming_start
        incoming = buffers.incoming
        results = buffers.results
    for g in range(segments.shape[0] - 1):
        segment_pairs(g, segments, pos, vel, angvel, radius, surface_type, start, first,
                      second, history, laws, beta, dashpot_mode, mass, count_prev, count_next,
                      lengths, shear_step, strain_rate, dt, force, moment, results, tally,
                      rows_before)
    if incoming.shape[0]:
        sphere_sums(0, n, incoming_start, incoming, results, counting, count_next, force,
                    moment)
    return tally_totals(tally, stress_sum)


# ----- threads --------------------------------------------------------------------------
# Several threads share the segments (segment_pairs: each cross pair's share of its second
# sphere into its row of ``results``), then add the cross rows of the spheres (sphere_sums)
# chunk by chunk: contact_pass_blocks gives each thread an even share of both (chunk_share,
# block_bounds); stepper._run_blocks starts each thread on those shares and lets it take what
# is left of another's.


@nb.njit(cache=True, inline="always")
def chunk_share(b, blocks, n_chunks):
    """The units (segments, chunks) thread b of ``blocks`` takes first."""
    return b * n_chunks // blocks, (b + 1) * n_chunks // blocks


@nb.njit(cache=True, error_model="numpy", parallel=True)
def contact_pass_blocks(bounds, segments, rows_before, incoming_start, incoming, results, tally,
                        pos, vel, angvel, radius, surface_type, start, first, second, history,
                        laws, beta, dashpot_mode, mass, count_prev, count_next, lengths,
                        shear_step, strain_rate, dt, force, moment, stress_sum):
    """contact_pass on threads: the segments shared among them, then the cross sums of the
    spheres of each block of ``bounds`` (block_bounds), with contact_pass's bits.
    ``segments``: segment_bounds; ``rows_before``: the cross pairs before each segment's;
    ``incoming``: each sphere's cross pairs' rows, in list order (cross_rows); ``results``:
    (cross pairs, result_columns) scratch; ``tally``: tally_shape scratch.  Returns what
    contact_pass returns."""
    blocks = bounds.shape[0] - 1
    counting = count_next is not None
    # (numba's parallel loops cannot take a tuple within a tuple: laws is unpacked outside
    # them and packed again inside)
    tables, hertz_arrays, roll = laws
    for g in nb.prange(segments.shape[0] - 1):
        segment_pairs(g, segments, pos, vel, angvel, radius, surface_type, start, first,
                      second, history, ContactLaws(tables, hertz_arrays, roll), beta,
                      dashpot_mode, mass, count_prev, count_next, lengths, shear_step,
                      strain_rate, dt, force, moment, results, tally, rows_before)
    for b in nb.prange(blocks):
        sphere_sums(bounds[b], bounds[b + 1], incoming_start, incoming, results, counting,
                    count_next, force, moment)
    return tally_totals(tally, stress_sum)
