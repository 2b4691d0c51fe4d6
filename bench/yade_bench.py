"""Run under YADE (`yade -n -j T -x bench/yade_bench.py STATE.json OUT.json WARM STEPS`):
bench/peers.py's timed workload.  STATE.json is what peers.export writes (a restarted trubal
sample); the spheres keep their radii, masses, inertias, velocities and spins.

- Contacts: ViscElMat with Law2_ScGeom_ViscElPhys_Basic, the YADE law that has a normal
  dashpot of a given coefficient: Ip2_ViscElMat_ViscElMat_ViscElPhys puts two materials'
  kn, ks and cn in series, so each radius's material gets 2 kn, 2 ks and 2 c_n (c_n =
  beta kn, trubal's explicit normal dashpot), cs = 0, friction angle atan(mu); every contact
  then has kn = ks = 2e8 and c_n exactly (checked and reported).
- The cell: velGrad diag(-rate/2, -rate/2, rate) (constant volume to first order), homoDeform
  3 (the spheres' velocity is the fluctuation plus the field's, as in bench/yade_peer.py); each
  sphere's starting velocity is trubal's (relative to the field) plus the field's.
- NewtonIntegrator damping 0: YADE's damping there is Cundall's non-viscous local damping, not
  trubal's mass-proportional one, which YADE has not.
- InsertionSortCollider verletDist = skin / 2: YADE enlarges each sphere's box by verletDist,
  so pairs closer than the skin are listed, and collides again once a sphere has moved out of
  its enlarged box, as trubal's and LAMMPS's rebuild at half the skin.
OUT.json: the seconds of the timed O.run, the steps, the collider's runs in it, the number of
real contacts and utils.getStress at the end, the version, the threads.
"""
import json
import math
import sys
import time

from yade import Matrix3, O, Vector3, utils
from yade.wrapper import (Bo1_Sphere_Aabb, ForceResetter, Ig2_Sphere_Sphere_ScGeom,
                          InsertionSortCollider, InteractionLoop,
                          Ip2_ViscElMat_ViscElMat_ViscElPhys, Law2_ScGeom_ViscElPhys_Basic,
                          NewtonIntegrator, ViscElMat)


def main(state_path, out_path, warm, steps):
    with open(state_path) as fh:
        st = json.load(fh)
    O.reset()
    O.periodic = True
    O.cell.setBox(*st["lengths"])
    c_n = st["beta"] * st["kn"]
    mats = {}
    for r in st["radii"]:
        mats[r] = O.materials.append(ViscElMat(
            kn=2.0 * st["kn"], ks=2.0 * st["ks"], cn=2.0 * c_n, cs=0.0,
            frictionAngle=math.atan(st["mu"]), density=1000.0))
    rate = st["rate"]
    grad = Matrix3(-0.5 * rate, 0, 0, 0, -0.5 * rate, 0, 0, 0, rate)
    for p, r, m, inertia, v, w in zip(st["position"], st["radius"], st["mass"], st["inertia"],
                                      st["velocity"], st["angular_velocity"]):
        b = utils.sphere(Vector3(*p), r, material=mats[r])
        b.state.mass = m
        b.state.inertia = Vector3(inertia, inertia, inertia)
        b.state.vel = Vector3(*v) + grad * Vector3(*p)
        b.state.angVel = Vector3(*w)
        O.bodies.append(b)
    collider = InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=0.5 * st["skin"])
    O.engines = [
        ForceResetter(),
        collider,
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_ViscElMat_ViscElMat_ViscElPhys()],
                        [Law2_ScGeom_ViscElPhys_Basic()]),
        NewtonIntegrator(damping=0.0, gravity=Vector3(0, 0, 0)),
    ]
    O.dt = st["dt"]
    O.cell.homoDeform = 3
    O.cell.velGrad = grad
    O.run(warm, True)
    before = collider.numAction
    t0 = time.perf_counter()
    O.run(steps, True)
    seconds = time.perf_counter() - t0
    phys = next(i.phys for i in O.interactions if i.isReal)
    g = utils.getStress()
    import yade.config
    out = {"seconds": seconds, "steps": steps, "list_builds": collider.numAction - before,
           "contacts_end": O.interactions.countReal(),
           "mean_stress_end": (g[0, 0] + g[1, 1] + g[2, 2]) / 3.0,
           "contact_kn_ks_cn": [phys.kn, phys.ks, phys.cn],
           "version": str(getattr(yade.config, "version", "?")), "threads": O.numThreads}
    with open(out_path, "w") as fh:
        json.dump(out, fh)


main(sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
