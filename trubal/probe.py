"""PRObe: the protocol that measures a modulus of the assembly, and its report.

500 cycles at zero strain rate (the baseline), 250 cycles of a small strain increment, 500
more at zero strain rate; the modulus is the change in a stress measure between the ends of
the two rest periods over the strain measure.  The scene is put back exactly afterwards (also
when the interrupt stops the probe), so that the cycles after a probe are those of a run that
never probed.  All of it runs through the Simulation's public methods: check_cycle,
copy_state / restore_state, permute_axes, set_strain_rate, cycle, time_step and measure.
(commands/probe.md)
"""
from __future__ import annotations

import math

import numpy as np

from .engine.errors import EngineError

STRAIN = 1.0e-4
CYCLES = (500, 250, 500)   # baseline, increment, rest after it
CHUNK = 50                 # cycles between looks at the interrupt, as a Cycle's history rows
# kind -> (strain increments of ed11 ed22 ed33 ed12 per unit probe, stress measure, strain
# measure) with measures as (coefficients of s11 s22 s33 s12)
KINDS = {
    "E11": ((-1, 0, 0, 0), (1, 0, 0, 0)),
    "E22": ((0, -1, 0, 0), (0, 1, 0, 0)),
    "E33": ((0, 0, -1, 0), (0, 0, 1, 0)),
    "E12": ((0, 0, 0, 1), (0, 0, 0, 1)),
    "E23": ((0, 0, 0, 1), (0, 0, 0, 1)),     # done as E12 in axes (y, z, x)
    "E31": ((0, 0, 0, 1), (0, 0, 0, 1)),     # done as E12 in axes (z, x, y)
    "E1M2": ((1, -1, 0, 0), (1, -1, 0, 0)),
    "E1M3": ((1, 0, -1, 0), (1, 0, -1, 0)),
    "E3M1": ((-1, 0, 1, 0), (-1, 0, 1, 0)),
}
AXES = {"E23": (1, 2, 0), "E31": (2, 0, 1)}
# the probes that make sense with walls: the periodic directions without a wall shear
WITH_WALLS = ("E11", "E33")
# a probe's baseline is at equilibrium when, over its last CYCLES[1] cycles, the stress
# measure drifts by at most DRIFT of the change the increment makes, and the unbalanced force
# at its end is at most UNBALANCED of the mean contact force
DRIFT = 0.1
UNBALANCED = 0.01


def _refuse(reason, text, **data):
    """A probe the scene cannot take, refused as the engine refuses (the front ends print it
    with the line and the command's help), in its final words; the reasons: probe_kind,
    probe_sheared, probe_planar, probe_walls (data: kind)."""
    return EngineError(reason, text, **data).reword(text)


