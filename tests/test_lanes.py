"""The contact laws run four contacts at a time (engine/lanes.py, contact.four_contacts) must
give each contact the bits it gets alone (contact.pair_contact, the laws on floats).

The oracle is the per-pair function itself, run pair by pair: the history each pair carries
must be equal bit for bit, the forces and moments summed on each sphere equal to rounding
(the reference adds them in another order), and the counts of contacts and sliding equal.
The scene has what the lanes must get right: two surface types with their own stiffnesses
and friction, pairs apart (some just parted, whose history must be cleared), carried shear
forces tilted steeply out of the new plane, contacts sliding and sticking, the cell's strain
rate with a Lees-Edwards step, every dashpot variant, and a list whose length leaves a tail.
"""
import numba as nb
import numpy as np
import pytest

from trubal.engine import laws
from trubal.engine.contact import contact_pass, pair_contact
from trubal.engine.lanes import (WIDTH, at, fabs, from_tuple, lane, lanes_below, lanes_from,
                                 lanes_upto, sel, sqrt, take, trunc)
from trubal.engine.laws import dashpots


@nb.njit(error_model="numpy")
def _pair_by_pair(pos, vel, angvel, radius, surface_type, first, second, history, kl, beta,
                  mode, mass, count_prev, lengths, shear_step, strain_rate, dt, force, moment):
    contacts = sliding = 0
    for p in range(first.shape[0]):
        out = pair_contact(np.uint64(p), pos, vel, angvel, radius, surface_type, first, second,
                           history, kl, beta, mode, mass, count_prev, lengths, shear_step,
                           strain_rate, dt)
        if out[0] == 0:
            continue
        contacts += 1
        sliding += out[0] == 2
        i, j = first[p], second[p]
        fx, fy, fz = out[1], out[2], out[3]
        force[j, 0] += fx
        force[j, 1] += fy
        force[j, 2] += fz
        force[i, 0] -= fx
        force[i, 1] -= fy
        force[i, 2] -= fz
        moment[j, 0] += out[4]
        moment[j, 1] += out[5]
        moment[j, 2] += out[6]
        moment[i, 0] += out[7]
        moment[i, 1] += out[8]
        moment[i, 2] += out[9]
    return contacts, sliding


def _scene(seed, n=240):
    rng = np.random.default_rng(seed)
    lengths = np.array([30.0, 24.0, 27.0])
    pos = rng.uniform(0.0, 1.0, (n, 3)) * lengths
    radius = rng.choice([1.6, 2.1], n)
    mass = 1000.0 * radius ** 3
    surface_type = rng.integers(1, 3, n).astype(np.int64)
    vel = rng.normal(0.0, 1e-3, (n, 3))
    angvel = rng.normal(0.0, 1e-4, (n, 3))
    # every pair within 1.15 times the touching distance (some apart), across the faces too
    shear_step = 7.3
    first, second = [], []
    for i in range(n):
        for j in range(i + 1, n):
            d = pos[j] - pos[i]
            if d[1] > 0.5 * lengths[1]:
                d[1] -= lengths[1]
                d[0] -= shear_step
            elif d[1] < -0.5 * lengths[1]:
                d[1] += lengths[1]
                d[0] += shear_step
            d[0] -= lengths[0] * np.round(d[0] / lengths[0])
            d[2] -= lengths[2] * np.round(d[2] / lengths[2])
            if np.linalg.norm(d) < 1.15 * (radius[i] + radius[j]):
                first.append(i)
                second.append(j)
    first, second = np.array(first, np.int64), np.array(second, np.int64)
    if first.shape[0] % WIDTH == 0:                # leave a tail for the pairs alone
        first, second = first[:-1], second[:-1]
    pairs = first.shape[0]
    history = np.zeros((pairs, laws.HISTORY_WIDTH))
    carried = rng.random(pairs) < 0.8
    history[carried, laws.SHEAR:laws.SHEAR + 3] = rng.normal(0.0, 40.0, (carried.sum(), 3))
    history[carried, laws.NORMAL] = rng.uniform(10.0, 500.0, carried.sum())
    history[carried, laws.SLIDING] = (rng.random(carried.sum()) < 0.3).astype(float)
    tables = {"normal_stiffness": np.array([[0, 0, 0], [0, 2e5, 1e5], [0, 1e5, 5e4]], float),
              "shear_stiffness": np.array([[0, 0, 0], [0, 1.5e5, 8e4], [0, 8e4, 3e4]], float),
              "friction": np.array([[0, 0, 0], [0, 0.5, 0.2], [0, 0.2, 1e-3]], float),
              "rolling_friction": np.zeros((3, 3))}
    strain_rate = np.array([1e-4, -2e-4, 5e-5, 3e-4])
    return (pos, vel, angvel, radius, surface_type, first, second, history, tables, mass,
            lengths, shear_step, strain_rate)


@pytest.mark.parametrize("beta, mode", [(0.0, dashpots.NORMAL)] + [
    (0.02, m) for m in (dashpots.IMPLICIT, dashpots.BALL, dashpots.NORMAL, dashpots.INCREMENT)])
