"""Minimum-image geometry of the periodic cell with a Lees-Edwards shear step in x across y."""
import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def branch_vector(pos, i, j, lengths, shear_step):
    """Vector from sphere i to the nearest image of sphere j."""
    dx = pos[j, 0] - pos[i, 0]
    dy = pos[j, 1] - pos[i, 1]
    dz = pos[j, 2] - pos[i, 2]
    ly = lengths[1]
    if dy > 0.5 * ly:
        dy -= ly
        dx -= shear_step
    elif dy < -0.5 * ly:
        dy += ly
        dx += shear_step
    # centres are wrapped into the cell, so one or two corrections suffice (the shear step
    # lies in [0, Lx) and can add one more); comparisons are cheaper than floor divisions
    lx = lengths[0]
    hx = 0.5 * lx
    if dx > hx:
        dx -= lx
        if dx > hx:
            dx -= lx
    elif dx < -hx:
        dx += lx
        if dx < -hx:
            dx += lx
    lz = lengths[2]
    if dz > 0.5 * lz:
        dz -= lz
    elif dz < -0.5 * lz:
        dz += lz
    return dx, dy, dz


@nb.njit(cache=True)
def _wrap_range(lo, hi, pos, lengths, shear_step):
    lx, ly, lz = lengths[0], lengths[1], lengths[2]
    for i in range(np.uint64(lo), np.uint64(hi)):     # (unsigned: no negative-index test)
        y = pos[i, 1]
        if y >= ly or y < 0.0:
            k = np.floor(y / ly)
            pos[i, 1] = y - k * ly
            pos[i, 0] -= k * shear_step
        x = pos[i, 0]
        if x >= lx or x < 0.0:
            pos[i, 0] = x - np.floor(x / lx) * lx
            if pos[i, 0] >= lx:  # rounding of a tiny negative x
                pos[i, 0] = 0.0
        z = pos[i, 2]
        if z >= lz or z < 0.0:
            pos[i, 2] = z - np.floor(z / lz) * lz
            if pos[i, 2] >= lz:
                pos[i, 2] = 0.0
        if pos[i, 1] >= ly:
            pos[i, 1] = 0.0


@nb.njit(cache=True)
def wrap_positions(pos, lengths, shear_step):
    """Bring every centre back into [0, L); crossing a y face also shifts x by the shear step."""
    _wrap_range(0, pos.shape[0], pos, lengths, shear_step)


WRAP_CHUNK = 4096


@nb.njit(cache=True, parallel=True)
def wrap_positions_parallel(pos, lengths, shear_step):
    """wrap_positions over fixed chunks of spheres in parallel (large scenes)."""
    n = pos.shape[0]
    for c in nb.prange((n + WRAP_CHUNK - 1) // WRAP_CHUNK):
        _wrap_range(c * WRAP_CHUNK, min(n, (c + 1) * WRAP_CHUNK), pos, lengths, shear_step)
