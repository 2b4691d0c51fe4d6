"""What sorting the spheres in space would gain: `python bench/spatial_order.py`.

A study, not a feature: the engine keeps spheres in the order they were made.  This script
takes the bench's dense scenes (300, 3,000 and the tiled 24,000 and 81,000), renumbers a copy
of each so that spheres are stored slab by slab in z, row by row in y and along x (bins of one
largest diameter), and measures both with the throughput benchmark's `measure`, on one and two
threads.  The renumbered scene is a different numbering of the same packing, so the physics is
the same; the point is the memory traffic of the contact pass.
"""
from __future__ import annotations

import copy
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def sorted_copy(sim):
    """A copy of sim with its spheres stored in bin order (the list is rebuilt)."""
    sim = copy.deepcopy(sim)
    s = sim.scene.spheres
    lengths = sim.scene.cell.lengths
    bins = np.maximum((lengths / (2.0 * s.radius.max())).astype(int), 1)
    ijk = np.minimum((s.position / lengths * bins).astype(int), bins - 1)
    key = (ijk[:, 2] * bins[1] + ijk[:, 1]) * bins[0] + ijk[:, 0]
    order = np.argsort(key, kind="stable")
    for name, a in vars(s).items():
        if isinstance(a, np.ndarray) and a.shape[:1] == (s.count,):
            setattr(s, name, a[order].copy())
    sim.scene.contacts.valid = False
    return sim


def main():
    import numba
    from bench.performance import compacted, measure, tiled
    from trubal.engine.simulation import THREADED_FROM
    base = compacted(3000)
    most = numba.get_num_threads()
    print(f"{'N':>7s} {'threads':>7s} {'as made':>12s} {'sorted':>12s} {'gain':>6s}")
    for sim0 in (compacted(300), base, tiled(base, 2), tiled(base, 3)):
        n = sim0.scene.spheres.count
        for threads in ([1, 2] if n >= THREADED_FROM and most > 1 else [1]):
            numba.set_num_threads(threads)
            try:
                a = 1.0 / measure(copy.deepcopy(sim0))[0]
                b = 1.0 / measure(sorted_copy(sim0))[0]
            finally:
                numba.set_num_threads(most)
            print(f"{n:7d} {threads:7d} {a / 1e6:10.2f} M {b / 1e6:10.2f} M {b / a - 1:+6.0%}")


if __name__ == "__main__":
    main()
