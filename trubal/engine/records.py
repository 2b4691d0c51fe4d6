"""The named records the step loop takes (stepper.run_steps), built by the run plan
(Simulation._refresh_plan).  Named tuples: numba reads their fields by name in compiled code at
no cost, and a record that is None (an effect that is off) compiles the loop without it."""
from collections import namedtuple

# the spheres' arrays (step_per_mass: dt / mass and dt / inertia, per sphere)
SphereArrays = namedtuple("SphereArrays", (
    "position", "velocity", "angular_velocity", "rotation", "radius", "mass", "inertia",
    "step_per_mass", "surface_type", "fixity", "force", "moment"))
# the pair list, sorted by first sphere (start: where each sphere's pairs begin), and what it
# carries (drift: each sphere's displacement since it was built)
PairArrays = namedtuple("PairArrays", ("start", "first", "second", "history", "drift"))
# the cell: widths, strain rates (ed11 ed22 ed33 ed12) and the stress it measures
CellArrays = namedtuple("CellArrays", ("lengths", "strain_rate", "stress"))
# the pore fluid (lubrication_pass.py): lanes, the threads that share the fluid's phase 1
FluidSettings = namedtuple("FluidSettings", ("viscosity", "method", "grid", "params", "lanes",
                                             "work"))
# the y walls (walls.wall_update)
WallState = namedtuple("WallState", ("member", "position", "velocity", "x_velocity", "stress",
                                     "params"))
# the threads' blocks of spheres and their buffers (contact.contact_pass_blocks): each
# sphere's cross pairs' rows (incoming_start, incoming) and the rows (``results``: the
# shares of force they keep), the pair chunks' tallies; moved: motion's scratch per chunk
# (motion.advance_blocks); segments: contact.segment_bounds, which the threads share, and
# rows_before, the cross rows before each segment's (contact.cross_rows)
BlockBuffers = namedtuple("BlockBuffers", (
    "bounds", "start", "incoming_start", "incoming", "results", "tally", "moved", "segments",
    "rows_before"))
