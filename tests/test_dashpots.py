"""The ways of writing the stiffness-proportional contact dashpots (DAmping ... DASHPOT v):
each against the spring-dashpot closed form, the Coulomb cap and the undamped springs, and the
explicit ones' stability limit, save and restart, and snapshots written before the choice."""
import io
import json
import math

import numpy as np
import pytest

from trubal.engine import snapshot
from trubal.engine.laws.dashpots import EXPLICIT_DASHPOT_LIMITS, VARIANTS
from trubal.engine.simulation import Simulation
from trubal.session import Options, Session, SessionError

from helpers import collide, material

K = 1e6
RADIUS = 1.0
DENSITY = 1000.0


def pair(variant, frac=0.05, freq=1.0, mu=0.0, gap=0.01, fraction_of_critical=0.002):
    """Two spheres of radius 1 on a line along x, stiffness-proportional damping only."""
    sim = Simulation([100.0, 100.0, 100.0], 2, 0)
    material(sim, K, K, mu, RADIUS, DENSITY)
    if frac:
        sim.set_damping(frac, freq, 1, 0, variant)
    sim.set_time_step_fraction(fraction_of_critical)
    sim.create(50.0 - RADIUS - gap / 2, 50.0, 50.0, 1, 1)
    sim.create(50.0 + RADIUS + gap / 2, 50.0, 50.0, 1, 1)
    return sim


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_every_variant_gives_the_spring_dashpot_restitution_head_on(variant):
    """Head on, every variant is the dashpot c = beta kn on the normal spring: duration
    pi / omega_d and restitution exp(-zeta pi / sqrt(1 - zeta^2)) of the closed form."""
    T, e, m_eff, _dt, sim = collide(0.01, 0.05, dashpot=variant)
    c = sim.scene.damping.stiffness_coefficient * K
    zeta = c / (2 * math.sqrt(K * m_eff))
    assert 0.1 < zeta < 0.5                       # a clearly damped collision
    wd = math.sqrt(K / m_eff) * math.sqrt(1 - zeta ** 2)
    assert T == pytest.approx(math.pi / wd, rel=0.01)
    assert e == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)), rel=0.02)


def _slide(variant, frac=0.05):
    """Two overlapping spheres, the second moving fast across the first: one step."""
    sim = pair(variant, frac=frac, mu=0.3, gap=-0.01)
    sim.scene.spheres.velocity[1, 1] = 100.0      # ks v dt far past mu Fn in one step
    sim.cycle(1)
    c = sim.scene.contacts
    p = int(np.argmax(c.normal_force))
    f = sim.scene.spheres.force[1]
    return f, float(c.normal_force[p]), int(c.sliding[p])


def test_ball_has_no_shear_dashpot_while_sliding():
    """Sliding, the tangential force of BALL's dashpots (and of the normal dashpot alone) is
    exactly the Coulomb cap mu Fn; the implicit shear dashpot adds to it."""
    for variant in ("ball", "normal"):
        f, fn, sliding = _slide(variant)
        assert sliding == 1
        assert math.hypot(f[1], f[2]) == pytest.approx(0.3 * fn, rel=1e-12)
    f, fn, sliding = _slide("implicit")
    assert sliding == 1
    assert math.hypot(f[1], f[2]) > 1.5 * 0.3 * fn


def test_ball_shear_dashpot_acts_while_sticking_and_normal_has_none():
    """A contact that sticks: the normal variant's tangential force is the undamped spring's
    to the last bit; BALL adds beta ks v_t, exactly (explicit)."""
    def stick(variant, frac):
        sim = pair(variant, frac=frac, mu=1e6, gap=-0.01)
        sim.scene.spheres.velocity[1, 1] = 1e-3
        sim.cycle(1)
        return sim.scene.spheres.force[1, 1], sim
    undamped, _ = stick("normal", 0.0)
    normal, _ = stick("normal", 0.05)
    ball, sim = stick("ball", 0.05)
    assert normal == undamped
    beta = sim.scene.damping.stiffness_coefficient
    # v_t of the contact point: the second sphere's velocity, nothing turns yet
    assert ball - undamped == pytest.approx(-beta * K * 1e-3, rel=1e-9)


