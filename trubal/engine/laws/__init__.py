"""The contact laws: one module each, registered here, composed here into the one per-pair
function (``pair_law``) that both contact passes (contact.py) call.

- kinematics.py  relative velocities, turning a carried vector into the contact plane
- linear.py      TRUBAL's linear springs with the Coulomb cap (thesis C.1)
- hertz.py       Hertz-Mindlin stiffnesses (HERTZ)
- dashpots.py    the stiffness-proportional dashpots (DAmping ... DASHPOT)
- rolling.py     rolling resistance (ROLling)

Adding a law: write its module (scalar functions and a ``Law`` record, base.py), add the
record to ``LAWS`` and, if it acts at contacts, its call to ``pair_law``.  Its tables,
history columns, time-step stiffness and summary line then reach the scene, the pair table,
list rebuilds, the space sort, checkpoints, snapshots and the time step with no other change.
A law the scene does not use (``Law.active``) is passed to the passes as None, so that numba
compiles them without its code.

The linear springs, the Coulomb cap and the dashpots are written over numbers that may be
floats or several contacts' lanes (a lanes vector): a choice is ``lanes.sel``, a costly rare
branch ``if lanes.any_(...)``, never a plain ``if`` on a contact's value.  The contact pass
then runs them lanes.WIDTH contacts at a time where the scene's laws allow it (``in_lanes``).
A law written for floats only (Hertz, rolling) works as it is: a scene that uses it runs one
contact at a time; to let it run in lanes too, write it the same way and widen ``in_lanes``.
"""
from collections import namedtuple

import numba as nb
import numpy as np
from numba.core import types
from numba.extending import overload

from . import dashpots, hertz, linear, rolling
from .base import HistoryField, Law, PairTable  # noqa: F401 (what a law module declares)
from .dashpots import dashpot_force
from .hertz import hertz_stiffness
from .kinematics import normal_and_tangent, turn_into_plane
from .linear import coulomb_shear
from .rolling import rolling_moment

LAWS = (linear.LAW, hertz.LAW, dashpots.LAW, rolling.LAW)

# ----- the per-pair history: one block of columns per pair, from the laws' declarations -----
HISTORY_FIELDS = tuple(f for law in LAWS for f in law.history)


def _offsets(fields):
    at, out = 0, {}
    for f in fields:
        out[f.name] = at
        at += f.width
    return out, at


HISTORY_COLUMNS, HISTORY_WIDTH = _offsets(HISTORY_FIELDS)
SHEAR = HISTORY_COLUMNS["shear_force"]         # (3) the shear force on j
NORMAL = HISTORY_COLUMNS["normal_force"]       # the normal spring force
SLIDING = HISTORY_COLUMNS["sliding"]           # 1.0 while at the Coulomb limit
ROLLING = HISTORY_COLUMNS["rolling_moment"]    # (3) the rolling moment on j
# the factor of each column when a pair's spheres swap order, and the vector columns (which
# follow a relabelling of the cell's axes)
SWAP_SIGNS = np.concatenate([np.full(f.width, f.swap_sign) for f in HISTORY_FIELDS])
VECTOR_FIELDS = tuple(f for f in HISTORY_FIELDS if f.width == 3)


def new_history(pairs, width=HISTORY_WIDTH):
    return np.zeros((pairs, width))


def history_width(tables):
    """The columns a scene's pairs carry: every law's up to the last one the scene uses, so
    that laws registered later and not used (rolling, in most scenes) cost no memory."""
    width = at = 0
    for law in LAWS:
        w = sum(f.width for f in law.history)
        if w and (law.active is None or law.active(tables)):
            width = at + w
        at += w
    return width


def history_field(history, name):
    """A view of one field's columns ((P, 3) for a vector, (P,) for a scalar); zeros (a
    copy) for a field the pairs do not carry now (its law unused)."""
    at = HISTORY_COLUMNS[name]
    width = next(f.width for f in HISTORY_FIELDS if f.name == name)
    if at + width > history.shape[1]:
        return np.zeros((history.shape[0], width) if width > 1 else history.shape[0])
    return history[:, at:at + width] if width > 1 else history[:, at]


# ----- parameter tables per pair of surface types ----------------------------------------
TABLES = tuple(t for law in LAWS for t in law.tables)
TABLE_INDEX = {t.name: k for k, t in enumerate(TABLES)}
T_NORMAL_STIFFNESS = TABLE_INDEX["normal_stiffness"]
T_SHEAR_STIFFNESS = TABLE_INDEX["shear_stiffness"]
T_FRICTION = TABLE_INDEX["friction"]
T_ROLLING_FRICTION = TABLE_INDEX["rolling_friction"]


def stacked_tables(tables):
    """The tables (name -> (T, T)) as the passes read them: one (n_tables, T, T) array."""
    return np.stack([tables[t.name] for t in TABLES])


