"""What a law declares (its registration), read by the engine's generic parts.

A law is scalar functions (its own module) plus one ``Law`` record: the per-surface-pair
tables it reads, the columns of per-pair history it carries, its stiffness for the critical
time step, and the line that describes it in a scene's summary.  The pair table
(``Contacts.history``), list rebuilds, the space sort, checkpoints, snapshots and the time
step all act from these declarations, so a new law adds no code to any of them.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np


@dataclass(frozen=True)
class PairTable:
    """A parameter per pair of surface types (symmetric), held in ``Materials.tables``."""
    name: str                   # e.g. "friction"; also its snapshot name (materials.NAME)
    description: str            # what the value is, with its unit
    optional: bool = False      # written to snapshots only when not all zero (newer tables:
    #                             files without them load with zeros, and files of scenes
    #                             that never use them stay byte-equal to older versions')


@dataclass(frozen=True)
class HistoryField:
    """Columns of per-pair history one law carries from step to step."""
    name: str                   # Contacts attribute and snapshot name (contacts.NAME)
    width: int                  # 1 (a scalar) or 3 (a vector in the cell's axes)
    swap_sign: float            # factor when a pair's spheres swap order (force on j: -1)
    dtype: type = np.float64    # as a snapshot stores it
    optional: bool = False      # written to snapshots only when not all zero (see PairTable)


@dataclass(frozen=True)
class Law:
    name: str
    description: str
    tables: tuple = ()
    history: tuple = ()
    # extra stiffness per surface pair for the critical time step, 2 sqrt(m_min / k): a
    # function of the tables (name -> (T, T) array) giving a (T, T) array, or None
    time_step_stiffness: Optional[Callable] = None
    # the law's line in a scene's summary (None: nothing to say), from the tables
    summary: Optional[Callable] = field(default=None)
    # whether the scene uses the law (from the tables); None: whenever it is compiled in.
    # An inactive law is left out of the compiled passes and costs nothing.
    active: Optional[Callable] = field(default=None)
