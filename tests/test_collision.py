"""Head-on binary collision against the linear spring-dashpot solution."""
import math

import pytest

from helpers import collide


def test_elastic_collision_duration_and_restitution():
    T, e, m_eff, dt, _ = collide(0.01, 0.0)
    expected = math.pi / math.sqrt(1e6 / m_eff)
    assert abs(T - expected) <= 2 * dt
    assert abs(T - expected) / expected < 0.01
    assert e == pytest.approx(1.0, abs=2e-3)


def test_damped_collision_matches_spring_dashpot():
    frac = 0.05
    T, e, m_eff, dt, sim = collide(0.01, frac)
    k = 1e6
    beta = sim.scene.damping.stiffness_coefficient
    c = beta * k
    # the semi-implicit dashpot of one contact per sphere: c / (1 + c dt (1/m1 + 1/m2))
    c_eff = c / (1.0 + c * dt * 2.0 / sim.scene.spheres.mass[0])
    assert c_eff == pytest.approx(c, rel=0.01)
    wd = math.sqrt(k / m_eff - (c_eff / (2 * m_eff)) ** 2)
    zeta = c_eff / (2 * math.sqrt(k * m_eff))
    assert abs(T - math.pi / wd) / (math.pi / wd) < 0.01
    e_expected = math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2))
    assert -e == pytest.approx(-e_expected, rel=0.02)
    assert e < 0.99   # the dashpot really removed energy
