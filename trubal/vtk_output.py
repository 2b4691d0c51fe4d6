"""VTK output of a scene for ParaView: spheres, the contact network and the periodic cell.

``write_vtk(sim, prefix)`` writes three VTK XML unstructured grids (``.vtu``, via meshio):

``prefix_spheres.vtu``
    one point (a ``vertex`` cell) per sphere centre, with point data ``radius``, ``velocity``,
    ``angular_velocity``, ``force`` (the resultant of the last step), ``size_type`` and
    ``surface_type``.  ``velocity`` is TRUBAL's: relative to the affine strain field of the
    cell, not the absolute velocity.  In ParaView show the spheres with a Glyph filter:
    glyph type Sphere, Scale Array ``radius``, Scale Factor 2 (the glyph sphere has radius
    0.5), or use the Point Gaussian representation with Scale Array ``radius``.
``prefix_contacts.vtu``
    the force chains: one ``line`` cell per contact (a pair with normal force > 0), from the
    centre of sphere i to centre i + branch vector, the minimum-image vector from i to j that
    the engine uses (``trubal.engine.periodic.branch_vector``, with the Lees-Edwards shear
    step).  A contact across a periodic face is therefore drawn from i to the *image* of j:
    that line leaves the box, and its end is not at the drawn position of j.  Cell data:
    ``normal_force``, ``shear_force`` (magnitude), ``sliding`` (1 at the Coulomb limit),
    ``first``/``second`` (the sphere indices, 0-based).  Each line has its own two points.
``prefix_cell.vtu``
    the periodic cell as one ``hexahedron`` [0, Lx] x [0, Ly] x [0, Lz] (the shear step slides
    the images, it does not distort the cell); show it as Outline or Wireframe.

``VtkSeries(folder, name)`` writes one such triple per ``.write(sim)`` (files
``name_000000_spheres.vtu`` ...) and keeps ``name.pvd``, the ParaView collection, up to date
(time = ``sim.scene.time``; the three parts of a step are parts 0, 1, 2 of one time step and
ParaView shows them as the blocks of one dataset).  It also keeps one collection per part,
``name_spheres.pvd``, ``name_contacts.pvd``, ``name_cell.pvd``, which are handier to colour
separately.  A new VtkSeries starts a fresh collection (an existing ``name.pvd`` is replaced).
While it is open it holds ``name.pvd.lock`` locked (removed by ``close()``): a second series
of the same name in the same folder, in this run or another, is refused with
``trubal.outfile.OutputError``.
"""
from __future__ import annotations

import errno
import os
from xml.sax.saxutils import quoteattr

import numba as nb
import numpy as np

from .engine.periodic import branch_vector
from .outfile import LockFile

PARTS = ("spheres", "contacts", "cell")


def _meshio():
    try:
        import meshio
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("VTK output needs the meshio package: pip install meshio") from e
    return meshio


@nb.njit(cache=True)
def _branches(pos, first, second, lengths, shear_step):
    out = np.empty((first.shape[0], 3))
    for k in range(first.shape[0]):
        dx, dy, dz = branch_vector(pos, first[k], second[k], lengths, shear_step)
        out[k, 0] = dx
        out[k, 1] = dy
        out[k, 2] = dz
    return out


def contact_lines(sim):
    """(start points, end points, indices into the pair list) of the contacts of a scene:
    pairs whose normal force is positive, from centre i to centre i + branch vector."""
    sc = sim.scene
    pos = np.ascontiguousarray(sc.spheres.position, dtype=np.float64)
    c = sc.contacts
    n_pairs = c.first.shape[0]
    if n_pairs == 0 or c.normal_force.shape[0] != n_pairs or pos.shape[0] == 0:
        empty = np.zeros((0, 3))
        return empty, empty.copy(), np.zeros(0, np.int64)
    idx = np.flatnonzero(c.normal_force > 0.0)
    first = np.ascontiguousarray(c.first[idx], dtype=np.int64)
    second = np.ascontiguousarray(c.second[idx], dtype=np.int64)
    lengths = np.ascontiguousarray(sc.cell.lengths, dtype=np.float64)
    b = _branches(pos, first, second, lengths, float(sc.cell.shear_step))
    start = pos[first]
    return start, start + b, idx


def _spheres_mesh(meshio, sim):
    s = sim.scene.spheres
    n = s.count
    points = np.asarray(s.position, dtype=np.float64).reshape(n, 3)
    cells = [("vertex", np.arange(n, dtype=np.int64).reshape(n, 1))]
    data = {
        "radius": np.asarray(s.radius, dtype=np.float64),
        "velocity": np.asarray(s.velocity, dtype=np.float64),
        "angular_velocity": np.asarray(s.angular_velocity, dtype=np.float64),
        "force": np.asarray(s.force, dtype=np.float64),
        "size_type": np.asarray(s.size_type, dtype=np.int32),
        "surface_type": np.asarray(s.surface_type, dtype=np.int32),
        # the sphere's number (1-based, as PRint Balls gives it): large scenes are stored in
        # space order, so the point order can change from one file to the next
        "number": np.asarray(s.numbers() + 1, dtype=np.int64),
    }
    return meshio.Mesh(points, cells, point_data=data)


