"""Measurements of the assembly: the quantities TRUBAL prints and the history records."""
import numba as nb
import numpy as np


@nb.njit(cache=True)
def contact_statistics(normal_force, shear_force, sliding, force, mass, inertia, vel, angvel):
    """Returns (contacts, sliding, mean contact force, mean resultant force, kinetic energy)."""
    n_c = 0
    n_s = 0
    fsum = 0.0
    for p in range(normal_force.shape[0]):
        fn = normal_force[p]
        if fn > 0.0:
            n_c += 1
            n_s += sliding[p]
            fsum += np.sqrt(fn * fn + shear_force[p, 0] ** 2 + shear_force[p, 1] ** 2
                            + shear_force[p, 2] ** 2)
    rsum = 0.0
    ke = 0.0
    for i in range(force.shape[0]):
        rsum += np.sqrt(force[i, 0] ** 2 + force[i, 1] ** 2 + force[i, 2] ** 2)
        ke += 0.5 * mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        ke += 0.5 * inertia[i] * (angvel[i, 0] ** 2 + angvel[i, 1] ** 2 + angvel[i, 2] ** 2)
    n = force.shape[0]
    mean_c = fsum / n_c if n_c > 0 else 0.0
    mean_r = rsum / n if n > 0 else 0.0
    return n_c, n_s, mean_c, mean_r, ke


def solid_volume(radius) -> float:
    return float(np.sum(4.0 / 3.0 * np.pi * radius ** 3))
