"""Body force of gravity: only called when a gravity vector is set."""
import numba as nb


@nb.njit(cache=True)
def add_gravity(force, mass, g):
    for i in range(force.shape[0]):
        m = mass[i]
        force[i, 0] += m * g[0]
        force[i, 1] += m * g[1]
        force[i, 2] += m * g[2]
