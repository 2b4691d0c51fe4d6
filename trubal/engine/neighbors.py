"""Neighbour search: boxes (cells) over the periodic volume, O(N), and a Verlet list with skin.

The list holds every pair (i < j) whose surfaces are closer than ``margin`` (skin plus any
interaction range beyond touching, e.g. the lubrication range).  It is rebuilt only when the
spheres have moved far enough that a pair outside could have come within range.  Pairs of each
sphere are kept sorted by j, so the rebuilt list can inherit the shear force of every pair that
survives by a linear merge, and so that results never depend on box order.
"""
import numba as nb
import numpy as np

from .periodic import branch_vector


def box_layout(lengths, reach, n_spheres, requested):
    """Boxes per direction: as many as fit with a side of at least ``reach``, capped so the
    table stays near the number of spheres.  Returns (layout, note) where the note explains a
    departure from the Start request (nbox)."""
    ratio = np.asarray(lengths, dtype=float) / reach
    if not np.all(np.isfinite(ratio)):
        raise ValueError("cell widths and reach must be finite")
    layout = np.maximum(1, np.floor(ratio)).astype(np.int64)
    cap = max(27, 2 * n_spheres)
    while np.prod(layout) > cap:
        k = int(np.argmax(layout))
        layout[k] = max(1, layout[k] // 2)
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
          fill_mode, start, second):
    """One pass over spheres lo..hi: count neighbours (fill_mode False) or write them sorted.
    Each sphere's row depends on nothing but the positions, so ranges can run in parallel."""
    n = pos.shape[0]
    nbx, nby, nbz = layout[0], layout[1], layout[2]
    wx, wy, wz = lengths[0] / nbx, lengths[1] / nby, lengths[2] / nbz
    mark = np.full(n, -1, np.int64)
    xs = np.empty(max(nbx, 8), np.int64)
    ys = np.empty(max(nby, 8), np.int64)
    zs = np.empty(max(nbz, 8), np.int64)
    buf = np.empty(n, np.int64)
    total = 0
    for i in range(lo, hi):
        reach = radius[i] + rmax + margin
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        m = 0
        ny = _box_range(yi - reach, yi + reach, wy, nby, ys)
        nz = _box_range(zi - reach, zi + reach, wz, nbz, zs)
        # rows reached through the y faces see the x shift of the images
        a = int(np.floor((yi - reach) / wy))
        b = int(np.floor((yi + reach) / wy))
        for shift_kind in range(3):
            if shift_kind == 1 and a >= 0:
                continue
            if shift_kind == 2 and b < nby:
                continue
            if shift_kind == 0:
                xc = xi
            elif shift_kind == 1:
                xc = xi + shear_step   # images below sit at x - step
            else:
                xc = xi - shear_step
            nx = _box_range(xc - reach, xc + reach, wx, nbx, xs)
            for ix in range(nx):
                for iy in range(ny):
                    for iz in range(nz):
                        box = (xs[ix] * nby + ys[iy]) * nbz + zs[iz]
                        for q in range(counts[box], counts[box + 1]):
                            j = members[q]
                            if j <= i or mark[j] == i:
                                continue
                            mark[j] = i
                            dx, dy, dz = branch_vector(pos, i, j, lengths, shear_step)
                            lim = radius[i] + radius[j] + margin
                            if dx * dx + dy * dy + dz * dz < lim * lim:
                                buf[m] = j
                                m += 1
        if fill_mode:
            # insertion sort: lists are short
            for p in range(1, m):
                v = buf[p]
                q = p - 1
                while q >= 0 and buf[q] > v:
                    buf[q + 1] = buf[q]
                    q -= 1
                buf[q + 1] = v
            s = start[i]
            for p in range(m):
                second[s + p] = buf[p]
        else:
            start[i + 1] = m
        total += m
    return total


@nb.njit(cache=True, parallel=True)
def _scan_lanes(lanes, pos, radius, rmax, lengths, shear_step, layout, margin, counts, members,
                fill_mode, start, second):
    """_scan over ``lanes`` equal ranges of spheres in parallel (the same rows for any
    number of lanes)."""
    n = pos.shape[0]
    per = (n + lanes - 1) // lanes
    for lane in nb.prange(lanes):
        _scan(min(n, lane * per), min(n, (lane + 1) * per), pos, radius, rmax, lengths,
              shear_step, layout, margin, counts, members, fill_mode, start, second)


@nb.njit(cache=True)
def _scan_all(lanes, pos, radius, rmax, lengths, shear_step, layout, margin, counts, members,
              fill_mode, start, second):
    _scan(0, pos.shape[0], pos, radius, rmax, lengths, shear_step, layout, margin, counts,
          members, fill_mode, start, second)


def build_neighbor_list(pos, radius, lengths, shear_step, layout, margin, lanes=1):
    """The list (start, first, second).  ``lanes`` > 1 scans ranges of spheres in parallel
    (large scenes; a separate kernel, so that small ones never compile it)."""
    n = pos.shape[0]
    counts, members = _sort_into_boxes(pos, lengths, layout)
    rmax = float(radius.max()) if n else 0.0
    scan = _scan_lanes if lanes > 1 else _scan_all
    start = np.zeros(n + 1, np.int64)
    scan(lanes, pos, radius, rmax, lengths, shear_step, layout, margin, counts, members, False,
         start, np.empty(0, np.int64))
    np.cumsum(start, out=start)
    second = np.empty(start[n], np.int64)
    scan(lanes, pos, radius, rmax, lengths, shear_step, layout, margin, counts, members, True,
         start, second)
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
def inherit_history(source, old_shear, old_normal, old_sliding):
    """The carried quantities of the new list's pairs, taken from the old list (pair_map)."""
    npairs = source.shape[0]
    shear = np.zeros((npairs, 3))
    normal = np.zeros(npairs)
    sliding = np.zeros(npairs, np.uint8)
    for q in range(npairs):
        p = source[q]
        if p >= 0:
            shear[q, 0] = old_shear[p, 0]
            shear[q, 1] = old_shear[p, 1]
            shear[q, 2] = old_shear[p, 2]
            normal[q] = old_normal[p]
            sliding[q] = old_sliding[p]
    return shear, normal, sliding


@nb.njit(cache=True)
def reverse_index(n, second):
    """For each sphere, the pairs in which it is the second sphere, in list order (CSR)."""
    incoming_start = np.zeros(n + 1, np.int64)
    for p in range(second.shape[0]):
        incoming_start[second[p] + 1] += 1
    for k in range(n):
        incoming_start[k + 1] += incoming_start[k]
    fill = incoming_start[:-1].copy()
    incoming = np.empty(second.shape[0], np.int64)
    for p in range(second.shape[0]):
        k = second[p]
        incoming[fill[k]] = p
        fill[k] += 1
    return incoming_start, incoming
