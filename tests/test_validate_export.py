"""bench/validate.py's export of the thesis's compaction start (no yade needed)."""
import math

import numpy as np
import pytest

from bench import validate


def test_export_copies_the_start_sphere_for_sphere():
    sim = validate.start_sample(0)
    start = validate.export_start(sim, cycles=10, keep=(5, 50))
    s = sim.scene.spheres
    assert np.array_equal(np.array(start["position"]), s.position)
    assert sorted(set(start["radius"])) == [10.0, 15.0]
    assert start["radius"].count(15.0) == 100 and start["radius"].count(10.0) == 200
    r = np.array(start["radius"])
    m = np.array(start["mass"])
    assert np.allclose(m, validate.DENSITY * 4.0 / 3.0 * math.pi * r ** 3, rtol=1e-12)
    assert np.allclose(start["inertia"], 0.4 * m * r ** 2, rtol=1e-12)
    assert start["dt"] == sim.time_step()
    assert (start["kn"], start["ks"], start["mu"]) == (validate.KN, validate.KS, validate.MU)
    assert start["strain_rate"] == [validate.RATE] * 3
    assert start["keep_centres"] == [5]          # only cycles that the run reaches
    # YADE's FrictMat per radius: Kn = 2 E1 R1 E2 R2 / (E1 R1 + E2 R2) with E = kn / R
    # (kn to rounding: kn / R * R need not give kn's last bit)
    e = {q: start["kn"] / q for q in (10.0, 15.0)}
    for a in (10.0, 15.0):
        for b in (10.0, 15.0):
            kn = 2 * e[a] * a * e[b] * b / (e[a] * a + e[b] * b)
            assert kn == pytest.approx(start["kn"], rel=1e-15)


def test_seeds_give_other_samples():
    a = validate.start_sample(validate.SEEDS[0]).scene.spheres.position
    b = validate.start_sample(validate.SEEDS[1]).scene.spheres.position
    # no centre of one sample is (nearly) a centre of the other
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    assert d.min() > 1e-6


def test_export_refuses_a_shear_rate():
    sim = validate.start_sample(0)
    sim.set_strain_rate(0.0, 0.0, 0.0, 1e-3)
    with pytest.raises(ValueError):
        validate.export_start(sim)


def test_reference_stepper_is_trubal_to_the_bit_past_the_first_sliding_contact():
    """bench/reference_stepper.py writes trubal's formulation again, testing every pair every
    step and with no list, no blocks and no space order: through the first contacts (cycle
    37) and the first sliding one (cycle 130) to cycle 250 it gives trubal's counts and
    centres bit for bit, and its stress to the rounding of the sum's order; a YADE switch
    (the lever arm r - overlap/2) departs from it."""
    from bench import reference_stepper
    cycles = 250
    sim = validate.start_sample(0)
    start = validate.export_start(sim, cycles=cycles, keep=(100, 250))
    ours = validate.run_trubal(sim, cycles, keep=(100, 250))
    ref = reference_stepper.run(start)
    assert ref["contacts"] == ours["contacts"]
    assert ref["sliding"] == ours["sliding"] and max(ours["sliding"]) > 0
    a, b = np.array(ref["stress"]), np.array(ours["stress"])
    scale = np.abs(b).max(axis=(1, 2))[:, None, None] + 1e-300
    assert (np.abs(a - b) / scale).max() < 1e-14
    for k in ("100", "250"):
        assert np.array_equal(np.array(ref["centres"][k]), np.array(ours["centres"][k]))
    arm = reference_stepper.run(start, switches=reference_stepper.ARM)
    assert not np.array_equal(np.array(arm["centres"]["250"]), np.array(ours["centres"]["250"]))
