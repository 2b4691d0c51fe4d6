"""Run under YADE (`yade -n -x bench/yade_peer.py START.json OUT.json`): trubal's start in a
YADE periodic cell, isotropic strain at a fixed rate, gravity and damping off.

START.json is what bench/validate.py's export_start writes: the cell, the centres, radii,
masses and inertias, the time step, the strain rate, kn, ks and the friction coefficient, the
number of cycles and the cycles at which centres are kept.  OUT.json gets, for every cycle,
utils.getStress, the volume and the number of real interactions; every cycle up to
detail_until and every detail_every-th after, trubal's own stress sum taken here from the
contacts and the number of contacts and of sliding contacts; the centres at the kept cycles.

How each of trubal's settings is reached in YADE (Debian's yade 2023.02a):
- Ip2_FrictMat_FrictMat_FrictPhys gives Kn = 2 E1 R1 E2 R2 / (E1 R1 + E2 R2) and
  Ks = Kn * poisson: a material of its own for each radius with young = kn / R and
  poisson = ks / kn makes every contact's Kn = kn and Ks = ks exactly (checked at the first
  contact and reported in OUT.json);
- the cell: YADE integrates it at the start of a step with the velocity gradient of the step
  before (none in the first step), so the forces of cycle k see the cell of cycle k with the
  centres of cycle k, as in trubal's step; O.cell.volume after the step is that cell's;
- Cell.homoDeform = 3 (HOMO_VEL_2ND: the convective term included) makes YADE's absolute
  velocity the fluctuating velocity plus the field's at the centre, the same central
  differences as trubal's motion.py;
- YADE's centres are not wrapped into the cell (nor on output: compared as nearest images).
"""
import json
import math
import sys

from yade import O, utils
from yade.wrapper import (Bo1_Sphere_Aabb, ForceResetter, FrictMat, Ig2_Sphere_Sphere_ScGeom,
                          InsertionSortCollider, InteractionLoop, Ip2_FrictMat_FrictMat_FrictPhys,
                          Law2_ScGeom_FrictPhys_CundallStrack, NewtonIntegrator, PyRunner)
from yade import Matrix3, Vector3


def main(start_path, out_path):
    with open(start_path) as fh:
        start = json.load(fh)
    dt = start["dt"]
    rate = start["strain_rate"]
    O.reset()
    O.periodic = True
    O.cell.setBox(*start["lengths"])
    materials = {}
    for r in sorted(set(start["radius"])):
        materials[r] = O.materials.append(FrictMat(
            young=start["kn"] / r, poisson=start["ks"] / start["kn"],
            frictionAngle=math.atan(start["mu"]), density=1000.0))
    for c, r, m, inertia in zip(start["position"], start["radius"], start["mass"],
                                start["inertia"]):
        b = utils.sphere(Vector3(*c), r, material=materials[r])
        b.state.mass = m
        b.state.inertia = Vector3(inertia, inertia, inertia)
        O.bodies.append(b)
    keep = sorted(set(start["keep_centres"]))
    rows = {k: [] for k in ("get_stress", "volume", "real", "detail_cycle", "stress",
                            "contacts", "sliding")}
    centres = {}
    stiffness = []

    def record():
        """Between the contact law and the motion: the centres are still those the forces
        were computed with (after NewtonIntegrator, utils.getStress would take the branch
        vectors from the moved centres)."""
        cycle = len(rows["volume"]) + 1
        g = utils.getStress()
        rows["get_stress"].append([[g[a, c] for c in range(3)] for a in range(3)])
        rows["volume"].append(O.cell.volume)
        rows["real"].append(O.interactions.countReal())
        if cycle > start["detail_until"] and cycle % start["detail_every"]:
            return
        # the contacts one by one (slow in Python): every cycle early on, then now and then
        s = [[0.0] * 3 for _ in range(3)]
        n_c = n_s = 0
        for i in O.interactions:
            if not i.isReal:
                continue
            n_c += 1
            phys = i.phys
            if not stiffness:
                stiffness.extend([phys.kn, phys.ks, phys.tangensOfFrictionAngle])
            fn = phys.normalForce
            fs = phys.shearForce
            # at Coulomb's cap, Law2 has scaled |Fs| to mu |Fn| (to rounding)
            if fs.norm() > 0 and fs.norm() >= phys.tangensOfFrictionAngle * fn.norm() * (1 - 1e-9):
                n_s += 1
            b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
            branch = b2.state.pos + O.cell.hSize * i.cellDist - b1.state.pos
            f = fn + fs     # on body 2 from body 1, as trubal's "on j from i"
            for a in range(3):
                for c in range(3):
                    s[a][c] += f[a] * branch[c]
        vol = O.cell.volume
        rows["detail_cycle"].append(cycle)
        rows["stress"].append([[-0.5 * (s[a][c] + s[c][a]) / vol for c in range(3)]
                               for a in range(3)])
        rows["contacts"].append(n_c)
        rows["sliding"].append(n_s)

    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=0.1 * min(start["radius"])),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                        [Law2_ScGeom_FrictPhys_CundallStrack()]),
        PyRunner(command="record()", iterPeriod=1, initRun=True),
        NewtonIntegrator(damping=0.0, gravity=Vector3(0, 0, 0)),
    ]
    O.dt = dt
    O.cell.homoDeform = 3
    O.cell.velGrad = Matrix3(rate[0], 0, 0, 0, rate[1], 0, 0, 0, rate[2])
    globals()["record"] = record      # PyRunner's command runs in the script's globals
    for k in keep + [start["cycles"]]:
        if k > O.iter:
            O.run(k - O.iter, True)
        if k in keep:
            # unwrapped: a centre and its image differ by whole cells of the same cycle
            # (O.cell.wrap would wrap into the cell of the next step)
            centres[str(k)] = [list(b.state.pos) for b in O.bodies]
    out = dict(rows, centres=centres, stiffness=stiffness or None,
               cell_size=list(O.cell.size), version=str(getattr(__import__("yade.config")
                                                               .config, "version", "?")))
    with open(out_path, "w") as fh:
        json.dump(out, fh)


main(sys.argv[1], sys.argv[2])
