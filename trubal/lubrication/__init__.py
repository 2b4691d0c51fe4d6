"""Pore-fluid lubrication (Reynolds equation) for trubal.

Public entry points:

* :func:`pair_force` -- numba scalar kernel for the engine's pair loop;
* :func:`solve_pair` -- Python wrapper returning a :class:`PairSolution`;
* :mod:`closed_form` -- closed-form squeeze force, implicit gap update;
* :mod:`database` -- the thesis's tabulated method;
* :mod:`constants` -- method codes, params layout, status bits.
"""

import os as _os

# numba's OpenMP workers otherwise busy-wait after each parallel region (the direct method's
# pair solves, the table build); on a machine whose cores are shared that spinning slowed the
# database method's runs 18-fold (130 against 2300 cycles/s).  A user's own setting wins.
_os.environ.setdefault("OMP_WAIT_POLICY", "passive")

from .constants import (M_CLOSED, M_DATABASE, M_DIRECT, M_THESIS, ST_BAD_INPUT,
                        ST_CAP, ST_INACTIVE, ST_OK, ST_OUT_OF_TABLE,
                        default_params, work_size)
from .closed_form import (implicit_normal_gap_update, squeeze_coefficient,
                          squeeze_force)
from .reynolds import PairSolution, pair_force, solve_field, solve_pair

__all__ = [
    "M_CLOSED", "M_DIRECT", "M_THESIS", "M_DATABASE",
    "ST_OK", "ST_INACTIVE", "ST_CAP", "ST_OUT_OF_TABLE", "ST_BAD_INPUT",
    "default_params", "work_size", "pair_force", "solve_field", "solve_pair",
    "PairSolution", "squeeze_force", "squeeze_coefficient",
    "implicit_normal_gap_update",
]
