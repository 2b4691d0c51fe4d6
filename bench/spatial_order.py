"""What storing spheres in space order gains: `python bench/spatial_order.py`.

From SORT_FROM spheres on the engine stores the spheres in space order and sorts them again
every SORT_EVERY cycles (Simulation.sort_spheres).  This study measures the bench's dense
scenes (300, 3,000 and the tiled 24,000 and 81,000) with the throughput benchmark's `measure`
twice, with the sorting switched off and on, on one and two threads.
"""
from __future__ import annotations

import copy
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main():
    import numba
    from bench.performance import compacted, measure, tiled
    from trubal.engine import simulation as simmod
    base = compacted(3000)
    most = numba.get_num_threads()
    keep = simmod.SORT_FROM
    print(f"{'N':>7s} {'threads':>7s} {'unsorted':>12s} {'sorted':>12s} {'gain':>6s}")
    for sim0 in (compacted(300), base, tiled(base, 2), tiled(base, 3)):
        n = sim0.scene.spheres.count
        for threads in ([1, 2] if n >= simmod.THREADED_FROM and most > 1 else [1]):
            numba.set_num_threads(threads)
            try:
                simmod.SORT_FROM = 10 ** 12
                a = 1.0 / measure(copy.deepcopy(sim0))[0]
                simmod.SORT_FROM = min(keep, n)
                b = 1.0 / measure(copy.deepcopy(sim0))[0]
            finally:
                simmod.SORT_FROM = keep
                numba.set_num_threads(most)
            print(f"{n:7d} {threads:7d} {a / 1e6:10.2f} M {b / 1e6:10.2f} M {b / a - 1:+6.0%}")


if __name__ == "__main__":
    main()