def _contacts_mesh(meshio, sim):
    start, end, idx = contact_lines(sim)
    m = idx.shape[0]
    points = np.empty((2 * m, 3))
    points[0::2] = start
    points[1::2] = end
    lines = np.arange(2 * m, dtype=np.int64).reshape(m, 2)
    c = sim.scene.contacts
    if m:
        normal = np.asarray(c.normal_force[idx], dtype=np.float64)
        shear = np.linalg.norm(np.asarray(c.shear_force, dtype=np.float64)[idx], axis=1)
        sliding = np.asarray(c.sliding[idx], dtype=np.int32) if c.sliding.shape[0] else \
            np.zeros(m, np.int32)
        first = np.asarray(c.first[idx], dtype=np.int64)
        second = np.asarray(c.second[idx], dtype=np.int64)
    else:
        normal = shear = np.zeros(0)
        sliding = np.zeros(0, np.int32)
        first = second = np.zeros(0, np.int64)
    cell_data = {"normal_force": [normal], "shear_force": [shear], "sliding": [sliding],
                 "first": [first], "second": [second]}
    return meshio.Mesh(points, [("line", lines)], cell_data=cell_data)


def cell_corners(lengths):
    """The 8 corners of the cell box in VTK hexahedron order."""
    lx, ly, lz = (float(v) for v in lengths)
    return np.array([[0, 0, 0], [lx, 0, 0], [lx, ly, 0], [0, ly, 0],
                     [0, 0, lz], [lx, 0, lz], [lx, ly, lz], [0, ly, lz]], dtype=np.float64)


def _cell_mesh(meshio, sim):
    return meshio.Mesh(cell_corners(sim.scene.cell.lengths),
                       [("hexahedron", np.arange(8, dtype=np.int64).reshape(1, 8))])


def write_vtk(sim, path_prefix) -> list[str]:
    """Write ``prefix_spheres.vtu``, ``prefix_contacts.vtu`` and ``prefix_cell.vtu`` for the
    present state of ``sim`` (a Simulation); returns the paths written, in that order.
    The folder of the prefix is created if needed."""
    meshio = _meshio()
    path_prefix = os.fspath(path_prefix)
    folder = os.path.dirname(path_prefix)
    if folder:
        make_folder(folder)
    written = []
    for part, build in zip(PARTS, (_spheres_mesh, _contacts_mesh, _cell_mesh)):
        path = f"{path_prefix}_{part}.vtu"
        mesh = build(meshio, sim)
        # zlib blocks of an empty array cannot be read back (by meshio 5.3): write those plain
        empty = mesh.points.shape[0] == 0 or sum(len(c.data) for c in mesh.cells) == 0
        try:
            meshio.write(path, mesh, file_format="vtu", binary=True,
                         compression=None if empty else "zlib")
        except OSError as e:
            raise _named(e, path) from None
        written.append(path)
    return written


def _write_pvd(path, entries):
    """entries: (time, part, name, relative file).  Written to a temporary file and moved
    into place, so a reader never sees half a collection."""
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    for time, part, name, file in entries:
        lines.append(f'    <DataSet timestep="{time!r}" group="" part="{part}" '
                     f'name={quoteattr(name)} file={quoteattr(file)}/>')
    lines += ["  </Collection>", "</VTKFile>", ""]
    tmp = path + ".tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write("\n".join(lines))
        os.replace(tmp, path)
    except OSError as e:
        raise _named(e, path) from None


def _named(e: OSError, path):
    """The error with the file's name (meshio's writes do not give it)."""
    return e if e.filename else OSError(e.errno, e.strerror, path)


def make_folder(folder):
    try:
        os.makedirs(folder, exist_ok=True)
    except FileExistsError:   # a file of that name
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), folder) from None


class VtkSeries:
    """A time series of VTK files and its ParaView collection ``folder/name.pvd``.

    >>> series = VtkSeries("out", "triaxial")      # doctest: +SKIP
    >>> series.write(sim)                           # one step, time = sim.scene.time
    """

    def __init__(self, folder, name: str):
        self.folder = os.fspath(folder)
        self.name = name
        make_folder(self.folder)
        self.steps: list[tuple[float, list[str]]] = []   # (time, files relative to folder)
        self.pvd_path = os.path.join(self.folder, f"{name}.pvd")
        self._lock = LockFile(self.pvd_path + ".lock", self.pvd_path)
        try:
            self._flush()
        except BaseException:
            self.close()
            raise

    def close(self):
        """The series is complete: let another run write one of this name."""
        self._lock.release()

    @property
    def part_pvd_paths(self) -> list[str]:
        return [os.path.join(self.folder, f"{self.name}_{p}.pvd") for p in PARTS]

    def write(self, sim) -> list[str]:
        """Append the present state of ``sim`` as a time step; returns the files written
        (the three .vtu files; the .pvd files are rewritten too)."""
        k = len(self.steps)
        prefix = os.path.join(self.folder, f"{self.name}_{k:06d}")
        files = write_vtk(sim, prefix)
        self.steps.append((float(sim.scene.time), [os.path.basename(f) for f in files]))
        self._flush()
        return files

    def _flush(self):
        entries = [(t, p, PARTS[p], f) for t, files in self.steps for p, f in enumerate(files)]
        _write_pvd(self.pvd_path, entries)
        for p, path in enumerate(self.part_pvd_paths):
            _write_pvd(path, [(t, 0, PARTS[p], files[p]) for t, files in self.steps])
