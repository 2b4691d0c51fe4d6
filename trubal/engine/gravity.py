"""Body force of gravity: only called when a gravity vector is set."""
import numba as nb


@nb.njit(cache=True)
def add_gravity(force, mass, g, lo=0, hi=-1):
    """Add m g to the forces of spheres lo to hi - 1 (hi = -1: to the last)."""
    if hi < 0:
        hi = force.shape[0]
    for i in range(lo, hi):
        m = mass[i]
        force[i, 0] += m * g[0]
        force[i, 1] += m * g[1]
        force[i, 2] += m * g[2]