def time_step_stiffness(tables):
    """(T, T): the stiffness per surface pair that the critical time step is taken from
    (2 sqrt(m_min / k)), the sum of the active laws' contributions."""
    k = None
    for law in LAWS:
        if law.time_step_stiffness is None or (law.active is not None
                                               and not law.active(tables)):
            continue
        # (a coefficient too large for its square gives k = inf: the time step is then 0,
        # which a Cycle refuses with a message; numpy's warning would say nothing more)
        with np.errstate(over="ignore", invalid="ignore"):
            part = law.time_step_stiffness(tables)
            k = part if k is None else k + part
    return k


def summaries(tables):
    """The active laws' lines for a scene's summary."""
    out = []
    for law in LAWS:
        if law.summary is not None and (law.active is None or law.active(tables)):
            line = law.summary(tables)
            if line:
                out.append(line)
    return out


# what the passes take (``laws`` of pair_law): the stacked tables, then a switch per law a
# scene may not use, None when it is off: Hertz-Mindlin's arrays (size type per sphere, shear
# modulus and Poisson's ratio per size type), rolling's table index
ContactLaws = namedtuple("ContactLaws", ("tables", "hertz", "rolling"))


def kernel_laws(tables, hertz_arrays):
    """The ContactLaws of a scene's tables (and Hertz's arrays, None when off)."""
    roll = T_ROLLING_FRICTION if rolling.LAW.active(tables) else None
    return ContactLaws(stacked_tables(tables), hertz_arrays, roll)


# ----- switches: a law the scene does not use is None in ``laws``; its switch's overload
# then compiles to nothing (numba types None apart, so no branch is left in the passes)
def normal_stiffness_and_force(hertz_arrays, i, j, ri, rj, overlap, kn, ks):
    """(kn, ks, Fn) of a touching pair: the linear springs, or Hertz-Mindlin's."""
    raise NotImplementedError("compiled code only")


@overload(normal_stiffness_and_force, inline="always")
def _normal_stiffness_and_force(hertz_arrays, i, j, ri, rj, overlap, kn, ks):
    if isinstance(hertz_arrays, types.NoneType):
        def linear(hertz_arrays, i, j, ri, rj, overlap, kn, ks):
            return kn, ks, kn * overlap
        return linear

    def hertz_mindlin(hertz_arrays, i, j, ri, rj, overlap, kn, ks):
        # the properties of the first sphere's size type, else the second's
        h_size, h_gmod, h_poiss = hertz_arrays
        t = h_size[i]
        if h_gmod[t] <= 0.0:
            t = h_size[j]
        return hertz_stiffness(h_gmod[t], h_poiss[t], ri, rj, overlap, kn, ks)
    return hertz_mindlin


def add_rolling(roll, history, p, tables, ti, tj, nx, ny, nz, wrx, wry, wrz, kn, ri, rj, fn,
                dt, mjx, mjy, mjz, mix, miy, miz):
    """The moments on j and i with the pair's rolling moment added (rolling.py)."""
    raise NotImplementedError("compiled code only")


@overload(add_rolling, inline="always")
def _add_rolling(roll, history, p, tables, ti, tj, nx, ny, nz, wrx, wry, wrz, kn, ri, rj, fn,
                 dt, mjx, mjy, mjz, mix, miy, miz):
    if isinstance(roll, types.NoneType):
        def off(roll, history, p, tables, ti, tj, nx, ny, nz, wrx, wry, wrz, kn, ri, rj, fn, dt,
                mjx, mjy, mjz, mix, miy, miz):
            return mjx, mjy, mjz, mix, miy, miz
        return off

    def on(roll, history, p, tables, ti, tj, nx, ny, nz, wrx, wry, wrz, kn, ri, rj, fn, dt,
           mjx, mjy, mjz, mix, miy, miz):
        rstar = ri * rj / (ri + rj)
        mrx, mry, mrz = rolling_moment(history[p, ROLLING], history[p, ROLLING + 1],
                                       history[p, ROLLING + 2], nx, ny, nz, wrx, wry, wrz, kn,
                                       tables[roll, ti, tj], rstar, fn, dt)
        history[p, ROLLING] = mrx
        history[p, ROLLING + 1] = mry
        history[p, ROLLING + 2] = mrz
        return mjx + mrx, mjy + mry, mjz + mrz, mix - mrx, miy - mry, miz - mrz
    return on


# ----- the composed law ---------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def clear_pair(history, p):
    """A pair that stopped touching forgets all it carried."""
    for k in range(history.shape[1]):
        history[p, k] = 0.0


