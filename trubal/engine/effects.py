"""The effects a step can carry, in one list that the run planner and both step loops read.

stepper.run_steps runs a step phase by phase (each pass over the spheres or pairs a loop of
its own, parallel where it pays); stepper._run_blocks runs the whole run as one parallel loop,
a block of spheres per thread, and carries fewer effects.  Which effects are on is one number,
a bit per effect (``mask``), in the run's numbers (stepper.RUN_EFFECTS): the planner
(plan.RunPlan) sends a run to the blocks loop only when that loop carries every
effect that is on, and each loop refuses a run with an effect it does not carry
(stepper.STATUS_UNCARRIED) instead of leaving the effect out.  tests/test_effects.py runs every
effect through both loops.

Adding an effect: a row here (``blocks``: whether _run_blocks carries it), its switch in
plan.RunPlan.effects_on, its code in the loops that carry it, and a case in tests/test_effects.py.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Effect:
    name: str
    description: str
    blocks: bool          # carried by the one-parallel-loop runner (stepper._run_blocks)


EFFECTS = (
    # (every law of laws/ acts in the one per-pair function both loops call: laws.pair_law)
    Effect("contacts", "the contact laws: springs, friction, Hertz-Mindlin, rolling (laws/)",
           True),
    Effect("dashpots", "the stiffness-proportional contact dashpots (laws/dashpots.py)", True),
    Effect("mass damping", "the mass-proportional damping of motion (motion.py)", True),
    Effect("gravity", "body forces (gravity.py)", True),
    Effect("fixity", "held velocity components (motion.py)", True),
    Effect("servo", "the stress servo's strain rates (servo.py)", True),
    Effect("strain", "the cell's applied strain rates and shear (stepper._deform_cell)", True),
    Effect("walls", "the y walls and their servo (walls.py)", False),
    Effect("lubrication", "pore-fluid forces between near pairs (lubrication_pass.py)", False),
)
BIT = {e.name: 1 << k for k, e in enumerate(EFFECTS)}
ALL = sum(BIT.values())
BLOCKS_CARRY = sum(BIT[e.name] for e in EFFECTS if e.blocks)
PHASES_CARRY = ALL


def mask(names) -> int:
    out = 0
    for name in names:
        out |= BIT[name]
    return out


def names(bits: int) -> list:
    return [e.name for e in EFFECTS if bits & BIT[e.name]]
