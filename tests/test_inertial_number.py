"""The inertial number I = shear rate x mean diameter x sqrt(density / pressure): its closed
form on a lattice of known stress, PRint Info's line, and Cycle's once-a-session warning."""
import io
import math
import re

import numpy as np
import pytest

from trubal.batch import run_deck
from trubal.engine.measure import QUASI_STATIC_INERTIAL
from trubal.session import Options
from helpers import lattice, small_deck


@pytest.fixture()
def pressed():
    """A simple cubic lattice at a uniform overlap: the pressure is k delta / a^2."""
    a, delta, k = 2.0, 0.01, 1e7
    sim = lattice("sc", 4, a, radius=(a + delta) / 2.0, kn=k, ks=k)
    sim.set_time_step_fraction(1e-6)
    sim.cycle(1)
    return sim, k * delta / a ** 2, a + delta


@pytest.mark.parametrize("rates,shear", [((0.0, 0.0, -5e-4, 0.0), 5e-4),
                                         ((1e-3, -1e-3, 0.0, 0.0), 2e-3),
                                         ((0.0, 0.0, 0.0, 3e-4), 6e-4),
                                         ((-2e-4, -2e-4, -2e-4, 0.0), 0.0)])
def test_closed_form_on_a_lattice(pressed, rates, shear):
    """Axial compression, pure shear, simple shear (ed12 is half its rate: the images slide
    at 2 ed12 Ly) and isotropic compression (no shear at all)."""
    sim, p, d = pressed
    sim.set_strain_rate(*rates)
    i, rate, diameter, density, pressure = sim.inertial_number()
    assert pressure == pytest.approx(p, rel=1e-9)
    assert diameter == pytest.approx(d, rel=1e-12)
    assert density == pytest.approx(1000.0, rel=1e-12)
    assert rate == pytest.approx(shear, rel=1e-12, abs=1e-18)
    assert i == pytest.approx(shear * d * math.sqrt(1000.0 / p), rel=1e-9, abs=1e-18)


def test_no_pressure_no_inertial_number(pressed):
    sim, _, _ = pressed
    sim.scene.stress[:] = np.diag([1.0, 1.0, 1.0])      # tension
    sim.set_strain_rate(0.0, 0.0, -5e-4, 0.0)
    assert math.isnan(sim.inertial_number()[0])


def _run(tmp_path, tail):
    p = tmp_path / "i.dat"
    p.write_text(small_deck() + tail)
    out, err = io.StringIO(), io.StringIO()
    assert run_deck(str(p), options=Options(workdir=str(tmp_path)), out=out, err=err) == 0
    return out.getvalue(), err.getvalue()


def test_print_info_shows_it_and_cycle_warns_once(tmp_path):
    out, err = _run(tmp_path, "grid 0 0 -0.02 0 0 0\nc 20\npr i\nc 20\npr i\n")
    line = [ln for ln in out.splitlines() if "inertial number" in ln][0]
    numbers = dict(re.findall(r"(inertial number|shear rate|mean diameter|density|pressure) "
                              r"([-+0-9.e]+)", line))
    i = float(numbers["inertial number"])
    assert i == pytest.approx(float(numbers["shear rate"]) * float(numbers["mean diameter"])
                              * math.sqrt(float(numbers["density"])
                                          / float(numbers["pressure"])), rel=1e-3)
    assert float(numbers["shear rate"]) == pytest.approx(0.02, rel=0.5)
    assert i > QUASI_STATIC_INERTIAL and "ABOVE the quasi-static limit" in line
    assert err.count("warning: the inertial number is") == 1, err


def test_a_slow_run_is_not_warned(tmp_path):
    out, err = _run(tmp_path, "grid 0 0 -1e-8 0 0 0\nc 20\npr i\n")
    assert "inertial number" not in err
    line = [ln for ln in out.splitlines() if "inertial number" in ln][0]
    assert "(quasi-static" in line