def deck(variant, frac):
    return ["start 240 240 240 27 305 0", "rad 10 1", "rad 15 2", "gen 100 2 1",
            "gen 200 1 1", "sh 2e8 1 1", "no 2e8 1 1", "fric 0.3 1 1",
            f"damp .5 .25 0 0 dashpot {variant}", "dens 1000 1", "dens 1000 2",
            f"frac {frac}", "grid -1e-2 -1e-2 -1e-2 0 0 0"]


def session(tmp_path):
    return Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))


@pytest.mark.parametrize("variant", ["ball", "increment"])
def test_explicit_shear_dashpots_are_refused_past_their_limit(tmp_path, variant):
    """The thesis's deck (FRAction 0.05) loads BALL's explicit shear dashpots past the limit:
    Cycle is refused with the largest FRAction that would do, which is then accepted."""
    s = session(tmp_path)
    for line in deck(variant, 0.05):
        s.execute(line)
    with pytest.raises(SessionError) as e:
        s.execute("c 5")
    assert f"DASHPOT {variant} is unstable" in e.value.message
    assert s.sim.scene.cycle == 0
    m = s.sim.scene.spheres.mass.min()
    beta = s.sim.scene.damping.stiffness_coefficient
    load = 3.5 * beta * 2e8 * s.sim.time_step() * 2 / m
    assert f"{load:.3g}" in e.value.message
    largest = 0.05 * EXPLICIT_DASHPOT_LIMITS[VARIANTS[variant]] / load
    assert f"FRAction {largest:.3g} or less" in e.value.suggestion
    s.execute(f"frac {largest * 1.01:g}")
    with pytest.raises(SessionError):
        s.execute("c 5")
    s.execute(f"frac {largest * 0.99:g}")
    s.execute("c 5")
    assert s.sim.scene.cycle == 5


@pytest.mark.parametrize("variant", ["normal", "implicit"])
def test_the_stable_variants_run_the_thesis_time_step(tmp_path, variant):
    s = session(tmp_path)
    for line in deck(variant, 0.05):
        s.execute(line)
    s.execute("c 5")
    assert s.sim.scene.cycle == 5


def test_the_keyword_is_checked_kept_shown_saved_and_restarted(tmp_path):
    s = session(tmp_path)
    for line in deck("ball", 0.02):
        s.execute(line)
    with pytest.raises(SessionError) as e:
        s.execute("damp .5 .25 0 0 dashpot bal")
    assert "implicit, ball, normal, increment" in e.value.message
    s.execute("damp .5 .25 0 0")            # without DASHPOT the variant stays
    s.execute("c 20")
    s.execute("pr i")
    assert "ball dashpots" in s.out.getvalue()
    s.execute("save ball.sav")
    s.execute("c 30")
    s2 = session(tmp_path)
    s2.execute("restart ball.sav")
    assert s2.sim.scene.damping.dashpot == VARIANTS["ball"]
    s2.execute("c 30")
    assert np.array_equal(s2.sim.scene.spheres.position, s.sim.scene.spheres.position)
    assert np.array_equal(s2.sim.scene.contacts.shear_force, s.sim.scene.contacts.shear_force)


def test_default_is_the_normal_dashpot_and_older_snapshots_keep_the_implicit(tmp_path):
    """A new scene takes the explicit normal dashpot; a snapshot saved before the choice
    existed was run with the implicit ones, and restarts with them."""
    s = session(tmp_path)
    s.execute("start 60 60 60 27 10 0")
    s.execute("damp .5 .25 0 0")
    assert s.sim.scene.damping.dashpot == VARIANTS["normal"]
    sim = pair("ball")
    path = tmp_path / "new.sav"
    sim.save(str(path))
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(arrays["meta"].tobytes())
    assert meta["damping"]["dashpot"] == VARIANTS["ball"]
    del meta["damping"]["dashpot"]
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    arrays.pop("checksum")
    arrays["checksum"] = snapshot._checksum(arrays)
    old = tmp_path / "old.sav"
    with open(old, "wb") as fh:
        np.savez(fh, **arrays)
    restored, _extra = Simulation.from_snapshot(str(old))
    assert restored.scene.damping.dashpot == VARIANTS["implicit"]