@nb.njit(cache=True, inline="always")
def carry(history, p, sx, sy, sz, fn, sliding):
    """What a touching pair carries to its next step: its shear and normal force, whether it
    slid."""
    history[p, SHEAR] = sx
    history[p, SHEAR + 1] = sy
    history[p, SHEAR + 2] = sz
    history[p, NORMAL] = fn
    history[p, SLIDING] = 1.0 if sliding else 0.0


@nb.njit(cache=True, inline="always")
def touching_before(history, p):
    return history[p, NORMAL] != 0.0 or history[p, SLIDING] != 0.0


@nb.njit(cache=True, error_model="numpy", inline="always")
def spring_and_dashpot_forces(kn, ks, mu, fn, nx, ny, nz, vx, vy, vz, shear_x, shear_y,
                              shear_z, fn_old, beta, dashpot_mode, share, dt):
    """The springs, the Coulomb cap and the dashpots of a touching contact, as a pure function
    of its carried shear force and normal force (fn_old) and this step's normal n, normal
    force fn and contact-point velocity v; floats, or lanes.WIDTH contacts in a lanes vector.
    Returns (slid, force on j (3), n x its tangential part (3), shear force to carry (3))."""
    vn, tx, ty, tz = normal_and_tangent(vx, vy, vz, nx, ny, nz)
    ox, oy, oz = turn_into_plane(shear_x, shear_y, shear_z, nx, ny, nz)
    sx, sy, sz, slid = coulomb_shear(ox, oy, oz, ks, tx, ty, tz, dt, mu, fn)
    fx = fn * nx + sx
    fy = fn * ny + sy
    fz = fn * nz + sz
    if beta > 0.0:
        cn, gx, gy, gz = dashpot_force(dashpot_mode, beta, kn, ks, vn, tx, ty, tz, share, slid,
                                       fn - fn_old, sx - ox, sy - oy, sz - oz, dt)
        fx -= cn * nx + gx
        fy -= cn * ny + gy
        fz -= cn * nz + gz
    # the tangential part turns both spheres: each moment is -r (n x Ft)
    fdn = fx * nx + fy * ny + fz * nz
    ftx = fx - fdn * nx
    fty = fy - fdn * ny
    ftz = fz - fdn * nz
    return (slid, fx, fy, fz, ny * ftz - nz * fty, nz * ftx - nx * ftz, nx * fty - ny * ftx,
            sx, sy, sz)


@nb.njit(cache=True, error_model="numpy", inline="always")
def pair_law(p, i, j, ti, tj, history, laws, ri, rj, nx, ny, nz, overlap, vx, vy, vz,
             wix, wiy, wiz, wjx, wjy, wjz, beta, dashpot_mode, share, dt):
    """The forces of touching pair p (i, j) for one step, from its geometry (unit normal n
    from i to j, overlap) and the relative velocity v of j's contact point: updates the
    pair's history and returns (state: 1 sticking, 2 sliding; force on j (3); moment on j
    (3); moment on i (3)).  ``laws``: kernel_laws(); ``share``: dashpots.implicit_share (the
    implicit dashpots only)."""
    tables, hertz_arrays, roll = laws
    mu = tables[T_FRICTION, ti, tj]
    kn, ks, fn = normal_stiffness_and_force(hertz_arrays, i, j, ri, rj, overlap,
                                            tables[T_NORMAL_STIFFNESS, ti, tj],
                                            tables[T_SHEAR_STIFFNESS, ti, tj])
    slid, fx, fy, fz, cx, cy, cz, sx, sy, sz = spring_and_dashpot_forces(
        kn, ks, mu, fn, nx, ny, nz, vx, vy, vz, history[p, SHEAR], history[p, SHEAR + 1],
        history[p, SHEAR + 2], history[p, NORMAL], beta, dashpot_mode, share, dt)
    carry(history, p, sx, sy, sz, fn, slid)
    mjx, mjy, mjz = -rj * cx, -rj * cy, -rj * cz
    mix, miy, miz = -ri * cx, -ri * cy, -ri * cz
    mjx, mjy, mjz, mix, miy, miz = add_rolling(
        roll, history, p, tables, ti, tj, nx, ny, nz, wjx - wix, wjy - wiy, wjz - wiz, kn, ri,
        rj, fn, dt, mjx, mjy, mjz, mix, miy, miz)
    return 2 if slid else 1, fx, fy, fz, mjx, mjy, mjz, mix, miy, miz


def in_lanes(laws):
    """Whether the contact pass may run these laws several contacts at a time (lanes):
    the laws written for lanes (linear, dashpots); Hertz and rolling run one at a time."""
    raise NotImplementedError("compiled code only")


@overload(in_lanes, inline="always")
def _in_lanes(laws):
    hertz_type, roll_type = laws.types[1], laws.types[2]
    ok = isinstance(hertz_type, types.NoneType) and isinstance(roll_type, types.NoneType)
    return (lambda laws: True) if ok else (lambda laws: False)
