"""The history file: one CSV row at a regular cycle interval and one at every PRint.

The columns (COLUMNS), their units and meanings are listed in docs/history.md; a test holds that
page to COLUMNS.  TRUBAL's sign convention: tension positive, so compression is negative.
"""
from __future__ import annotations

import csv
import io

from .outfile import OutputFile

COLUMNS = ["cycle", "time", "s11", "s22", "s33", "s12", "s23", "s31", "mean_stress", "deviator",
           "e11", "e22", "e33", "volumetric_strain", "shear_strain", "porosity", "coordination",
           "coordination_mechanical", "coordination_loaded", "rattlers", "sliding_fraction",
           "constraint_ratio", "kinetic_energy", "unbalanced_force", "contacts", "ed11", "ed22",
           "ed33", "source"]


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
