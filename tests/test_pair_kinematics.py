"""One step of many independent contacts against rigid-body kinematics and Coulomb's law,
through the serial contact pass and through the threaded one (the pairs between threads'
blocks have a contact body of their own there, so both must be held to the same oracle).

Each pair gets a random line of centres, overlap, velocities, spins and (for some) a carried
shear force, in a cell with an affine strain rate. After one step (each velocity and spin
component held or free at random), each contact must carry
    normal force  kn * overlap,
    shear force   s0 - ks * t * dt, capped at mu * kn * overlap,
where t is the tangential part of the velocity of j's contact point relative to i's,
    vj - vi + L d - rj (wj x n) - ri (wi x n),
L the velocity gradient of the cell's strain rates (simple shear at 2 ed12, the rate at which
the periodic images slide; tests/test_invariants.py), and each sphere the resultant and
moment of its contact's forces. Pairs just parted keep no force. A free component takes
the step's force or moment (v + F dt / m, no damping), a held one keeps its value, and each
sphere moves by (v + L x) dt and turns by w dt."""
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

from trubal.engine import simulation as simmod
from trubal.engine.simulation import Simulation

RADII = (0.8, 1.0, 1.25)            # one per size type
KN, KS = 1e6, 4e5
MU = (0.5, 1e-4)                     # surface type 1 sticks, type 2 slides
RATES = (1e-3, -2e-3, 5e-4, 1.5e-3)  # ed11, ed22, ed33, ed12
SPACING = 10.0


def scene(pairs, seed=11):
    """``pairs`` far-apart pairs in one layer: sphere k just below a plane between bins of
    the space sort (Simulation.sort_spheres: slab by slab in z), its partner k + pairs above
    it, so that the sort keeps every first sphere before every second one and the threaded
    pass's two blocks are joined by most of the pairs."""
    side = int(np.ceil(np.sqrt(pairs)))
    height = 8 * 2.0 * max(RADII)         # eight sort bins of one largest diameter
    sim = Simulation([side * SPACING, side * SPACING, height], 2 * pairs, 0)
    for t, r in enumerate(RADII, start=1):
        sim.set_radius(r, t)
        sim.set_density(1000.0 * t, t)
    for a in (1, 2):
        for b in (1, 2):
            sim.set_normal_stiffness(KN, a, b)
            sim.set_shear_stiffness(KS, a, b)
            sim.set_friction(MU[0] if a == b == 1 else MU[1], a, b)
    rng = np.random.default_rng(seed)
    size = rng.integers(1, 4, (pairs, 2))
    surf = np.where(np.arange(pairs) % 3 == 2, 2, 1)
    # lines of centres rising at least 0.3 in z, in every direction around it
    up = rng.uniform(0.3, 1.0, pairs)
    turn = rng.uniform(0.0, 2.0 * np.pi, pairs)
    across = np.sqrt(1.0 - up ** 2)
    normal = np.stack((across * np.cos(turn), across * np.sin(turn), up), axis=1)
    r = np.array(RADII)[size - 1]
    # overlaps of 0.2% to 2% of the smaller radius; every seventh pair just apart
    gap = -rng.uniform(0.002, 0.02, pairs) * r.min(1)
    gap[::7] = 1e-4
    grid = np.array([[i, j] for i in range(side) for j in range(side)][:pairs], float)
    sites = np.column_stack((grid * SPACING + 3.0, np.full(pairs, height / 2.0 - 0.05)))
    ends = sites + normal * (r.sum(1) + gap)[:, None]
    for k in range(pairs):
        sim.create(*sites[k], int(size[k, 0]), int(surf[k]))
    for k in range(pairs):
        sim.create(*ends[k], int(size[k, 1]), int(surf[k]))
    sim.set_time_step_fraction(0.2)
    sim.set_strain_rate(*RATES)
    sim.cycle(1)                       # builds the list; then the state to check from
    s, c = sim.scene.spheres, sim.scene.contacts
    # each velocity and spin component held or free at random; a free one takes the step's
    # force (no damping), a held one keeps its value
    s.fixity[:] = rng.integers(0, 2, s.fixity.shape)
    s.velocity[:] = rng.normal(0.0, 2e-3, s.velocity.shape)
    s.angular_velocity[:] = rng.normal(0.0, 2e-3, s.angular_velocity.shape)
    first = np.asarray(c.first)
    second = np.asarray(c.second)
    assert first.size == pairs and first.max() < pairs <= second.min(), "not the pairs built"
    # a carried shear force for some sticking pairs (in their tangent plane), and a force
    # left over on the pairs that have just parted
    d = s.position[second] - s.position[first]
    n = d / np.linalg.norm(d, axis=1)[:, None]
    carried = rng.normal(0.0, 1e-3, (first.size, 3))
    carried -= (carried * n).sum(1)[:, None] * n
    carried[np.arange(first.size) % 2 == 0] = 0.0
    c.shear_force[:] = carried
    apart = np.linalg.norm(d, axis=1) >= s.radius[first] + s.radius[second]
    c.normal_force[apart] = 1.0
    assert apart.sum() >= pairs // 8 and (~apart).sum() >= pairs // 2
    return sim


def velocity_gradient(sim):
    """L of the cell's strain rates: simple shear at 2 ed12."""
    e11, e22, e33, e12 = sim.scene.cell.strain_rate
    return np.array([[e11, 2.0 * e12, 0.0], [0.0, e22, 0.0], [0.0, 0.0, e33]])


