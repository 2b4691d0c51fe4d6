"""The history file: one CSV row at a regular cycle interval and one at every PRint.

The columns, their units, meanings and computations are the registry of output quantities
(``trubal.quantities``); COLUMNS is its list of names, and docs/history.md its table (a test
holds the page to the registry).  TRUBAL's sign convention: tension positive, so compression
is negative.
"""
from __future__ import annotations

import csv
import io

from . import quantities
from .outfile import OutputFile

COLUMNS = quantities.COLUMNS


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
        """A row from Simulation.measure()'s dict ``m``; ``source`` is 'cycle' or 'print'.
        Whole numbers and text as they are, every other number in full precision (repr)."""
        self._write([v if isinstance(v, (int, str)) else repr(float(v))
                     for v in quantities.row(m, source)])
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
