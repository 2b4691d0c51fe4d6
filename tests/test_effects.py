"""Every effect of engine/effects.py, switched on alone, acts, and gives the same bits in every
step loop: a loop that left an effect out would differ from the phase-by-phase serial run."""
import copy

import numba
import numpy as np
import pytest

from trubal.engine import effects
from trubal.engine import simulation as simmod

from test_threads import jiggled_fcc, state

STEPS = 12


def _walls(sim):
    ly = sim.scene.cell.lengths[1]
    sim.set_wall_positions(0.2 * ly, 0.8 * ly)
    sim.set_wall_gain(1e-9)
    sim.set_wall_max_velocity(1e-3)
    sim.set_wall_stress(-1e4)


def _fix(sim):
    for k in range(0, 40, 3):
        sim.set_fixity([1, 1, 1, 0, 0, 0], index=k)


# what switches each effect on (and the Cycle's targets); a new effect needs a case here
CASES = {
    "contacts": (lambda sim: None, None),
    "dashpots": (lambda sim: sim.set_damping(0.3, 1.0, 1, 0), None),
    "mass damping": (lambda sim: sim.set_damping(0.3, 1.0, 0, 1), None),
    "gravity": (lambda sim: sim.set_gravity(0.0, 0.0, -100.0), None),
    "fixity": (_fix, None),
    "servo": (lambda sim: sim.set_servo_gain(1e-7, 1e-3), {"S0": -1e5}),
    "strain": (lambda sim: sim.set_strain_rate(1e-3, 0.0, -1e-3, 5e-4), None),
    "walls": (_walls, None),
    "lubrication": (lambda sim: sim.set_lubrication(1.0, "closed"), None),
}


def test_every_effect_has_a_case():
    assert set(CASES) == {e.name for e in effects.EFFECTS}


def _run(sim, threads, targets):
    sim = copy.deepcopy(sim)
    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        sim.cycle(STEPS, targets)
    finally:
        numba.set_num_threads(old)
    return sim


@pytest.fixture(scope="module")
def scene():
    sim = jiggled_fcc()
    sim.set_damping(0.0, 1.0, 1, 1)       # (jiggled_fcc damps: here each effect alone)
    assert sim.scene.spheres.count >= simmod.THREADED_FROM
    _run(sim, 2, None)       # a parallel loop has run: numba knows its threading layer
    if simmod._threads_now() < 2:
        pytest.skip("no threading layer that runs two threads at once")
    return sim


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two threads")
@pytest.mark.parametrize("name", [e.name for e in effects.EFFECTS])
def test_each_effect_acts_and_every_loop_carries_it(scene, name, monkeypatch):
    switch, targets = CASES[name]
    on = copy.deepcopy(scene)
    switch(on)
    effect = next(e for e in effects.EFFECTS if e.name == name)
    threaded = _run(on, 2, targets)
    # the one-parallel-loop runner takes exactly the scenes whose effects it carries
    assert threaded.last_loop == ("blocks" if effect.blocks else "phases")
    assert name in threaded.last_effects
    monkeypatch.setattr(simmod, "THREADED_FROM", 10 ** 9)
    serial = _run(on, 1, targets)
    assert serial.last_loop == "phases" and serial._threaded is None
    for a, b in zip(state(threaded), state(serial)):
        assert np.array_equal(a, b)
    if name != "contacts":
        plain = _run(scene, 1, None)
        assert not all(np.array_equal(a, b) for a, b in zip(state(plain), state(serial))), \
            f"{name} changed nothing"
