"""VTK output: files read back with meshio match the scene they were written from."""
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

meshio = pytest.importorskip("meshio")

from trubal.engine.periodic import branch_vector  # noqa: E402
from trubal.engine.simulation import Simulation  # noqa: E402
from trubal.vtk_output import VtkSeries, contact_lines, write_vtk  # noqa: E402


@pytest.fixture(scope="module")
def sim():
    s = Simulation([100, 100, 100], 50, 27)
    s.set_radius(10.0, 1)
    s.set_density(1000.0, 1)
    s.set_normal_stiffness(1e8, 1, 1)
    s.set_shear_stiffness(1e8, 1, 1)
    s.set_friction(0.5, 1, 1)
    s.set_damping(0.5, 0.25, 0, 0)
    s.generate(50, 1, 1)
    s.set_strain_rate(-1e-2, -1e-2, -1e-2, 0)
    s.cycle(300)
    while int(np.sum(s.scene.contacts.normal_force > 0)) < 10 and s.scene.cycle < 3000:
        s.cycle(100)
    assert int(np.sum(s.scene.contacts.normal_force > 0)) >= 10, "the scene should carry load"
    return s


def _cells(mesh, kind):
    blocks = [c.data for c in mesh.cells if c.type == kind]
    return np.concatenate(blocks) if blocks else np.zeros((0, 0), np.int64)


def test_write_vtk_files(sim, tmp_path):
    files = write_vtk(sim, tmp_path / "snap")
    assert [os.path.basename(f) for f in files] == \
        ["snap_spheres.vtu", "snap_contacts.vtu", "snap_cell.vtu"]
    sc = sim.scene
    n = sc.spheres.count

    m = meshio.read(files[0])
    assert m.points.shape == (n, 3)
    np.testing.assert_allclose(m.points, sc.spheres.position)
    np.testing.assert_array_equal(m.point_data["radius"], sc.spheres.radius)
    np.testing.assert_allclose(m.point_data["velocity"], sc.spheres.velocity)
    np.testing.assert_allclose(m.point_data["angular_velocity"], sc.spheres.angular_velocity)
    np.testing.assert_allclose(m.point_data["force"], sc.spheres.force)
    np.testing.assert_array_equal(m.point_data["size_type"], sc.spheres.size_type)
    assert _cells(m, "vertex").shape == (n, 1)

    m = meshio.read(files[2])
    L = sc.cell.lengths
    np.testing.assert_allclose(m.points.min(axis=0), 0.0)
    np.testing.assert_allclose(m.points.max(axis=0), L)
    hexa = _cells(m, "hexahedron")
    assert hexa.shape == (1, 8)
    # the 8 corners are all the combinations of 0 and L
    corners = {tuple(np.round(p / L).astype(int)) for p in m.points[hexa[0]]}
    assert len(corners) == 8

    m = meshio.read(files[1])
    c = sc.contacts
    touching = np.flatnonzero(c.normal_force > 0)
    lines = _cells(m, "line")
    assert lines.shape == (touching.size, 2)
    np.testing.assert_allclose(m.cell_data["normal_force"][0], c.normal_force[touching])
    np.testing.assert_allclose(m.cell_data["shear_force"][0],
                               np.linalg.norm(c.shear_force[touching], axis=1))
    np.testing.assert_array_equal(m.cell_data["sliding"][0], c.sliding[touching])
    pos = sc.spheres.position
    for k, (a, b) in zip(touching, lines):
        i, j = c.first[k], c.second[k]
        np.testing.assert_allclose(m.points[a], pos[i])
        bv = np.array(branch_vector(pos, i, j, sc.cell.lengths, sc.cell.shear_step))
        np.testing.assert_allclose(m.points[b], pos[i] + bv, atol=1e-9)
        # a contact: the centres are closer than the sum of the radii
        assert np.linalg.norm(bv) < sc.spheres.radius[i] + sc.spheres.radius[j]


def test_contact_across_the_boundary_goes_to_the_image():
    # two spheres touching through the x face: the line leaves the box
    s = Simulation([50, 50, 50], 2, 0)
    s.set_radius(5.0, 1)
    s.set_density(1000.0, 1)
    s.set_normal_stiffness(1e8, 1, 1)
    s.set_shear_stiffness(1e8, 1, 1)
    s.set_friction(0.5, 1, 1)
    s.create(1.0, 25.0, 25.0, 1, 1)
    s.create(41.5, 25.0, 25.0, 1, 1)   # 9.5 apart through x = 0
    s.cycle(1)
    start, end, idx = contact_lines(s)
    assert idx.size == 1
    i = s.scene.contacts.first[idx[0]]
    np.testing.assert_allclose(start[0], s.scene.spheres.position[i])
    assert np.linalg.norm(end[0] - start[0]) < 10.0
    assert end[0][0] < 0.0 or end[0][0] > 50.0


def test_empty_scene(tmp_path):
    # no spheres, no contacts: still valid files (meshio 5.3 cannot read a grid with no
    # cells back, VTK and ParaView can, so look at the XML)
    s = Simulation([10, 20, 30], 5, 0)
    files = write_vtk(s, tmp_path / "sub" / "empty")
    for f in files[:2]:
        piece = ET.parse(f).getroot().find("./UnstructuredGrid/Piece")
        assert piece.get("NumberOfPoints") == "0" and piece.get("NumberOfCells") == "0"
    names = {d.get("Name") for d in ET.parse(files[1]).getroot().iter("DataArray")}
    assert {"normal_force", "shear_force", "sliding"} <= names
    np.testing.assert_allclose(meshio.read(files[2]).points.max(axis=0), [10, 20, 30])


def test_series_pvd(sim, tmp_path):
    series = VtkSeries(tmp_path / "out", "tri")
    times = []
    for _ in range(3):
        files = series.write(sim)
        times.append(sim.scene.time)
        assert all(os.path.exists(f) for f in files)
        sim.cycle(5)
    root = ET.parse(tmp_path / "out" / "tri.pvd").getroot()
    assert root.get("type") == "Collection"
    ds = root.findall("./Collection/DataSet")
    assert len(ds) == 9
    steps = sorted({float(d.get("timestep")) for d in ds})
    np.testing.assert_allclose(steps, times)
    assert len(set(times)) == 3
    for d in ds:
        assert (tmp_path / "out" / d.get("file")).exists()
        assert d.get("part") in ("0", "1", "2")
    for part in ("spheres", "contacts", "cell"):
        root = ET.parse(tmp_path / "out" / f"tri_{part}.pvd").getroot()
        ds = root.findall("./Collection/DataSet")
        assert [d.get("file") for d in ds] == [f"tri_{k:06d}_{part}.vtu" for k in range(3)]
        np.testing.assert_allclose([float(d.get("timestep")) for d in ds], times)
    # the file of a step holds that step's spheres
    m = meshio.read(tmp_path / "out" / "tri_000002_spheres.vtu")
    assert m.points.shape[0] == sim.scene.spheres.count
