"""Compiled helpers that keep the Python cost of one Cycle command small and constant.

A Cycle needs, before its first step, a few facts about all spheres (the smallest mass for the
time step, the radii for the list reach, which surface types are present, whether any velocity
is held) and, before each chunk of steps, a copy of the state to go back to if the run goes
unstable.  Done with numpy these are a dozen calls of a microsecond or more each; here each is
one call into compiled code.  Both read the arrays as they are now, so nothing can go stale
when a command (or a test) changes an array in place.  See docs/performance.md.
"""
from collections import namedtuple

import numba as nb
import numpy as np

# scene_summary's answer, named (Simulation._summary)
SceneSummary = namedtuple("SceneSummary", (
    "spheres", "mass_ok", "critical_time_step", "smallest_radius", "largest_radius",
    "any_held", "hertz_on", "gravity_on", "types_ok", "fastest_rate"))


@nb.njit(cache=True, inline="always")
def _min_nan(m, v):
    """min(m, v) that, like numpy's, keeps a NaN once it has met one."""
    if m != m or v != v:
        return np.nan
    return v if v < m else m


@nb.njit(cache=True)
def scene_summary(mass, radius, surface_type, fixity, step_stiffness, hertz_modulus, gravity,
                  strain_rate, servo_max_rate, servo_on):
    """What a Cycle checks and switches on, in one pass over the spheres.  Returns

    (spheres, mass_ok, critical time step, smallest radius, largest radius, any velocity held,
     Hertz on, gravity on, types_ok, fastest strain rate)

    mass_ok: no mass <= 0.  The critical time step is 2 sqrt(m_min / k_max) over the pairs of
    surface types present, k from step_stiffness (laws.time_step_stiffness: kn + ks and what
    other laws add; inf when either is not positive; see
    Simulation.critical_time_step).  The fastest strain rate is the largest of |ed11|, |ed22|,
    |ed33|, |2 ed12| and, with servo targets, edmax (the servo may drive ed11 ed22 ed33 up to
    it).  Minima and maxima carry a NaN as numpy's do, so that the numbers are those the numpy
    expressions gave."""
    n_types = step_stiffness.shape[0]
    # the loops are written so that the compiler vectorises them (no branches): a NaN is
    # noted aside and applied after
    present = 0           # bit t set: surface type t is present
    outside = False
    mass_low = False
    nan_m = False
    nan_r = False
    mmin = np.inf
    rmin = np.inf
    rmax = -np.inf
    for i in range(mass.shape[0]):
        m = mass[i]
        r = radius[i]
        mmin = m if m < mmin else mmin
        rmin = r if r < rmin else rmin
        rmax = r if r > rmax else rmax
        nan_m |= m != m
        nan_r |= r != r
        mass_low |= m <= 0.0
        t = surface_type[i]
        outside |= (t < 0) | (t >= n_types)
        present |= 1 << (t & 63)
    if nan_m:
        mmin = np.nan
    if nan_r:
        rmin = rmax = np.nan
    k = 0.0
    for a in range(n_types):
        if present >> a & 1:
            for b in range(n_types):
                if present >> b & 1:
                    v = step_stiffness[a, b]
                    if v > k:
                        k = v
    critical = np.inf
    if not (k <= 0.0 or mmin <= 0.0):
        critical = 2.0 * np.sqrt(mmin / k)
    flat = np.ascontiguousarray(fixity).reshape(fixity.size)
    any_held = 0
    for i in range(flat.shape[0]):
        any_held |= flat[i]
    held = any_held != 0
    hertz = False
    for t in range(hertz_modulus.shape[0]):
        if hertz_modulus[t] > 0.0:
            hertz = True
    grav = False
    for d in range(gravity.shape[0]):
        if gravity[d] != 0.0:
            grav = True
    rate = -np.inf
    for d in range(strain_rate.shape[0]):
        v = abs(strain_rate[d])
        if d == 3:
            v *= 2.0
        elif servo_on:
            v = -_min_nan(-v, -servo_max_rate)
        rate = -_min_nan(-rate, -v)
    return (mass.shape[0], not mass_low, critical, rmin, rmax, held, hertz, grav,
            not outside, rate)


@nb.njit(cache=True, inline="always")
def _put(buf, at, a):
    """Copy array ``a`` (any shape and layout) into buf[at:], in C order; returns the end.
    The copy runs over contiguous 1-D views, which the compiler turns into vector moves (three
    times faster than an element-by-element walk of the 2-D arrays)."""
    flat = np.ascontiguousarray(a).reshape(a.size)
    n = flat.shape[0]
    out = buf[at:at + n]
    for i in range(n):
        out[i] = flat[i]
    return at + n


@nb.njit(cache=True)
def save_state(buf, position, velocity, angular_velocity, rotation, force, moment, history,
               drift, lengths, strain_rate, stress):
    """Copy the stepped state, in this order, into ``buf``.  Returns the number of floats it
    needs; when that is more than ``buf`` holds nothing is copied and the caller gives a
    larger buffer."""
    need = (position.size + velocity.size + angular_velocity.size + rotation.size + force.size
            + moment.size + history.size + drift.size + lengths.size + strain_rate.size
            + stress.size)
    if need > buf.shape[0]:
        return need
    at = _put(buf, 0, position)
    at = _put(buf, at, velocity)
    at = _put(buf, at, angular_velocity)
    at = _put(buf, at, rotation)
    at = _put(buf, at, force)
    at = _put(buf, at, moment)
    at = _put(buf, at, history)
    at = _put(buf, at, drift)
    at = _put(buf, at, lengths)
    at = _put(buf, at, strain_rate)
    at = _put(buf, at, stress)
    return need