def test_four_contacts_at_once_give_each_the_bits_it_gets_alone(beta, mode):
    (pos, vel, angvel, radius, surface_type, first, second, history, tables, mass, lengths,
     shear_step, strain_rate) = _scene(5)
    kl = laws.kernel_laws(tables, None)
    n = pos.shape[0]
    count_prev = np.random.default_rng(1).integers(0, 6, n).astype(np.int64)
    dt = 0.05
    h_ref = history.copy()
    f_ref, m_ref = np.zeros((n, 3)), np.zeros((n, 3))
    ref = _pair_by_pair(pos, vel, angvel, radius, surface_type, first, second, h_ref, kl, beta,
                        mode, mass, count_prev, lengths, shear_step, strain_rate, dt, f_ref,
                        m_ref)
    h = history.copy()
    f, m = np.zeros((n, 3)), np.zeros((n, 3))
    start = np.searchsorted(first, np.arange(n + 1))
    out = contact_pass(pos, vel, angvel, radius, surface_type, start, first, second, h, kl,
                       beta, mode, mass, count_prev, np.zeros(n, np.int64), lengths,
                       shear_step, strain_rate, dt, f, m, np.zeros((3, 3)))
    assert (out[0], out[1]) == ref
    # the scene has what the lanes must get right
    apart = h_ref[:, laws.NORMAL] == 0.0
    assert 0 < apart.sum() < len(apart) and (history[apart, laws.NORMAL] != 0.0).any()
    assert 0 < ref[1] < ref[0]                               # some slide, some stick
    assert first.shape[0] % WIDTH != 0
    assert np.array_equal(h, h_ref)
    scale = np.abs(f_ref).max()
    np.testing.assert_allclose(f, f_ref, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(m, m_ref, rtol=0, atol=1e-12 * np.abs(m_ref).max())


@nb.njit(error_model="numpy")
def _expression(x, y):
    a = sqrt(x * y + 1.0) / (y - 0.5)
    a = sel(a > 1.0, a - x, -a * 2.0)
    a -= 3.0 * x
    a = sel((x == y) | (y > 1e300) | False, a + trunc(y), fabs(a) - trunc(x * 2.5))
    return sel((x > 0.0) & (y < 2.0) & True, a, x / y)


@nb.njit(error_model="numpy")
def _in_lanes(x, y):
    out = np.empty(WIDTH)
    k_all = lanes_from(0)
    v = _expression(from_tuple(take(x, k_all)), from_tuple(take(y, k_all)))
    for k in range(WIDTH):
        out[k] = lane(v, k)
    return out


@nb.njit(error_model="numpy")
def _alone(x, y):
    out = np.empty(WIDTH)
    for k in range(WIDTH):
        out[k] = _expression(x[k], y[k])
    return out


def test_a_lane_computes_what_a_float_does_to_the_bit():
    rng = np.random.default_rng(3)
    specials = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 0.5, 1e-300, -1e300])
    for _ in range(200):
        x = np.where(rng.random(WIDTH) < 0.2, rng.choice(specials, WIDTH),
                     rng.normal(0, 3, WIDTH))
        y = np.where(rng.random(WIDTH) < 0.2, rng.choice(specials, WIDTH),
                     rng.normal(0, 3, WIDTH))
        a, b = _in_lanes(x, y), _alone(x, y)
        assert np.array_equal(a, b, equal_nan=True)
        finite = ~np.isnan(a)
        assert np.array_equal(np.signbit(a[finite]), np.signbit(b[finite]))   # -0.0 too


@nb.njit
def _range_lanes(p, end):
    idx = lanes_upto(p, end - 1)
    inside = lanes_below(p, end)
    outside = ~inside
    out = np.empty((3, WIDTH))
    v = sel(inside, 1.0, 0.0)
    w = sel(outside, 1.0, 0.0)
    for k in range(WIDTH):
        out[0, k] = idx[k]
        out[1, k] = lane(v, k)
        out[2, k] = lane(w, k)
    return out


@pytest.mark.parametrize("p, end", [(0, 4), (8, 10), (5, 6), (12, 100)])
def test_the_last_lanes_of_a_range_repeat_its_last_pair_and_are_masked(p, end):
    """A range's last group: the lanes past its end read its last pair and are masked off."""
    out = _range_lanes(p, end)
    want = [min(p + k, end - 1) for k in range(WIDTH)]
    assert out[0].tolist() == want
    assert out[1].tolist() == [1.0 if p + k < end else 0.0 for k in range(WIDTH)]
    assert (out[1] + out[2]).tolist() == [1.0] * WIDTH


@nb.njit
def _read_at(arr, k):
    got = at(arr, from_tuple(k))
    return np.array([lane(got, n) for n in range(WIDTH)])


def test_a_read_by_whole_numbers_in_lanes_is_each_lanes_element():
    arr = np.arange(10.0) * 1.5 - 3.0
    k = (7.0, 0.0, 9.0, 7.0)
    assert np.array_equal(_read_at(arr, k), arr[[7, 0, 9, 7]])
