"""Neighbour search: boxes (cells) over the periodic volume, O(N), and a Verlet list with skin.

The list holds every pair (i < j) whose surfaces are closer than ``margin`` (skin plus any
interaction range beyond touching, e.g. the lubrication range).  It is rebuilt only when the
spheres have moved far enough that a pair outside could have come within range.  Pairs of each
sphere are kept sorted by j, so the rebuilt list can inherit the shear force of every pair that
survives by a linear merge, and so that results never depend on box order.
"""
import math

import numba as nb
import numpy as np

from .periodic import branch_vector


def box_layout(lengths, reach, n_spheres, requested):
    """Boxes per direction: as many as fit with a side of at least ``reach``, capped so the
    table stays near the number of spheres.  Returns (layout, note) where the note explains a
    departure from the Start request (nbox)."""
    with np.errstate(over="ignore"):     # (a ratio past the float range is inf, handled below)
        ratio = np.asarray(lengths, dtype=float) / reach
    if np.any(np.isnan(ratio)) or not (reach > 0.0):
        raise ValueError("cell widths and reach must be numbers, the reach above 0")
    # in Python's integers: boxes per direction in a cell many reaches wide overflow int64,
    # and so would their product long before that (a ratio too large for a float, from a
    # reach that underflows, is halved from 2**62 down like any other)
    layout = [max(1, int(math.floor(min(r, 2.0 ** 62)))) for r in ratio.tolist()]
    cap = max(27, 2 * n_spheres)
    while math.prod(layout) > cap:
        k = layout.index(max(layout))
        layout[k] = max(1, layout[k] // 2)
    layout = np.array(layout, np.int64)
    total = int(np.prod(layout))
    note = ""
    if requested and requested != total:
        note = (f"nbox {requested} requested; using {layout[0]}x{layout[1]}x{layout[2]} = {total} "
                f"boxes (side >= {reach:.4g}, the largest interaction reach)")
    return layout, note


@nb.njit(cache=True)
def _sort_into_boxes(pos, lengths, layout):
    n = pos.shape[0]
    nbx, nby, nbz = layout[0], layout[1], layout[2]
    nbox = nbx * nby * nbz
    box_of = np.empty(n, np.int64)
    counts = np.zeros(nbox + 1, np.int64)
    for i in range(n):
        bx = min(int(pos[i, 0] / lengths[0] * nbx), nbx - 1)
        by = min(int(pos[i, 1] / lengths[1] * nby), nby - 1)
        bz = min(int(pos[i, 2] / lengths[2] * nbz), nbz - 1)
        b = (bx * nby + by) * nbz + bz
        box_of[i] = b
        counts[b + 1] += 1
    for b in range(nbox):
        counts[b + 1] += counts[b]
    members = np.empty(n, np.int64)
    fill = counts[:-1].copy()
    for i in range(n):
        b = box_of[i]
        members[fill[b]] = i
        fill[b] += 1
    return counts, members


@nb.njit(cache=True)
def _box_range(lo, hi, width, nbox, out):
    """Box indices covering [lo, hi] along one direction, wrapped, without repeats."""
    a = int(np.floor(lo / width))
    b = int(np.floor(hi / width))
    if b - a + 1 >= nbox:
        for k in range(nbox):
            out[k] = k
        return nbox
    m = 0
    for k in range(a, b + 1):
        out[m] = k % nbox
        m += 1
    return m


@nb.njit(cache=True)
def _scan(lo, hi, pos, radius, rmax, lengths, shear_step, layout, margin, counts, members,
          row_len, out, cap):
    """One pass over spheres lo..hi: each sphere's neighbours j > i, sorted, written one row
    after another into out[0:cap] and the row's length into row_len[i + 1].  Returns the
    total; a total above ``cap`` means out was too short (the rows past it were only counted).
    Each row depends on nothing but the positions, so ranges can run in parallel."""
    n = pos.shape[0]
    nbx, nby, nbz = layout[0], layout[1], layout[2]
    wx, wy, wz = lengths[0] / nbx, lengths[1] / nby, lengths[2] / nbz
    mark = np.full(n, -1, np.int64)
    xs = np.empty(max(nbx, 8), np.int64)
    zs = np.empty(max(nbz, 8), np.int64)
    buf = np.empty(n, np.int64)
    total = 0
    for i in range(lo, hi):
        ri = radius[i]
        reach = ri + rmax + margin
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        m = 0
        nz = _box_range(zi - reach, zi + reach, wz, nbz, zs)
        a = int(np.floor((yi - reach) / wy))
        b = int(np.floor((yi + reach) / wy))
        # each row of boxes is visited once, with the x shift of the image it is reached
        # through (rows past a y face: the images below sit at x - step); only when the reach
        # spans the whole cell in y can a row come twice, and only then are repeats marked
        twice = b - a + 1 > nby
        for k in range(a, b + 1):
            if k < 0:
                row = k % nby
                xc = xi + shear_step
            elif k >= nby:
                row = k % nby
                xc = xi - shear_step
            else:
                row = k
                xc = xi
            nx = _box_range(xc - reach, xc + reach, wx, nbx, xs)
            for ix in range(nx):
                for iz in range(nz):
                    box = (xs[ix] * nby + row) * nbz + zs[iz]
                    # a box lists its spheres in increasing order: skip to those after i
                    q = counts[box]
                    e = counts[box + 1]
                    while q < e and members[q] <= i:
                        q += 1
                    for q in range(q, e):
                        j = members[q]
                        if twice:
                            if mark[j] == i:
                                continue
                            mark[j] = i
                        dx, dy, dz = branch_vector(pos, i, j, lengths, shear_step)
                        lim = ri + radius[j] + margin
                        if dx * dx + dy * dy + dz * dz < lim * lim:
                            buf[m] = j
                            m += 1
        # insertion sort: rows are short
        for p in range(1, m):
            v = buf[p]
            q = p - 1
            while q >= 0 and buf[q] > v:
                buf[q + 1] = buf[q]
                q -= 1
            buf[q + 1] = v
        if total + m <= cap:
            for p in range(m):
                out[total + p] = buf[p]
        row_len[i + 1] = m
        total += m
    return total


@nb.njit(cache=True, parallel=True)
def _scan_lanes(lanes, pos, radius, rmax, lengths, shear_step, layout, margin, counts, members,
                row_len, out, cap, totals):
    """_scan over ``lanes`` equal ranges of spheres in parallel, lane k writing into
    out[k * cap:(k + 1) * cap] (the same rows for any number of lanes)."""
    n = pos.shape[0]
    per = (n + lanes - 1) // lanes
    for lane in nb.prange(lanes):
        totals[lane] = _scan(min(n, lane * per), min(n, (lane + 1) * per), pos, radius, rmax,
                             lengths, shear_step, layout, margin, counts, members, row_len,
                             out[lane * cap:(lane + 1) * cap], cap)


@nb.njit(cache=True)
def _scan_all(lanes, pos, radius, rmax, lengths, shear_step, layout, margin, counts, members,
              row_len, out, cap, totals):
    totals[0] = _scan(0, pos.shape[0], pos, radius, rmax, lengths, shear_step, layout, margin,
                      counts, members, row_len, out, cap)


def build_neighbor_list(pos, radius, lengths, shear_step, layout, margin, lanes=1,
                        expected=8.0):
    """The list (start, first, second).  ``lanes`` > 1 scans ranges of spheres in parallel
    (large scenes; a separate kernel, so that small ones never compile it).  ``expected``:
    pairs per sphere to make room for (e.g. the last list's); a lane that finds more than
    that scans again with room for what it counted, giving the same list."""
    n = pos.shape[0]
    lanes = max(1, min(lanes, n))
    counts, members = _sort_into_boxes(pos, lengths, layout)
    rmax = float(radius.max()) if n else 0.0
    scan = _scan_lanes if lanes > 1 else _scan_all
    per = (n + lanes - 1) // lanes
    cap = int(1.25 * expected * per) + 64
    row_len = np.zeros(n + 1, np.int64)
    totals = np.zeros(lanes, np.int64)
    while True:
        out = np.empty(lanes * cap, np.int64)
        scan(lanes, pos, radius, rmax, lengths, shear_step, layout, margin, counts, members,
             row_len, out, cap, totals)
        if totals.max() <= cap:
            break
        cap = int(totals.max())
    start = np.cumsum(row_len)
    if lanes == 1:
        second = out[:totals[0]].copy()
    else:
        second = np.concatenate([out[k * cap:k * cap + totals[k]] for k in range(lanes)])
    first = np.repeat(np.arange(n, dtype=np.int64), np.diff(start))
    return start, first, second


@nb.njit(cache=True)
def pair_map(old_start, old_second, new_start, new_second):
    """For every pair of the new list, its index in the old list, or -1 for a pair that is new
    (both lists sorted by j within i, so one merge per sphere)."""
    n = new_start.shape[0] - 1
    n_old = old_start.shape[0] - 1
    source = np.full(new_second.shape[0], -1, np.int64)
    for i in range(min(n, n_old)):
        p = old_start[i]
        pe = old_start[i + 1]
        for q in range(new_start[i], new_start[i + 1]):
            j = new_second[q]
            while p < pe and old_second[p] < j:
                p += 1
            if p < pe and old_second[p] == j:
                source[q] = p
    return source


@nb.njit(cache=True)
def inherit_history(source, old_history):
    """The history of the new list's pairs (all its columns), taken from the old list
    (pair_map); a new pair starts with none."""
    npairs = source.shape[0]
    width = old_history.shape[1]
    history = np.zeros((npairs, width))
    for q in range(npairs):
        p = source[q]
        if p >= 0:
            for k in range(width):
                history[q, k] = old_history[p, k]
    return history
