"""How large are the fluid forces in the 300-sphere triaxial?  A scan of viscosity and axial
strain rate: for each, the drained triaxial deck from gencom22m.sav (make it with
`trubal run inputs/compaction.dat` in the folder given) is run BLOCKS x 250 cycles by the
database method, then the fluid forces of the last step are compared with the contact forces
(Simulation.lubrication_measure): mean and largest fluid force over the mean contact normal
force, and the fluid's share of the deviator stress.

    python bench/lubrication_forces.py /tmp/x [--blocks 2]
"""
import argparse
import io
import os

from trubal.session import Options, Session


def one(folder, vis, rate, blocks):
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=folder))
    for line in ["restart gencom22m.sav", "gain 1.0e-8 1e-3", "frac 0.05",
                 f"vis {vis} method database", f"grid 0 0 {-rate:g} 0 0 0"]:
        s.execute(line)
    for _ in range(blocks):
        s.execute("c 250 S1MS2=-1.0e5")
    return s.sim.lubrication_measure()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("folder")
    ap.add_argument("--blocks", type=int, default=2)
    a = ap.parse_args()
    print("| viscosity | strain rate | mean F_fluid / mean F_contact | largest F_fluid / mean "
          "F_contact | fluid share of q |")
    print("|---|---|---|---|---|")
    for rate in (5e-4, 5e-3):
        for vis in (1, 10, 100, 1000, 10000):
            m = one(os.path.abspath(a.folder), vis, rate, a.blocks)
            print(f"| {vis:g} | {rate:g} | {m['ratio_mean']:.2e} | {m['ratio_max']:.2e} | "
                  f"{m['deviator_share']:+.2e} |", flush=True)


if __name__ == "__main__":
    main()
