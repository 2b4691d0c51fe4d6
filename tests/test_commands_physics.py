"""The commands of the TRUBAL 1.51 set beyond the core, checked against physics: HERTZ,
PRObe, Fix, Zero, RESet, GRAvity, 2-D, WALL, Window, Plot, CReat, Iset/Rset, Cycle RING."""
import io
import math
from pathlib import Path

import numpy as np
import pytest

from helpers import lattice, material
from trubal.batch import run_deck
from trubal.engine.simulation import EngineError, Simulation
from trubal.probe import probe
from trubal.session import Options, Session, SessionError

EXAMPLES = Path(__file__).resolve().parent.parent / "inputs" / "examples"


def session(tmp_path):
    out, err = io.StringIO(), io.StringIO()
    s = Session(out=out, err=err, options=Options(workdir=str(tmp_path)))
    return s, out, err


def run_lines(s, text):
    for line in text.strip().splitlines():
        s.execute(line)


# ----- HERTZ --------------------------------------------------------------------------------
def hertz_pair(G=3e9, nu=0.25, v=2.0, R=1.0, rho=2650.0):
    sim = Simulation([10, 10, 10], 2, 0)
    material(sim, 1e9, 1e9, 0.5, radius=R, density=rho)
    sim.set_hertz(G, nu, 1)
    sim.create(4.0, 5, 5, 1, 1)
    sim.create(4.0 + 2 * R + 0.01, 5, 5, 1, 1)
    sim.scene.spheres.velocity[0, 0] = v / 2
    sim.scene.spheres.velocity[1, 0] = -v / 2
    sim.set_time_step_fraction(0.02)
    return sim


def test_hertz_collision_duration():
    G, nu, v, R = 3e9, 0.25, 2.0, 1.0
    sim = hertz_pair(G, nu, v, R)
    dt = sim.time_step()
    steps, touching, started = 0, 0, False
    while steps < 100000:
        sim.cycle(1)
        steps += 1
        if sim.scene.contacts.normal_force.max(initial=0.0) > 0.0:
            touching += 1
            started = True
        elif started:
            break
    m = sim.scene.spheres.mass[0]
    mstar, rstar, estar = m / 2, R / 2, G / (1 - nu)
    expected = 2.87 * (mstar ** 2 / (rstar * estar ** 2 * v)) ** 0.2
    assert touching > 50
    assert abs(touching * dt / expected - 1) < 0.02
    # elastic: the spheres leave with the speed they came in with
    assert np.allclose(sim.scene.spheres.velocity[:, 0], [-v / 2, v / 2], rtol=1e-3)


def test_hertz_force_law_and_stiffness_check():
    sim = hertz_pair()
    sim.cycle(100)
    c, s = sim.scene.contacts, sim.scene.spheres
    overlap = 2.0 - abs(s.position[1, 0] - s.position[0, 0])   # the force comes from here
    sim.cycle(1)
    fn = c.normal_force[0]
    assert overlap > 0 and fn > 0
    assert fn == pytest.approx(4 / 3 * 3e9 / 0.75 * math.sqrt(0.5) * overlap ** 1.5, rel=1e-9)
    kn_h, ks_h, kn_l, ks_l, f = sim.hertz_check()
    assert kn_h == pytest.approx(1.5 * fn / overlap, rel=1e-6)
    assert kn_l == 1e9


def test_hertz_warns_when_linear_stiffness_disagrees(tmp_path):
    s, out, err = session(tmp_path)
    run_lines(s, """
start 10 10 10 0 2 0
rad 1 1
dens 2650 1
no 1e6 1 1
sh 1e6 1 1
fric 0.5 1 1
cr 3 5 5 1 1
cr 4.9 5 5 1 1
hertz 3e9 0.25 1
""")
    assert "no contact carries force yet" in err.getvalue()
    s.execute("frac 0.001")
    s.execute("c 1")
    assert "differ from the linear ones" in err.getvalue()


# ----- PRObe --------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["E11", "E33", "E1M2"])
def test_probe_simple_cubic_normal_modulus(kind):
    a, kn = 2.0, 1e8
    sim = lattice("sc", 3, a, 1.0001, kn=kn, ks=5e7)
    r = probe(sim, kind)
    assert r["modulus"] == pytest.approx(kn / a, rel=1e-3)


