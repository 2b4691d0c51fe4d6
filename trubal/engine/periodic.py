"""Minimum-image geometry of the periodic cell with a Lees-Edwards shear step in x across y."""
import numba as nb
import numpy as np

from .lanes import sel


@nb.njit(cache=True, inline="always")
def branch_vector(pos, i, j, lengths, shear_step):
    """Vector from sphere i to the nearest image of sphere j."""
    return minimum_image(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], pos[j, 2] - pos[i, 2],
                         lengths[0], lengths[1], lengths[2], shear_step)


@nb.njit(cache=True, inline="always")
def minimum_image(dx, dy, dz, lx, ly, lz, shear_step):
    """The nearest image of a separation between two centres inside the cell (floats, or four
    separations in lanes.Vec4 lanes)."""
    up = dy > 0.5 * ly
    down = dy < -0.5 * ly
    dx = sel(up, dx - shear_step, sel(down, dx + shear_step, dx))
    dy = sel(up, dy - ly, sel(down, dy + ly, dy))
    # centres are wrapped into the cell, so one or two corrections suffice (the shear step
    # lies in [0, Lx) and can add one more); comparisons are cheaper than floor divisions
    hx = 0.5 * lx
    right = dx > hx
    left = dx < -hx
    dx = sel(right, dx - lx, sel(left, dx + lx, dx))
    dx = sel(right, sel(dx > hx, dx - lx, dx), sel(left, sel(dx < -hx, dx + lx, dx), dx))
    dz = sel(dz > 0.5 * lz, dz - lz, sel(dz < -0.5 * lz, dz + lz, dz))
    return dx, dy, dz


@nb.njit(cache=True, inline="always")
def wrap_centre(x, y, z, lx, ly, lz, shear_step):
    """A centre brought back into [0, L); crossing a y face also shifts x by the shear step."""
    if y >= ly or y < 0.0:
        k = np.floor(y / ly)
        y = y - k * ly
        x -= k * shear_step
    if x >= lx or x < 0.0:
        x = x - np.floor(x / lx) * lx
        if x >= lx:  # rounding of a tiny negative x
            x = 0.0
    if z >= lz or z < 0.0:
        z = z - np.floor(z / lz) * lz
        if z >= lz:
            z = 0.0
    if y >= ly:
        y = 0.0
    return x, y, z


@nb.njit(cache=True)
def wrap_positions(pos, lengths, shear_step):
    """Bring every centre back into [0, L); crossing a y face also shifts x by the shear step.
    (The step loop wraps each centre as it moves it, in motion.py.)"""
    lx, ly, lz = lengths[0], lengths[1], lengths[2]
    for i in range(pos.shape[0]):
        pos[i, 0], pos[i, 1], pos[i, 2] = wrap_centre(pos[i, 0], pos[i, 1], pos[i, 2], lx, ly,
                                                      lz, shear_step)
