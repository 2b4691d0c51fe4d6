"""2-D mode: GENerate puts every centre on the mid-plane z = zmax / 2, and zmax may be smaller
than a diameter (commands/2d.md; the thesis's appendix C.2 on 2-D) (issue 19, item 7)."""
import io
import re
from pathlib import Path

import numpy as np
import pytest

from trubal.session import Session

PAGE = Path(__file__).resolve().parent.parent / "commands" / "2d.md"


def _example():
    blocks = re.findall(r"```trubal\n(.*?)```", PAGE.read_text(), re.S)
    assert len(blocks) == 1
    return [line for line in blocks[0].splitlines() if line.strip()]


def _no_overlap_in_the_plane(sim):
    s, L = sim.scene.spheres, sim.scene.cell.lengths
    d = s.position[None, :, :2] - s.position[:, None, :2]
    d -= L[:2] * np.round(d / L[:2])
    gap = np.sqrt((d ** 2).sum(-1)) - (s.radius[:, None] + s.radius[None, :])
    np.fill_diagonal(gap, np.inf)
    return gap.min() >= 0.0


def test_the_pages_example_runs_and_its_spheres_lie_in_the_plane_without_overlap():
    lines = _example()
    s = Session(out=io.StringIO(), err=io.StringIO())
    generated = False
    for line in lines:
        s.execute(line)
        if line.split()[0].lower().startswith("gen"):
            generated = True
            sim = s.sim
            lz = sim.scene.cell.lengths[2]
            # the example is the case the page promises: spheres wider than the cell is deep
            assert 2.0 * sim.scene.spheres.radius.max() > lz
            assert sim.scene.spheres.count > 0
            assert np.all(sim.scene.spheres.position[:, 2] == 0.5 * lz)
            assert _no_overlap_in_the_plane(sim)
    assert generated
    z = s.sim.scene.spheres.position[:, 2]
    assert np.all(z == 0.5 * s.sim.scene.cell.lengths[2])      # and they stay there


def test_two_sizes_wider_than_zmax_fill_the_plane_without_overlap():
    s = Session(out=io.StringIO(), err=io.StringIO())
    for line in ("start 30 30 1 0 200 0", "2-d", "rad 2 1", "rad 1.2 2", "dens 1 1",
                 "dens 1 2", "gen 20 1 1", "gen 40 2 1"):
        s.execute(line)
    sim = s.sim
    assert sim.scene.spheres.count == 60
    assert np.all(sim.scene.spheres.position[:, 2] == 0.5)
    assert _no_overlap_in_the_plane(sim)


def test_in_2d_a_sphere_must_still_fit_across_x_and_y():
    s = Session(out=io.StringIO(), err=io.StringIO())
    for line in ("start 10 40 1 0 20 0", "2-d", "rad 5 1"):
        s.execute(line)
    with pytest.raises(Exception, match="do not fit in a cell of width 10"):
        s.execute("gen 1 1 1")
    assert s.sim.scene.spheres.count == 0


def test_without_2d_zmax_still_limits_the_diameter():
    s = Session(out=io.StringIO(), err=io.StringIO())
    for line in ("start 40 40 2 0 20 0", "rad 1.5 1"):
        s.execute(line)
    with pytest.raises(Exception, match="do not fit in a cell of width 2"):
        s.execute("gen 1 1 1")
