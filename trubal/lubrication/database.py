"""The thesis's database method: a 4-D table of the direct solver.

Axes of the thesis (section 4.5.2, ``THESIS_SPEC``): gap h0 from +0.25 to -1.0 (11 nodes),
dh0/dt = w from -0.05 to +0.03 (16 nodes), rotation rates theta_x and
theta_y of sphere 2 (sphere 1 at rest) from 0 to 0.02 (11 nodes each):
21296 entries for two spheres of radius 10 and unit viscosity.

The default table (``DatabaseSpec()``) keeps the thesis's node spacing in h0 (0.125) but runs
from -1.0 to +1.0 (17 nodes, 32912 entries), so that it covers the whole active range up to the
default HMAX = 1.0: with the thesis's table about 10 % of the look-ups of the 300-sphere triaxial
fell above h0 = 0.25 and were clamped there.  Beyond the table the look-up is exact for
velocities (homogeneity, see dbkernel.fit_velocities) and falls back to the closed-form squeeze
for gaps.

The table is computed with the conservative direct solver in a numba
``prange`` kernel, stored as a versioned ``.npz`` (no pickle) under
``$TRUBAL_CACHE_DIR`` or ``~/.cache/trubal/`` and rebuilt whenever the file
is missing, of another format version, or fails its checksum.
"""

import hashlib
import os
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from .constants import (CAV_PROJECTED, KIN_CONSISTENT, M_DIRECT, P_CAV, W_FIELDS, W_GEOMETRY, W_HEADER,
                        default_params)
from .dbkernel import DB_HEADER, DB_VERSION, db_lookup
from .reynolds import solve_field

FORMAT_VERSION = 1


@dataclass(frozen=True)
class DatabaseSpec:
    h_range: tuple = (-1.0, 1.0)
    nh: int = 17
    w_range: tuple = (-0.05, 0.03)
    nw: int = 16
    tx_range: tuple = (0.0, 0.02)
    ntx: int = 11
    ty_range: tuple = (0.0, 0.02)
    nty: int = 11
    radius: float = 10.0
    eta: float = 1.0
    hmin: float = 0.1
    grid: int = 20
    scheme: int = M_DIRECT
    tol: float = 1e-8

    def key(self):
        text = repr((FORMAT_VERSION, self.h_range, self.nh, self.w_range,
                     self.nw, self.tx_range, self.ntx, self.ty_range,
                     self.nty, self.radius, self.eta, self.hmin, self.grid,
                     self.scheme, self.tol))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def size(self):
        return self.nh * self.nw * self.ntx * self.nty


#: the thesis's own table (h0 from -1.0 to 0.25 in 11 nodes)
THESIS_SPEC = DatabaseSpec(h_range=(-1.0, 0.25), nh=11)


@njit(cache=True, parallel=True)
def _build_kernel(hs, ws, txs, tys, radius, eta, grid, scheme, params):
    nh, nw, nx, ny = hs.size, ws.size, txs.size, tys.size
    total = nh * nw * nx * ny
    out = np.zeros(total)
    iters = np.zeros(total, dtype=np.int64)
    stat = np.zeros(total, dtype=np.int64)
    lw = W_HEADER + (W_FIELDS + W_GEOMETRY) * (grid + 1) * (grid + 1)
    for q in prange(total):
        iy = q % ny
        r = q // ny
        ix = r % nx
        r = r // nx
        iw = r % nw
        ih = r // nw
        work = np.zeros(lw)
        fz, fx, fy, it, res, st = solve_field(
            scheme, radius, radius, hs[ih], ws[iw], 0.0, 0.0, 0.0, 0.0,
            txs[ix], tys[iy], eta, grid, params, work)
        out[q] = fz
        iters[q] = it
        stat[q] = st
    return out, iters, stat


def _axes(spec):
    return (np.linspace(spec.h_range[0], spec.h_range[1], spec.nh),
            np.linspace(spec.w_range[0], spec.w_range[1], spec.nw),
            np.linspace(spec.tx_range[0], spec.tx_range[1], spec.ntx),
            np.linspace(spec.ty_range[0], spec.ty_range[1], spec.nty))


def _checksum(values):
    return hashlib.sha256(np.ascontiguousarray(values).tobytes()).hexdigest()


