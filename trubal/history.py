"""The history file: one CSV row at a regular cycle interval and one at every PRint.

Columns (TRUBAL's sign convention: tension positive, so compression is negative):
  cycle              cycles done since the problem was created (Start)
  time               simulated time
  s11 s22 s33        normal stresses of the cell (eq. 4.7 of the thesis: sum of contact force x
  s12 s23 s31        branch vector over the cell volume); shear stresses
  mean_stress        (s11 + s22 + s33) / 3
  deviator           s33 - (s11 + s22) / 2   (axial minus lateral in the triaxial deck)
  e11 e22 e33        cell strains L/L_ref - 1 against the cell when the deck began (Start or
                     Restart); negative in compression
  volumetric_strain  V/V_ref - 1
  shear_strain       eps_q = 2/3 (e33 - (e11 + e22)/2)
  porosity           1 - (volume of spheres) / (cell volume), overlaps ignored
  coordination       contacts per sphere, 2 C / N
  sliding_fraction   fraction of contacts at the Coulomb limit
  constraint_ratio   R = r/3 (2 - S) with r the coordination and S the sliding fraction
  kinetic_energy     of the motion relative to the strain field, translation and rotation
  unbalanced_force   mean resultant force on the spheres over the mean contact force
  contacts           number of contacts
  ed11 ed22 ed33     cell strain rates at that moment (the servo changes them)
  source             'cycle' for the regular rows, 'print' for a row written by PRint
"""
from __future__ import annotations

import csv
import io

from .outfile import OutputFile

COLUMNS = ["cycle", "time", "s11", "s22", "s33", "s12", "s23", "s31", "mean_stress", "deviator",
           "e11", "e22", "e33", "volumetric_strain", "shear_strain", "porosity", "coordination",
           "sliding_fraction", "constraint_ratio", "kinetic_energy", "unbalanced_force",
           "contacts", "ed11", "ed22", "ed33", "source"]


class History:
    """Each row goes to the file as it is recorded (rows written survive a later failure);
    the file is locked against a second run (OutputError: the session words it)."""

    def __init__(self, path: str):
        self.path = path
        self._fh = OutputFile(path)
        self._line = io.StringIO()
        self._w = csv.writer(self._line)
        try:
            self._write(COLUMNS)
        except BaseException:
            self._fh.close()
            raise
        self.rows = 0

    def _write(self, row):
        self._line.seek(0)
        self._line.truncate()
        self._w.writerow(row)
        self._fh.write(self._line.getvalue())

    def record(self, m: dict, source: str):
        m = dict(m)
        m["shear_strain"] = 2.0 / 3.0 * (m["e33"] - 0.5 * (m["e11"] + m["e22"]))
        m["source"] = source
        self._write([m[c] if isinstance(m[c], (int, str)) else repr(float(m[c]))
                     for c in COLUMNS])
        self.rows += 1

    def flush(self):
        self._fh.flush()

    def close(self):
        self._fh.close()


def read(path: str) -> dict:
    """Read a history file into columns of floats (the source column stays text)."""
    import numpy as np
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = {}
    if not rows:
        return {c: np.zeros(0) for c in COLUMNS}
    for c in rows[0]:
        if c == "source":
            out[c] = [r[c] for r in rows]
        else:
            out[c] = np.array([float(r[c]) for r in rows])
    return out