@pytest.mark.parametrize("kind", ["E12", "E23", "E31"])
def test_probe_simple_cubic_shear_modulus_with_rotations_held(kind):
    """With rotations held, a simple cubic lattice sheared by e12 loads only the shear springs
    of the contacts along y: d sigma12 / d e12 = ks / a, less 2 fn / a^2 from the turning of
    the normal force fn already there (one y contact per sphere, volume a^3 per sphere)."""
    a, ks, kn, r = 2.0, 5e7, 1e8, 1.001
    sim = lattice("sc", 3, a, r, kn=kn, ks=ks)
    sim.set_fixity([0, 0, 0, 1, 1, 1])
    fn = kn * (2 * r - a)
    got = probe(sim, kind)["modulus"]
    assert got == pytest.approx(ks / a - 2 * fn / a ** 2, rel=1e-4)
    assert got == pytest.approx(ks / a, rel=5e-3)


def test_probe_restores_the_state_exactly():
    sim = lattice("sc", 3, 2.0, 1.001)
    sim.scene.spheres.velocity[3] = (1e-3, -2e-3, 0.5e-3)
    twin = lattice("sc", 3, 2.0, 1.001)
    twin.scene.spheres.velocity[3] = (1e-3, -2e-3, 0.5e-3)
    sim.cycle(10)
    twin.cycle(10)
    probe(sim, "E12")
    assert sim.scene.cycle == twin.scene.cycle == 10
    sim.cycle(50)
    twin.cycle(50)
    for f in ("position", "velocity", "angular_velocity"):
        assert np.array_equal(getattr(sim.scene.spheres, f), getattr(twin.scene.spheres, f))


def test_probe_command_prints_modulus(tmp_path):
    s, out, _ = session(tmp_path)
    s.sim = lattice("sc", 3, 2.0, 1.001)
    s.execute("probe e11")
    line = [l for l in out.getvalue().splitlines() if "modulus" in l][0]
    assert float(line.split()[1]) == pytest.approx(5e7, rel=1e-3)
    with pytest.raises(Exception):
        s.execute("probe e11 e22")


# ----- Fix, Zero, RESet, GRAvity -------------------------------------------------------------
def free_pair():
    sim = Simulation([20, 20, 20], 4, 0)
    material(sim, 1e6, 1e6, 0.5)
    sim.create(5, 5, 5, 1, 1)
    sim.create(15, 15, 15, 1, 1)
    return sim


def test_gravity_accelerates_a_free_sphere_at_g():
    sim = free_pair()
    sim.set_gravity(0.0, -9.81, 2.0)
    sim.cycle(200)
    t = sim.scene.time
    assert sim.scene.spheres.velocity[0] == pytest.approx([0.0, -9.81 * t, 2.0 * t], rel=1e-12)


def test_fixed_sphere_keeps_its_velocity_and_zero_zeroes(tmp_path):
    s, out, err = session(tmp_path)
    run_lines(s, """
start 20 20 20 0 4 0
rad 1 1
dens 1000 1
no 1e6 1 1
sh 1e6 1 1
fric 0.5 1 1
cr 5 10 5 1 1
cr 15 10 15 1 1
gravity 0 -9.81 0
c 50
fix 0 1 0 0 0 0 1
""")
    assert "no meaning in fully periodic space" in err.getvalue()
    v = s.sim.scene.spheres.velocity.copy()
    s.execute("c 100")
    now = s.sim.scene.spheres.velocity
    assert now[0, 1] == v[0, 1]                       # held
    assert now[1, 1] < v[1, 1] - 1.0                  # free one keeps accelerating
    s.sim.scene.spheres.rotation[:] = 0.3
    s.execute("zero")
    assert not s.sim.scene.spheres.velocity.any()
    s.execute("reset")
    assert not s.sim.scene.spheres.rotation.any()
    s.execute("fix 1 1 1 1 1 1 all")
    assert s.sim.scene.spheres.fixity.all()
    s.execute("fix 0 0 0 0 0 0 a")
    assert not s.sim.scene.spheres.fixity.any()
    with pytest.raises(EngineError):
        s.execute("fix 1 0 0 0 0 0 9")