@dataclass
class Database:
    spec: DatabaseSpec
    values: np.ndarray            # shape (nh, nw, ntx, nty)
    n_capped: int = 0
    max_iterations: int = 0
    _packed: np.ndarray = field(default=None, repr=False)

    def axes(self):
        return _axes(self.spec)

    def packed(self):
        """The float64 array that pair_force(method=3) takes as ``work``."""
        if self._packed is None:
            s = self.spec
            t = np.zeros(DB_HEADER + self.values.size)
            t[0] = DB_VERSION
            t[1:5] = (s.nh, s.nw, s.ntx, s.nty)
            t[5:7] = s.h_range
            t[7:9] = s.w_range
            t[9:11] = s.tx_range
            t[11:13] = s.ty_range
            t[13] = s.radius
            t[14] = s.eta
            t[15] = s.hmin
            t[16] = s.grid
            t[17] = s.scheme
            for a, (lo, hi), cnt in ((0, s.h_range, s.nh), (1, s.w_range, s.nw),
                                     (2, s.tx_range, s.ntx), (3, s.ty_range, s.nty)):
                t[18 + a] = (hi - lo) / (cnt - 1)
                t[22 + a] = (cnt - 1) / (hi - lo)
            t[26] = 1.0 / s.radius
            t[27] = 1.0 / s.eta
            t[DB_HEADER:] = self.values.ravel()
            self._packed = t
        return self._packed

    def lookup(self, r1, r2, h0, w, ux=0.0, uy=0.0, wx1=0.0, wy1=0.0,
               wx2=0.0, wy2=0.0, eta=1.0, radius_scaling="exact",
               hmax=1.0):
        """Python-level look-up; returns (fz, status)."""
        params = default_params(hmin=self.spec.hmin, hmax=hmax,
                                db_scaling=_scaling_code(radius_scaling))
        return db_lookup(self.packed(), r1, r2, h0, w, ux, uy, wx1, wy1,
                         wx2, wy2, eta, params)


def _scaling_code(name):
    if name in ("exact", "similarity", 0):
        return 0
    if name in ("thesis", 1):
        return 1
    raise ValueError(f"unknown radius scaling {name!r} (exact|thesis)")


def build(spec=None):
    """Compute a table (no caching)."""
    spec = spec or DatabaseSpec()
    hs, ws, txs, tys = _axes(spec)
    params = default_params(hmin=spec.hmin, hmax=max(1.0, hs.max() + 1.0),
                            tol=spec.tol, kinematics=KIN_CONSISTENT)
    if spec.scheme == M_DIRECT:
        params[P_CAV] = CAV_PROJECTED
    vals, iters, stat = _build_kernel(hs, ws, txs, tys, float(spec.radius),
                                      float(spec.eta), int(spec.grid),
                                      int(spec.scheme), params)
    capped = int(np.count_nonzero(stat & 2))
    return Database(spec, vals.reshape(spec.nh, spec.nw, spec.ntx, spec.nty),
                    capped, int(iters.max()))


def cache_dir():
    d = os.environ.get("TRUBAL_CACHE_DIR")
    if not d:
        d = os.path.join(os.path.expanduser("~"), ".cache", "trubal")
    return d


def cache_path(spec):
    return os.path.join(cache_dir(), f"lubrication_db_{spec.key()}.npz")


def save(db, path):
    s = db.spec
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    tmp = path + ".tmp.npz"
    np.savez(tmp, format_version=np.int64(FORMAT_VERSION),
             h_range=np.array(s.h_range), nh=np.int64(s.nh),
             w_range=np.array(s.w_range), nw=np.int64(s.nw),
             tx_range=np.array(s.tx_range), ntx=np.int64(s.ntx),
             ty_range=np.array(s.ty_range), nty=np.int64(s.nty),
             radius=np.float64(s.radius), eta=np.float64(s.eta),
             hmin=np.float64(s.hmin), grid=np.int64(s.grid),
             scheme=np.int64(s.scheme), tol=np.float64(s.tol),
             n_capped=np.int64(db.n_capped),
             max_iterations=np.int64(db.max_iterations),
             values=db.values,
             checksum=np.array(_checksum(db.values)))
    os.replace(tmp, path)


def load(path, spec=None):
    """Load and verify a table; returns None when it is unusable."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if int(z["format_version"]) != FORMAT_VERSION:
                return None
            found = DatabaseSpec(
                h_range=tuple(float(v) for v in z["h_range"]),
                nh=int(z["nh"]),
                w_range=tuple(float(v) for v in z["w_range"]),
                nw=int(z["nw"]),
                tx_range=tuple(float(v) for v in z["tx_range"]),
                ntx=int(z["ntx"]),
                ty_range=tuple(float(v) for v in z["ty_range"]),
                nty=int(z["nty"]),
                radius=float(z["radius"]), eta=float(z["eta"]),
                hmin=float(z["hmin"]), grid=int(z["grid"]),
                scheme=int(z["scheme"]), tol=float(z["tol"]))
            values = np.array(z["values"])
            if str(z["checksum"]) != _checksum(values):
                return None
            if spec is not None and found != spec:
                return None
            return Database(found, values, int(z["n_capped"]),
                            int(z["max_iterations"]))
    except (OSError, KeyError, ValueError):
        return None


_MEMO = {}


def get_database(spec=None, use_cache=True):
    """Return the table for spec, from memory, the disk cache, or built."""
    spec = spec or DatabaseSpec()
    if spec in _MEMO:
        return _MEMO[spec]
    path = cache_path(spec)
    db = load(path, spec) if use_cache else None
    if db is None:
        db = build(spec)
        if use_cache:
            try:
                save(db, path)
            except OSError:
                pass
    _MEMO[spec] = db
    return db
