"""Random generation of non-overlapping spheres in the periodic cell (GENerate).

Candidates come from the caller's random stream, in order; a candidate that overlaps a sphere
already present (or one placed earlier in the same call) is rejected, as TRUBAL did.  Boxes
hashed over the cell keep each test to the neighbouring boxes.
"""
import numba as nb
import numpy as np

from .periodic import minimum_image


@nb.njit(cache=True)
def place_spheres(existing_pos, existing_radius, lengths, shear_step, candidates, radius,
                  wanted, planar_z):
    """Place up to ``wanted`` spheres of ``radius`` from ``candidates`` (K,3) in [0,1).

    Returns (positions placed (m,3), number of candidates used)."""
    n0 = existing_pos.shape[0]
    rmax = radius
    for i in range(n0):
        rmax = max(rmax, existing_radius[i])
    side = 2.0 * rmax
    nb_ = np.empty(3, np.int64)
    for k in range(3):
        nb_[k] = max(1, int(lengths[k] / side))
        if nb_[k] > 64:
            nb_[k] = 64
    total_n = n0 + wanted
    pos = np.empty((total_n, 3))
    rad = np.empty(total_n)
    head = np.full(nb_[0] * nb_[1] * nb_[2], -1, np.int64)
    nxt = np.full(total_n, -1, np.int64)
    count = 0

    def box_of(x, y, z):
        bx = min(int(x / lengths[0] * nb_[0]), nb_[0] - 1)
        by = min(int(y / lengths[1] * nb_[1]), nb_[1] - 1)
        bz = min(int(z / lengths[2] * nb_[2]), nb_[2] - 1)
        return (bx * nb_[1] + by) * nb_[2] + bz

    for i in range(n0):
        pos[i, 0] = existing_pos[i, 0]
        pos[i, 1] = existing_pos[i, 1]
        pos[i, 2] = existing_pos[i, 2]
        rad[i] = existing_radius[i]
        b = box_of(pos[i, 0], pos[i, 1], pos[i, 2])
        nxt[i] = head[b]
        head[b] = i
    count = n0
    used = 0
    seen = np.full(nb_[0] * nb_[1] * nb_[2], -1, np.int64)
    lx, ly, lz = lengths[0], lengths[1], lengths[2]
    for c in range(candidates.shape[0]):
        if count - n0 >= wanted:
            break
        used += 1
        x = candidates[c, 0] * lx
        y = candidates[c, 1] * ly
        z = candidates[c, 2] * lz
        if planar_z >= 0.0:
            z = planar_z
        ok = True
        reach = radius + rmax
        # every box within reach, through the faces (with the x shift across y)
        for oy in range(-1, 2):
            yy = y + oy * side
            xs = x
            if yy < 0.0:
                xs = x + shear_step
            elif yy >= ly:
                xs = x - shear_step
            for ox in range(-1, 2):
                for oz in range(-1, 2):
                    bx = int(np.floor((xs + ox * side) / lx * nb_[0])) % nb_[0]
                    by = int(np.floor(yy / ly * nb_[1])) % nb_[1]
                    bz = int(np.floor((z + oz * side) / lz * nb_[2])) % nb_[2]
                    b = (bx * nb_[1] + by) * nb_[2] + bz
                    if seen[b] == c:
                        continue
                    seen[b] = c
                    q = head[b]
                    while q >= 0:
                        dx, dy, dz = minimum_image(pos[q, 0] - x, pos[q, 1] - y,
                                                   pos[q, 2] - z, lx, ly, lz, shear_step)
                        lim = radius + rad[q]
                        if dx * dx + dy * dy + dz * dz < lim * lim:
                            ok = False
                            break
                        q = nxt[q]
                    if not ok:
                        break
                if not ok:
                    break
            if not ok:
                break
        if reach <= 0.0:
            ok = False
        if ok:
            pos[count, 0] = x
            pos[count, 1] = y
            pos[count, 2] = z
            rad[count] = radius
            b = box_of(x, y, z)
            nxt[count] = head[b]
            head[b] = count
            count += 1
    return pos[n0:count].copy(), used