def probe(sim, kind, strain=None, interrupt=None):
    """Run PRObe ``kind`` on ``sim`` and put its state back.  ``interrupt()`` is polled every
    CHUNK cycles, as Cycle polls it.  Returns a dict with modulus, dstress (3x3), dstrain,
    baseline stress, and how settled the baseline was: ``unbalanced`` (mean unbalanced force /
    mean contact force at its end), ``drift`` (the stress measure's change over its last
    CYCLES[1] cycles, as long as the increment takes), ``contacts``; or, when interrupted,
    {"kind", "interrupted": True, "cycles_done", "cycles"}."""
    if kind not in KINDS:
        raise _refuse("probe_kind", f"unknown probe {kind}", kind=kind)
    strain = STRAIN if strain is None else float(strain)
    sc = sim.scene
    if kind in AXES:
        if sc.cell.shear_step != 0.0:
            raise _refuse("probe_sheared", f"PRObe {kind} needs a cell without a shear step "
                          f"(the probe relabels the axes, and the step belongs to x across y)",
                          kind=kind)
        if sim.planar:
            raise _refuse("probe_planar", f"PRObe {kind} shears in z, which 2-D mode forbids",
                          kind=kind)
    if sc.walls.on and kind not in WITH_WALLS:
        raise _refuse("probe_walls", "with walls, only PRObe E11 and E33 (the periodic "
                      "directions without a wall shear) make sense", kind=kind)
    sim.check_cycle({})
    kept = sim.copy_state()
    total = sum(CYCLES)
    done = 0
    try:
        if kind in AXES:
            sim.permute_axes(AXES[kind])
        sc = sim.scene
        rates, measure = KINDS[kind]
        c = np.array(measure, float)
        n0, n1, n2 = CYCLES

        def run(n):
            nonlocal done
            rep = sim.cycle(n, interrupt=interrupt, chunk=CHUNK)
            done += rep.steps
            return rep.interrupted

        def stress_measure(sig):
            if c[3]:
                return sig[0, 1]
            return c[0] * sig[0, 0] + c[1] * sig[1, 1] + c[2] * sig[2, 2]

        stopped = {"kind": kind, "interrupted": True, "cycles_done": 0, "cycles": total}
        sim.set_strain_rate(0.0, 0.0, 0.0, 0.0)
        # the baseline in two parts: its last n1 cycles show how the stress drifts at rest
        # over as many cycles as the increment takes
        if run(n0 - n1):
            return dict(stopped, cycles_done=done)
        settling = sc.stress.copy()
        if run(n1):
            return dict(stopped, cycles_done=done)
        before = sc.stress.copy()
        at_rest = sim.measure()
        drift = stress_measure(before - settling)
        lengths0, step0 = sc.cell.lengths.copy(), sc.cell.shear_step
        dt = sim.time_step()
        sim.set_strain_rate(*(np.array(rates, float) * strain / (n1 * dt)))
        if run(n1):
            return dict(stopped, cycles_done=done)
        sim.set_strain_rate(0.0, 0.0, 0.0, 0.0)
        if run(n2):
            return dict(stopped, cycles_done=done)
        after = sc.stress.copy()
        de = sc.cell.lengths / lengths0 - 1.0
        # the shear step grows by 2 ed12 Ly per unit time: e12 = step / (2 Ly)
        dstep = sc.cell.shear_step - step0
        dstep -= sc.cell.lengths[0] * np.round(dstep / sc.cell.lengths[0])
        e12 = dstep / (2.0 * sc.cell.lengths[1])
        dsig = after - before
        if kind in AXES:
            inv = np.argsort(AXES[kind])
            dsig = dsig[np.ix_(inv, inv)]
            before = before[np.ix_(inv, inv)]
            de = de[inv]
        num = c[0] * dsig[0, 0] + c[1] * dsig[1, 1] + c[2] * dsig[2, 2]
        den = c[0] * de[0] + c[1] * de[1] + c[2] * de[2]
        if c[3]:
            a, b = {"E12": (0, 1), "E23": (1, 2), "E31": (2, 0)}[kind]
            num, den = dsig[a, b], e12
        return {"kind": kind, "interrupted": False,
                "modulus": num / den if den else math.nan, "dstress": dsig,
                "dstrain": den, "stress": before, "cycles": total,
                "stress_change": num, "drift": drift,
                "unbalanced": at_rest["unbalanced_force"], "contacts": at_rest["contacts"]}
    finally:
        sim.restore_state(kept)


def notes(r):
    """What qualifies a probe's modulus (commands/probe.md, 'Equilibrium')."""
    if not r["contacts"]:
        return ["no contact carries force: there is no assembly to measure"]
    out = []
    rest = CYCLES[1]
    change = abs(r["stress_change"])
    drift = abs(r["drift"])
    why = []
    if drift > DRIFT * change:
        share = f"{drift / change:.2g} times" if change else "more than"
        why.append(f"at rest before the increment the stress measure drifted by "
                   f"{drift:.3e} in {rest} cycles, {share} the change of {change:.3e} the "
                   f"increment made; limit {DRIFT:g}")
    if r["unbalanced"] > UNBALANCED:
        why.append(f"mean unbalanced force / mean contact force {r['unbalanced']:.2g} "
                   f"> {UNBALANCED:g}")
    if why:
        out.append("not at equilibrium (" + "; ".join(why) + "): the modulus is not a "
                   "material property; cycle at rest (or to the servo's target) until "
                   "the assembly settles, then probe again")
    if r["modulus"] < 0:
        out.append("the modulus is negative: the stress measure changed against the "
                   "strain increment" + ("" if why else ", although the assembly was "
                                         "at rest (it gave way under the increment)"))
    return out


def report(r, cycle):
    """The lines PRObe prints for the result ``r`` of a probe that ran to its end; ``cycle``
    is the run's cycle (the state's, restored)."""
    kind, d = r["kind"], r["dstress"]
    return (f"probe {kind}: strain increment {r['dstrain']:.4e} over {CYCLES[1]} cycles "
            f"(after {CYCLES[0]} at rest, followed by {CYCLES[2]})\n"
            f"  modulus {r['modulus']:.6e}\n"
            + "".join(f"  note: {n}\n" for n in notes(r))
            + f"  stress change  d11 {d[0, 0]:.4e}  d22 {d[1, 1]:.4e}  d33 {d[2, 2]:.4e}  "
            f"d12 {d[0, 1]:.4e}  d23 {d[1, 2]:.4e}  d31 {d[2, 0]:.4e}\n"
            f"  the state is restored (cycle {cycle})")


def interrupted(r, cycle):
    """What PRObe says when the interrupt stopped it."""
    return (f"probe {r['kind']} interrupted after {r['cycles_done']} of {r['cycles']} cycles; "
            f"no modulus. The state is as before the probe (cycle {cycle})")