def test_creat_warns_of_overlap_and_refuses_outside(tmp_path):
    s, out, err = session(tmp_path)
    run_lines(s, "start 10 10 10 0 4 0\nrad 1 1\ndens 1 1\ncr 5 5 5 1 1\ncr 6 5 5 1 1")
    assert "sphere 2 overlaps sphere(s) 1" in err.getvalue()
    with pytest.raises(EngineError):
        s.execute("cr 11 5 5 1 1")


def test_iset_rset_and_ring_are_refused_with_a_way_out(tmp_path):
    s, _, _ = session(tmp_path)
    s.execute("start 10 10 10 0 4 0")
    for line, word in (("iset 3 100", "Fix"), ("rset 1.5 100", "RAdius"),
                       ("c 10 ring 30", "WALL")):
        with pytest.raises(SessionError) as e:
            s.execute(line)
        assert word in e.value.format()


# ----- 2-D mode and walls --------------------------------------------------------------------
def planar_sample(n=120, width=14.0, lz=1.2):
    sim = Simulation([width, width, lz], n, 0, seed=7)
    sim.set_planar()
    material(sim, 1e6, 1e6, 0.5, radius=0.5)
    sim.set_damping(0.3, 2.0, 0, 1)
    sim.generate(n, 1, 1)
    sim.set_servo_gain(1e-6, 0.05)
    return sim


def test_planar_mode_keeps_z_and_in_plane_rotation():
    sim = planar_sample()
    z = sim.scene.spheres.position[:, 2].copy()
    assert np.all(z == 0.6)
    sim.cycle(2000, {"S1MS2": -1000.0})
    s = sim.scene.spheres
    assert sim.measure()["contacts"] > 50
    assert np.all(s.position[:, 2] == z)              # the cell z width is below 2 x reach
    assert not s.angular_velocity[:, :2].any() and not s.velocity[:, 2].any()
    assert np.abs(s.angular_velocity[:, 2]).max() > 0.0
    assert sim._layout[2] == 1


def test_planar_refused_after_3d_generation():
    sim = Simulation([10, 10, 10], 10, 0)
    material(sim)
    sim.generate(5, 1, 1)
    with pytest.raises(EngineError):
        sim.set_planar()


def test_walls_hold_their_normal_stress():
    sim = planar_sample(160, 16.0)
    sim.cycle(3000, {"S1MS2": -2000.0})
    sim.set_strain_rate(0, 0, 0, 0)
    ly = sim.scene.cell.lengths[1]
    sim.set_wall_positions(0.15 * ly, 0.85 * ly)
    sim.set_wall_gain(1e-4)
    sim.set_wall_max_velocity(0.5)
    sim.set_wall_stress(-2000.0)
    sim.cycle(3000)
    w = sim.scene.walls
    assert np.all(np.abs(w.stress / -2000.0 - 1) < 0.02), w.stress
    # shearing: the walls move in x as told and still hold the stress on average
    sim.set_wall_x_velocity(-0.02, 0.02)
    x0 = sim.scene.spheres.position[w.member == 2, 0].copy()
    got = []
    for _ in range(20):
        sim.cycle(50)
        got.append(w.stress.copy())
    assert np.all(np.abs(np.mean(got, axis=0) / -2000.0 - 1) < 0.05), np.mean(got, axis=0)
    top = sim.scene.spheres.velocity[w.member == 2]
    assert np.all(top[:, 0] == 0.02) and not sim.scene.spheres.angular_velocity[w.member != 0].any()
    inactive = sim.scene.spheres.velocity[w.member == -1]
    assert not inactive.any()
    assert x0.size


