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


def inertial_number(strain_rate, radius, mass, stress):
    """I = shear rate x mean diameter x sqrt(solid density / pressure) (GDR MiDi 2004), the
    ratio of the time a grain takes to rearrange under the pressure to the time the imposed
    deformation takes: small I is quasi-static.  The shear rate is the largest difference of
    the principal rates of the cell's strain-rate tensor (ed12 is half the simple-shear rate,
    as the cell's Lees-Edwards images slide at 2 ed12 Ly); the pressure is the mean stress,
    compression positive.  Returns (I, shear rate, mean diameter, density, pressure); I is
    nan when nothing presses the spheres together (pressure not positive)."""
    ed11, ed22, ed33, ed12 = (float(v) for v in strain_rate[:4])
    rates = np.linalg.eigvalsh(np.array([[ed11, ed12, 0.0], [ed12, ed22, 0.0],
                                         [0.0, 0.0, ed33]]))
    shear = float(rates[-1] - rates[0])
    if radius.shape[0] == 0:
        return float("nan"), shear, 0.0, 0.0, 0.0
    diameter = 2.0 * float(np.mean(radius))
    density = float(np.sum(mass)) / solid_volume(radius)
    pressure = -float(np.trace(stress)) / 3.0
    if not pressure > 0.0:
        return float("nan"), shear, diameter, density, pressure
    return shear * diameter * np.sqrt(density / pressure), shear, diameter, density, pressure


# the inertial number above which the thesis's triaxial test's peak deviator moves with the
# loading rate by more than 1% (docs/accuracy.md, "The whole test": bench/whole_test.py)
QUASI_STATIC_INERTIAL = 6e-4
