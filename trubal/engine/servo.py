"""Servo control of the cell strain rates from the measured stress (Cycle ... S0 / S1MS2 / Sii).

Mode 0 (velocity-increment control): each step the controlled strain rates change by
gain * (target - measured), so the servo integrates the error.  Mode 1 (velocity control): the
rates are set to gain * (target - measured) directly; mean stress only.  Rates the servo sets
are limited to +-max_rate.  Tension is positive, so a target more compressive than the measured
stress makes the error negative and the cell shrinks.
"""
import numba as nb
import numpy as np

from .state import SERVO_NAMES, SERVO_S0, SERVO_S11, SERVO_S1MS2, SERVO_S22, SERVO_S33

# sets of controlled quantities that do not fight over the same strain rate
ALLOWED = (
    frozenset(),
    frozenset({"S0"}),
    frozenset({"S1MS2"}),
    frozenset({"S1MS2", "S33"}),
) + tuple(frozenset(c) for c in (("S11",), ("S22",), ("S33",), ("S11", "S22"), ("S11", "S33"),
                                 ("S22", "S33"), ("S11", "S22", "S33")))


def check_targets(targets: dict, mode: int):
    """Return None when the combination makes sense, else the reason it does not."""
    keys = frozenset(targets)
    if keys not in ALLOWED:
        return ("these servo targets fight over the same strain rate: " + ", ".join(sorted(keys))
                + "; allowed: S0 alone, S1MS2 (with S33), or any of S11, S22, S33")
    if mode == 1 and keys and keys != {"S0"}:
        return "mode 1 (velocity control) works for the mean stress S0 only"
    return None


def pack_targets(targets: dict):
    values = np.zeros(5)
    active = np.zeros(5, np.uint8)
    for k, v in targets.items():
        s = SERVO_NAMES.index(k)
        values[s] = v
        active[s] = 1
    return values, active


@nb.njit(cache=True, inline="always")
def _clamp(v, lim):
    if v > lim:
        return lim
    if v < -lim:
        return -lim
    return v


@nb.njit(cache=True)
def servo_update(stress, strain_rate, values, active, gain, max_rate, mode):
    s11, s22, s33 = stress[0, 0], stress[1, 1], stress[2, 2]
    if mode == 1:
        if active[SERVO_S0]:
            r = _clamp(gain * (values[SERVO_S0] - (s11 + s22 + s33) / 3.0), max_rate)
            strain_rate[0] = r
            strain_rate[1] = r
            strain_rate[2] = r
        return
    if active[SERVO_S0]:
        d = gain * (values[SERVO_S0] - (s11 + s22 + s33) / 3.0)
        for k in range(3):
            strain_rate[k] = _clamp(strain_rate[k] + d, max_rate)
    if active[SERVO_S1MS2]:
        d = gain * (values[SERVO_S1MS2] - 0.5 * (s11 + s22))
        strain_rate[0] = _clamp(strain_rate[0] + d, max_rate)
        strain_rate[1] = _clamp(strain_rate[1] + d, max_rate)
    if active[SERVO_S11]:
        strain_rate[0] = _clamp(strain_rate[0] + gain * (values[SERVO_S11] - s11), max_rate)
    if active[SERVO_S22]:
        strain_rate[1] = _clamp(strain_rate[1] + gain * (values[SERVO_S22] - s22), max_rate)
    if active[SERVO_S33]:
        strain_rate[2] = _clamp(strain_rate[2] + gain * (values[SERVO_S33] - s33), max_rate)