def test_walls_survive_save_and_restart(tmp_path):
    sim = planar_sample(120, 14.0)
    sim.cycle(1500, {"S1MS2": -1000.0})
    ly = sim.scene.cell.lengths[1]
    sim.set_wall_positions(0.2 * ly, 0.8 * ly)
    sim.set_wall_gain(1e-4)
    sim.set_wall_max_velocity(0.5)
    sim.set_wall_stress(-1000.0)
    sim.set_hertz(1e9, 0.3, 2)
    sim.window = (0, 5, 0, 5, 0, 5)
    sim.cycle(100)
    path = str(tmp_path / "w.sav")
    sim.save(path)
    back, _ = Simulation.from_snapshot(path)
    sim.cycle(100)
    back.cycle(100)
    assert back.planar and back.window == (0, 5, 0, 5, 0, 5)
    assert back.scene.materials.hertz_shear_modulus[2] == 1e9
    assert np.array_equal(back.scene.spheres.position, sim.scene.spheres.position)
    assert np.array_equal(back.scene.walls.velocity, sim.scene.walls.velocity)


# ----- Window, Plot, PRint -------------------------------------------------------------------
def test_window_limits_print_balls_and_several_items_per_line(tmp_path):
    s, out, _ = session(tmp_path)
    run_lines(s, """
start 20 20 20 0 4 0
rad 1 1
dens 1000 1
no 1e6 1 1
sh 1e6 1 1
fric 0.5 1 1
cr 5 5 5 1 1
cr 15 15 15 1 1
window 0 10 0 10 0 10
pr b g s
""")
    text = out.getvalue()
    assert "--- grid ---" in text and "--- stress" in text
    balls = text.split("--- balls ---")[1].split("---")[0]
    assert "5.00000e+00" in balls and "1.50000e+01" not in balls
    with pytest.raises(SessionError):
        s.execute("window 5 1 0 1 0 1")


def test_plot_pages_and_pictures(tmp_path):
    s, out, _ = session(tmp_path)
    s.sim = planar_sample(80, 12.0)
    s.sim.cycle(500, {"S1MS2": -500.0})
    with pytest.raises(SessionError):
        s.execute("plot rdisp")
    s.execute("plot bound disks forces png")
    s.execute("plot save")
    s.sim.cycle(100)
    s.execute("plot rdisp rotation velocity svg")
    ps = (tmp_path / "TRB.PS").read_text()
    assert ps.startswith("%!PS") and ps.count("showpage") == 2
    assert ps.count(" arc ") >= 80
    assert (tmp_path / "TRB-0001.png").stat().st_size > 1000
    assert (tmp_path / "TRB-0002.svg").read_text().lstrip().startswith("<?xml")


# ----- the example decks ---------------------------------------------------------------------
@pytest.mark.parametrize("deck", sorted(p.name for p in EXAMPLES.glob("*.dat")))
def test_example_decks_run(deck, tmp_path):
    out, err = io.StringIO(), io.StringIO()
    rc = run_deck(str(EXAMPLES / deck), options=Options(workdir=str(tmp_path)), out=out, err=err)
    assert rc == 0, err.getvalue()
    text = out.getvalue()
    if deck == "walls2d.dat":
        line = [l for l in text.splitlines() if "wall normal stress" in l][-1]
        vals = [float(v) for v in line.split()[4:7:2]]
        assert all(abs(v / -2000.0 - 1) < 0.02 for v in vals), line
    if deck == "probe.dat":
        assert text.count("modulus") == 3
    if deck == "plotting.dat":
        assert (tmp_path / "TRB.PS").read_text().count("showpage") == 3


def test_walls_hold_their_normal_stress_in_3d():
    """The manual warns its wall logic was never tried in 3-D; here it is, and it holds."""
    from helpers import random_assembly
    sim = random_assembly(n=200, width=60.0, rate=-0.2, cycles=1550)
    sim.set_servo_gain(2e-8, 2e-2)
    sim.set_damping(0.7, 5.0, 0, 1)
    sim.set_servo_mode(1)
    for _ in range(10):
        sim.cycle(200, {"S0": -2e5})
    sim.set_servo_mode(0)
    sim.set_strain_rate(0, 0, 0, 0)
    ly = sim.scene.cell.lengths[1]
    sim.set_wall_positions(0.15 * ly, 0.85 * ly)
    sim.set_wall_gain(1e-6)
    sim.set_wall_max_velocity(0.5)
    sim.set_wall_stress(-2e5)
    sim.cycle(1500)
    w = sim.scene.walls
    assert not sim.planar and w.member.any()
    assert np.all(np.abs(w.stress / -2e5 - 1) < 0.01), w.stress
