"""Measurements of the assembly: the quantities TRUBAL prints and the history records."""
import math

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


@nb.njit(cache=True, inline="always")
def shear_rate(ed11, ed22, ed33, ed12):
    """The largest difference of the principal rates of the cell's strain-rate tensor (ed12
    couples x and y only, so the x-y block's two rates are in closed form, ed33 the third)."""
    centre = 0.5 * (ed11 + ed22)
    half = math.hypot(0.5 * (ed11 - ed22), ed12)
    low, high = centre - half, centre + half
    return max(high, ed33) - min(low, ed33)


@nb.njit(cache=True)
def inertial_number(strain_rate, radius, mass, stress):
    """I = shear rate x mean diameter x sqrt(solid density / pressure) (GDR MiDi 2004), the
    ratio of the time a grain takes to rearrange under the pressure to the time the imposed
    deformation takes: small I is quasi-static.  The shear rate is the largest difference of
    the principal rates of the cell's strain-rate tensor (ed12 is half the simple-shear rate,
    as the cell's Lees-Edwards images slide at 2 ed12 Ly); the pressure is the mean stress,
    compression positive.  Returns (I, shear rate, mean diameter, density, pressure); I is
    nan when nothing presses the spheres together (pressure not positive).  Compiled: Cycle
    asks for it after every command, where numpy's reductions cost more than a small scene's
    step."""
    shear = shear_rate(strain_rate[0], strain_rate[1], strain_rate[2], strain_rate[3])
    n = radius.shape[0]
    if n == 0:
        return np.nan, shear, 0.0, 0.0, 0.0
    radii = masses = cubes = 0.0
    for k in range(n):
        radii += radius[k]
        masses += mass[k]
        cubes += radius[k] ** 3
    diameter = 2.0 * radii / n
    density = masses / (4.0 / 3.0 * np.pi * cubes)
    pressure = -(stress[0, 0] + stress[1, 1] + stress[2, 2]) / 3.0
    if not pressure > 0.0:
        return np.nan, shear, diameter, density, pressure
    return shear * diameter * np.sqrt(density / pressure), shear, diameter, density, pressure


# the inertial number above which the thesis's triaxial test's peak deviator moves with the
# loading rate by more than 1% (docs/accuracy.md, "The whole test": bench/whole_test.py)
QUASI_STATIC_INERTIAL = 1e-3


# a contact counts as load-bearing when its normal force exceeds this fraction of the mean
# normal force (the "loaded" coordination; docs/history.md)
LOADED_FRACTION = 0.05


@nb.njit(cache=True)
def coordination_measures(first, second, normal_force, n, loaded_fraction):
    """Two more coordination numbers beside 2 C / N, from the pairs in contact (normal force
    > 0): (mechanical, loaded, rattlers).  Mechanical: spheres with fewer than two contacts
    (rattlers) removed, again and again until none is left with fewer, then 2 C' / N' over
    what remains (0 when nothing remains).  Loaded: 2 C_f / N with C_f the contacts whose
    normal force exceeds ``loaded_fraction`` of the mean normal force."""
    degree = np.zeros(n, np.int64)
    total = 0.0
    n_c = 0
    for p in range(normal_force.shape[0]):
        if normal_force[p] > 0.0:
            degree[first[p]] += 1
            degree[second[p]] += 1
            total += normal_force[p]
            n_c += 1
    if n_c == 0:
        return 0.0, 0.0, n
    threshold = loaded_fraction * total / n_c
    loaded = 0
    for p in range(normal_force.shape[0]):
        if normal_force[p] > threshold:
            loaded += 1
    removed = np.zeros(n, np.bool_)
    contacts = n_c
    changed = True
    while changed:
        changed = False
        for i in range(n):
            if not removed[i] and degree[i] < 2:
                removed[i] = True
                changed = True
        if changed:
            # drop the contacts that touch a sphere just removed, once each
            contacts = 0
            for i in range(n):
                degree[i] = 0
            for p in range(normal_force.shape[0]):
                if normal_force[p] > 0.0 and not removed[first[p]] and not removed[second[p]]:
                    degree[first[p]] += 1
                    degree[second[p]] += 1
                    contacts += 1
    rattlers = int(np.sum(removed))
    kept = n - rattlers
    mechanical = 2.0 * contacts / kept if kept > 0 else 0.0
    return mechanical, 2.0 * loaded / n, rattlers
