"""Servo control reaches and holds its target."""
import copy

import numpy as np
import pytest

from helpers import random_assembly


@pytest.fixture(scope="module")
def packed():
    return random_assembly()


def test_mean_stress_servo_converges_mode1(packed):
    sim = copy.deepcopy(packed)
    sim.set_servo_mode(1)
    sim.set_servo_gain(3e-8, 2e-2)
    sim.set_damping(0.7, 5.0, 0, 1)
    for _ in range(30):
        sim.cycle(200, {"S0": -8e5})
    m = sim.measure()
    assert m["mean_stress"] == pytest.approx(-8e5, rel=0.01)
    assert m["unbalanced_force"] < 0.01


def test_mean_stress_servo_converges_mode0(packed):
    sim = copy.deepcopy(packed)
    sim.set_servo_gain(2e-8, 2e-2)
    sim.set_damping(0.7, 5.0, 0, 1)
    seen = []
    for _ in range(25):
        sim.cycle(200, {"S0": -8e5})
        seen.append(sim.measure()["mean_stress"])
    np.testing.assert_allclose(seen[-5:], -8e5, rtol=0.03)


def test_lateral_servo_holds_during_axial_compression(packed):
    sim = copy.deepcopy(packed)
    sim.set_servo_mode(1)
    sim.set_servo_gain(3e-8, 2e-2)
    sim.set_damping(0.7, 5.0, 0, 1)
    for _ in range(30):
        sim.cycle(200, {"S0": -8e5})
    sim.set_servo_mode(0)
    sim.set_servo_gain(1e-8, 2e-2)
    sim.set_strain_rate(0.0, 0.0, -5e-3, 0.0)
    lateral = []
    for _ in range(12):
        sim.cycle(200, {"S1MS2": -8e5})
        m = sim.measure()
        lateral.append(0.5 * (m["s11"] + m["s22"]))
    np.testing.assert_allclose(lateral[2:], -8e5, rtol=0.03)
    assert m["deviator"] < -0.1 * 8e5   # axial stress grew (compression negative)
    assert m["e33"] < -0.005


def test_servo_refuses_conflicting_targets(packed):
    from trubal.engine.simulation import EngineError
    sim = copy.deepcopy(packed)
    with pytest.raises(EngineError, match="fight"):
        sim.cycle(1, {"S0": -1e5, "S11": -1e5})
    sim.set_servo_mode(1)
    with pytest.raises(EngineError, match="mode 1"):
        sim.cycle(1, {"S11": -1e5})


@pytest.mark.parametrize("key,axis", [("S11", 0), ("S22", 1), ("S33", 2)])
def test_one_normal_stress_servo_reaches_its_target(packed, key, axis):
    """A single normal stress under servo (mode 0), the other axes held: that stress reaches
    its target, and only its own strain rate moves."""
    sim = copy.deepcopy(packed)
    sim.set_servo_gain(2e-8, 2e-2)
    sim.set_damping(0.7, 5.0, 0, 1)
    seen = []
    for _ in range(25):
        sim.cycle(200, {key: -8e5})
        seen.append(sim.measure()[f"s{axis + 1}{axis + 1}"])
    np.testing.assert_allclose(seen[-5:], -8e5, rtol=0.03)
    rates = sim.scene.cell.strain_rate
    others = [k for k in range(3) if k != axis]
    assert not np.any(rates[others]) and rates[axis] != 0.0


def test_lateral_servo_moves_both_lateral_rates_alike(packed):
    """S1MS2 controls the mean of s11 and s22 with one correction applied to ed11 and ed22
    alike (the thesis's lateral servo), leaving ed33 as GRID set it."""
    sim = copy.deepcopy(packed)
    sim.set_servo_gain(1e-8, 2e-2)
    sim.set_strain_rate(0.0, 0.0, -5e-3, 0.0)
    for _ in range(4):
        sim.cycle(100, {"S1MS2": -8e5})
        rates = sim.scene.cell.strain_rate
        assert rates[0] != 0.0 and rates[0] == rates[1], rates
        assert rates[2] == -5e-3


def test_lateral_servo_adds_one_correction_to_unequal_rates(packed):
    """Started from unequal lateral rates, the S1MS2 servo adds the same correction to each
    (mode 0 integrates the error into both): their difference stays what GRID made it."""
    sim = copy.deepcopy(packed)
    sim.set_servo_gain(1e-9, 2e-2)
    sim.set_strain_rate(1e-3, -1e-3, -5e-3, 0.0)
    sim.cycle(3, {"S1MS2": -8e5})           # (few steps: no rate reaches edmax yet)
    ed11, ed22, ed33 = sim.scene.cell.strain_rate[:3]
    assert ed11 != 1e-3, "the servo made no correction"
    assert max(abs(ed11), abs(ed22)) < 2e-2
    assert ed11 - ed22 == pytest.approx(2e-3, rel=1e-9)
    assert ed33 == -5e-3
