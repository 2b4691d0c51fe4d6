"""Space order of the spheres: neighbours near each other in memory, and a thread's block of
spheres a slab of the cell (Simulation.sort_spheres decides when).  Works on a Scene alone."""
import numpy as np

from . import laws


def space_order(scene):
    """The storage order that puts the spheres by bins of one largest diameter, slab by slab
    in z, row by row in y, along x (from the positions alone: deterministic), or None when
    they are in that order already."""
    s, cell = scene.spheres, scene.cell
    n = s.count
    if n < 2:
        return None
    bins = np.maximum((cell.lengths / (2.0 * float(s.radius.max()))).astype(np.int64), 1)
    ijk = np.minimum((s.position / cell.lengths * bins).astype(np.int64), bins - 1)
    np.maximum(ijk, 0, out=ijk)
    key = (ijk[:, 2] * bins[1] + ijk[:, 1]) * bins[0] + ijk[:, 0]
    order = np.argsort(key, kind="stable")
    return None if np.array_equal(order, np.arange(n)) else order


def reorder(scene, order):
    """Store the spheres in ``order``: every per-sphere array permuted in place (so what holds
    one stays valid), the pair list carried over to the new numbering (the same pairs, so no
    rebuild: a pair whose spheres swap order has its history turned by laws.SWAP_SIGNS, e.g.
    the opposite shear force, the force on its new second sphere).  The spheres keep their
    numbers in ``ident``."""
    s, c, w = scene.spheres, scene.contacts, scene.walls
    n = s.count
    for a in vars(s).values():
        if isinstance(a, np.ndarray) and a.shape[:1] == (n,):
            a[...] = a[order]
    if w.member.shape[0] == n:
        w.member[...] = w.member[order]
    where = np.empty(n, np.int64)
    where[order] = np.arange(n)
    if c.drift.shape[0] == n:
        c.drift[...] = c.drift[order]
    if c.first.shape[0]:
        a, b = where[c.first], where[c.second]
        swap = a > b
        i, j = np.where(swap, b, a), np.where(swap, a, b)
        history = c.history.copy()
        history[swap] *= laws.SWAP_SIGNS[:history.shape[1]]
        pairs = np.lexsort((j, i))
        c.first, c.second = i[pairs], j[pairs]
        c.history = history[pairs]
        c.start = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(c.first, minlength=n), out=c.start[1:])
