"""Snapshot files (SAve / Restart): everything needed to continue a run exactly.

Format (version 1): a numpy ``.npz`` archive (zip of ``.npy`` arrays, readable with
``numpy.load(path, allow_pickle=False)``) holding
  meta      uint8 array: UTF-8 JSON with format name and version, scalar settings, RNG state
  checksum  uint8 array: SHA-256 over every other array (name, dtype, shape, bytes; sorted)
  (the ``lubrication`` settings are optional in meta: files written before VIScosity existed
  load with lubrication off)
  and one array per field, named ``spheres.position``, ``contacts.shear_force``, ...
No pickle is written or read.  Saving writes a temporary file in the same folder, flushes it
to disk and renames it over the target, so an interrupted save never damages an older file.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
import zipfile

import numpy as np

from .state import Cell, Contacts, Damping, Lubrication, Materials, Scene, Servo, Spheres, Walls

FORMAT = "trubal-snapshot"
VERSION = 1

_SPHERE_FIELDS = ("position", "velocity", "angular_velocity", "rotation", "radius", "mass",
                  "inertia", "size_type", "surface_type", "fixity", "force", "moment")
_MATERIAL_FIELDS = ("radius", "density", "normal_stiffness", "shear_stiffness", "friction")
# written since HERTZ and WALL exist; a file without them loads with both off
_OPTIONAL_MATERIAL_FIELDS = ("hertz_shear_modulus", "hertz_poisson")
_WALL_ARRAYS = ("member", "position", "velocity", "x_velocity", "stress")
_WALL_SCALARS = ("on", "gain", "normal_stress", "max_velocity", "servo")
_CONTACT_FIELDS = ("start", "first", "second", "shear_force", "normal_force", "sliding", "drift")


class SnapshotError(Exception):
    """The file is not a snapshot this version of trubal can continue from."""


def _checksum(arrays: dict) -> np.ndarray:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return np.frombuffer(h.digest(), np.uint8)


def to_arrays(scene: Scene, extra: dict) -> dict:
    arrays = {}
    for f in _SPHERE_FIELDS:
        arrays["spheres." + f] = getattr(scene.spheres, f)
    arrays["spheres.ident"] = scene.spheres.ident
    for f in _MATERIAL_FIELDS:
        arrays["materials." + f] = getattr(scene.materials, f)
    for f in _OPTIONAL_MATERIAL_FIELDS:
        arrays["materials." + f] = getattr(scene.materials, f)
    for f in _WALL_ARRAYS:
        arrays["walls." + f] = getattr(scene.walls, f)
    for f in _CONTACT_FIELDS:
        arrays["contacts." + f] = getattr(scene.contacts, f)
    arrays["cell.lengths"] = scene.cell.lengths
    arrays["cell.strain_rate"] = scene.cell.strain_rate
    arrays["cell.reference_lengths"] = scene.cell.reference_lengths
    arrays["gravity"] = scene.gravity
    arrays["stress"] = scene.stress
    for k, v in extra.get("arrays", {}).items():
        arrays["extra." + k] = v
    meta = {
        "format": FORMAT, "version": VERSION,
        "max_spheres": scene.max_spheres, "box_request": scene.box_request,
        "shear_step": scene.cell.shear_step, "time": scene.time, "cycle": scene.cycle,
        "sorted_at": scene.sorted_at,
        "time_step_fraction": scene.time_step_fraction,
        "damping": vars(scene.damping), "servo": vars(scene.servo),
        "lubrication": vars(scene.lubrication),
        "walls": {f: getattr(scene.walls, f) for f in _WALL_SCALARS},
        "contacts": {"strain_since_build": scene.contacts.strain_since_build,
                     "skin": scene.contacts.skin, "valid": scene.contacts.valid},
        "extra": extra.get("meta", {}),
    }
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    arrays["checksum"] = _checksum(arrays)
    return arrays


def save(path: str, scene: Scene, extra: dict):
    arrays = to_arrays(scene, extra)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".trubal-save-", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def load(path: str):
    """Return (scene, extra) or raise SnapshotError saying what is wrong with the file."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise SnapshotError(f"no such file: {path}") from None
    except OSError as e:
        raise SnapshotError(f"cannot read {path}: {e.strerror}") from None
    except ValueError as e:   # e.g. a NUL character in the name
        raise SnapshotError(f"cannot read {path!r}: {e}") from None
    if not raw.startswith(b"PK"):
        raise SnapshotError(f"{path} is not a trubal snapshot (not an .npz archive)")
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (ValueError, OSError, zipfile.BadZipFile, EOFError, KeyError) as e:
        raise SnapshotError(f"{path} is damaged or truncated ({type(e).__name__}: {e})") from None
    odd = sorted(k for k, v in arrays.items() if not isinstance(v, np.ndarray)
                 or v.dtype.hasobject)
    if odd:   # a member that is not a plain .npy array (np.load hands back its raw bytes)
        raise SnapshotError(f"{path} is not a trubal snapshot (member {odd[0]!r} is not a "
                            f"numeric array)")
    if "meta" not in arrays or "checksum" not in arrays:
        raise SnapshotError(f"{path} is not a trubal snapshot (no meta/checksum)")
    try:
        meta = json.loads(arrays["meta"].tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise SnapshotError(f"{path}: its metadata is damaged") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise SnapshotError(f"{path} is not a trubal snapshot")
    if meta.get("version") != VERSION:
        raise SnapshotError(f"{path} has snapshot format version {meta.get('version')}; this "
                            f"trubal reads version {VERSION}")
    stored = arrays.pop("checksum")
    if not np.array_equal(stored, _checksum(arrays)):
        raise SnapshotError(f"{path} fails its checksum: the file was damaged after it was saved")
    try:
        scene = _scene_from(arrays, meta)
    except (KeyError, TypeError, ValueError) as e:
        raise SnapshotError(f"{path} lacks part of the state ({e})") from None
    extra = {"meta": meta.get("extra", {}),
             "arrays": {k[6:]: v for k, v in arrays.items() if k.startswith("extra.")}}
    return scene, extra


def _scene_from(a: dict, meta: dict) -> Scene:
    spheres = Spheres(**{f: a["spheres." + f].copy() for f in _SPHERE_FIELDS})
    # (files written before large scenes were sorted in space hold spheres in the order made)
    spheres.ident = (a["spheres.ident"].astype(np.int64) if "spheres.ident" in a
                     else np.arange(spheres.radius.shape[0], dtype=np.int64))
    materials = Materials(**{f: a["materials." + f].copy() for f in _MATERIAL_FIELDS})
    for f in _OPTIONAL_MATERIAL_FIELDS:
        if "materials." + f in a:
            setattr(materials, f, a["materials." + f].copy())
    walls = Walls(**{f: a["walls." + f].copy() for f in _WALL_ARRAYS if "walls." + f in a},
                  **{f: meta.get("walls", {})[f] for f in _WALL_SCALARS
                     if f in meta.get("walls", {})})
    cmeta = meta["contacts"]
    contacts = Contacts(**{f: a["contacts." + f].copy() for f in _CONTACT_FIELDS},
                        strain_since_build=float(cmeta["strain_since_build"]),
                        skin=float(cmeta["skin"]), valid=bool(cmeta["valid"]))
    cell = Cell(a["cell.lengths"].copy(), a["cell.strain_rate"].copy(), float(meta["shear_step"]),
                a["cell.reference_lengths"].copy())
    n = spheres.radius.shape[0]
    for f in _SPHERE_FIELDS:
        if getattr(spheres, f).shape[0] != n:
            raise ValueError(f"spheres.{f} has the wrong length")
    return Scene(cell=cell, max_spheres=int(meta["max_spheres"]),
                 box_request=int(meta["box_request"]), spheres=spheres, materials=materials,
                 contacts=contacts, damping=Damping(**meta["damping"]),
                 servo=Servo(**meta["servo"]),
                 lubrication=Lubrication(**meta.get("lubrication", {})), walls=walls,
                 time_step_fraction=float(meta["time_step_fraction"]),
                 gravity=a["gravity"].copy(), time=float(meta["time"]), cycle=int(meta["cycle"]),
                 sorted_at=int(meta.get("sorted_at", -1)),
                 stress=a["stress"].copy())