def expected(sim):
    """Forces, resultants and moments after one step, from the state before it."""
    s, c = sim.scene.spheres, sim.scene.contacts
    i, j = np.asarray(c.first), np.asarray(c.second)
    d = s.position[j] - s.position[i]
    dist = np.linalg.norm(d, axis=1)
    n = d / dist[:, None]
    ri, rj = s.radius[i], s.radius[j]
    overlap = ri + rj - dist
    touching = overlap > 0.0
    gradient = velocity_gradient(sim)
    v = (s.velocity[j] - s.velocity[i] + d @ gradient.T
         - rj[:, None] * np.cross(s.angular_velocity[j], n)
         - ri[:, None] * np.cross(s.angular_velocity[i], n))
    t = v - (v * n).sum(1)[:, None] * n
    fn = np.where(touching, KN * overlap, 0.0)
    shear = c.shear_force - KS * t * sim.time_step()
    mu = np.where(s.surface_type[i] == 1, MU[0], MU[1])
    size = np.linalg.norm(shear, axis=1)
    cap = np.minimum(1.0, mu * fn / np.maximum(size, 1e-300))
    shear = np.where(touching[:, None], shear * cap[:, None], 0.0)
    sliding = touching & (size > mu * fn)
    pair_force = fn[:, None] * n + shear          # on j
    force = np.zeros_like(s.position)
    np.add.at(force, j, pair_force)
    np.add.at(force, i, -pair_force)
    moment = np.zeros_like(s.position)
    arm = np.cross(n, shear)
    np.add.at(moment, j, -rj[:, None] * arm)
    np.add.at(moment, i, -ri[:, None] * arm)
    return fn, shear, sliding, force, moment


def errors(pairs):
    """Largest errors of one step of scene(pairs) against expected(), each relative to the
    largest value of its kind, and how many pairs joined spheres of different blocks."""
    sim = scene(pairs)
    fn, shear, sliding, force, moment = expected(sim)
    # held spheres move with their velocity plus the cell's affine field, and turn with
    # their spin (none of these centres is near a face, so nothing folds)
    s = sim.scene.spheres
    gradient = velocity_gradient(sim)
    dt = sim.time_step()
    held = s.fixity.astype(bool)
    velocity = np.where(held[:, :3], s.velocity, s.velocity + force * dt / s.mass[:, None])
    spin = np.where(held[:, 3:], s.angular_velocity,
                    s.angular_velocity + moment * dt / s.inertia[:, None])
    start, turned = s.position.copy(), s.rotation.copy()
    moved = (velocity + s.position @ gradient.T) * dt
    spun = spin * dt
    sim.cycle(1)
    s, c = sim.scene.spheres, sim.scene.contacts
    threaded = sim._threaded
    # pairs whose spheres' forces are summed on different threads
    cross = 0 if threaded is None else int(np.count_nonzero(
        np.searchsorted(threaded.bounds, c.first, side="right")
        != np.searchsorted(threaded.bounds, c.second, side="right")))

    def rel(a, b):
        return float(np.abs(a - b).max() / np.abs(b).max())
    return {"normal": rel(c.normal_force, fn), "shear": rel(c.shear_force, shear),
            "force": rel(s.force, force), "moment": rel(s.moment, moment),
            "moved": rel(s.position - start, moved), "turned": rel(s.rotation - turned, spun),
            "velocity": rel(s.velocity, velocity), "spin": rel(s.angular_velocity, spin),
            "sliding_wrong": int((c.sliding.astype(bool) != sliding).sum()),
            "sliding": int(sliding.sum()), "cross": cross,
            "threads": numba.get_num_threads()}


def check(e, cross):
    # (the contacts see the positions before the step moves them: only rounding differs)
    for what in ("normal", "shear", "force", "moment"):
        assert e[what] < 1e-9, (what, e)
    for what in ("moved", "turned", "velocity", "spin"):   # (positions: rounding of x)
        assert e[what] < 1e-7, (what, e)
    assert e["sliding_wrong"] == 0 and e["sliding"] > 10, e
    if cross:
        assert e["cross"] > 50, ("too few pairs between blocks", e)


def test_serial_pass_matches_kinematics_and_coulomb():
    pairs = 60
    assert 2 * pairs < simmod.THREADED_FROM
    check(errors(pairs), cross=False)


def test_threaded_pass_matches_kinematics_and_coulomb(tmp_path):
    """With two threads (in a child process where this one's pool has one), so that pairs
    between the two blocks go through the threaded pass's own contact body."""
    pairs = simmod.THREADED_FROM // 2 + 12
    if numba.config.NUMBA_NUM_THREADS >= 2:
        old = numba.get_num_threads()
        numba.set_num_threads(2)
        try:
            e = errors(pairs)
        finally:
            numba.set_num_threads(old)
    else:
        code = ("import json, sys\nimport test_pair_kinematics as t\n"
                f"print(json.dumps(t.errors({pairs})))\n")
        here = os.path.dirname(__file__)
        env = dict(os.environ, NUMBA_NUM_THREADS="2",
                   PYTHONPATH=os.pathsep.join([here, os.path.dirname(here)]))
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
        import json
        e = json.loads(done.stdout.splitlines()[-1])
    assert e["threads"] == 2, e
    check(e, cross=True)
