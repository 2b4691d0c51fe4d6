"""A run's plan: what the step loop takes besides the state, gathered once per Cycle (and kept
for the next one when nothing has touched the scene in between: Simulation.cycle's
``resume``), and the watch over a run's chunks.  Built from the scene and the values the
Simulation hands in; it never calls back into the Simulation."""
from __future__ import annotations

import numpy as np

from . import effects, laws
from . import walls as wall_logic
from .errors import Note
from .laws.dashpots import counts_contacts
from .records import CellArrays, FluidSettings, PairArrays, SphereArrays, WallState
from .stepper import (N_RUN, N_SERVO, N_STATS, RUN_CELL, RUN_SERVO_ACTIVE, RUN_SERVO_VALUES,
                      RUN_STATS, RUN_THREADS, STAT_KINETIC, STAT_SERVO_SWINGS)

OVERLAP_LIMIT = 0.5  # of the smaller radius: beyond this the run is not physical


class RunPlan:
    __slots__ = ("scene", "targets", "at", "dt", "rmax", "numbers", "laws", "hertz_on",
                 "held", "gravity", "lubrication", "sorting", "scalars", "skin", "reach",
                 "fixity", "walls", "has_fixity", "step_per_mass", "threaded", "alpha", "beta",
                 "dashpot", "stats", "args", "entry", "synced", "has_zero", "watch", "effects",
                 "counts")

    def __init__(self, scene, targets, dt, summary, values, active, fluid, lanes):
        """``summary``: the cycle_prep.SceneSummary; ``values``, ``active``: the servo's
        packed targets; ``fluid``: (params, work) of the fluid, None when it is off; ``lanes``:
        the threads that share the fluid's phase 1."""
        s, mat, d = scene.spheres, scene.materials, scene.damping
        self.scene, self.targets = scene, dict(targets)
        self.at = None
        # (a target of 0 is checked afresh: 0.0 == -0.0 would keep the other's sign)
        self.has_zero = 0.0 in self.targets.values()
        self.watch = Watch()
        self.dt, self.rmax = dt, summary.largest_radius
        # the run's numbers (stepper's RUN_*); the cell's scalars and the stats are views
        numbers = self.numbers = np.zeros(N_RUN)
        numbers[RUN_SERVO_VALUES:RUN_SERVO_VALUES + N_SERVO] = values
        numbers[RUN_SERVO_ACTIVE:RUN_SERVO_ACTIVE + N_SERVO] = active
        self.scalars = numbers[RUN_CELL:RUN_CELL + 3]
        self.stats = numbers[RUN_STATS:RUN_STATS + N_STATS]
        self.hertz_on, self.held = summary.hertz_on, summary.any_held
        self.gravity = scene.gravity if summary.gravity_on else None
        lub = scene.lubrication
        self.lubrication = None if fluid is None else FluidSettings(
            float(lub.viscosity), int(lub.method), int(lub.grid), fluid[0], lanes, fluid[1])
        self.laws = laws.kernel_laws(
            mat.tables,
            (s.size_type, mat.hertz_shear_modulus, mat.hertz_poisson) if self.hertz_on
            else None)
        self.sorting = False
        self.alpha = d.mass_coefficient
        self.beta = d.stiffness_coefficient
        self.dashpot = d.dashpot
        # each sphere's contacts (this step's, the next's) for the implicit dashpots alone:
        # None compiles the passes without counting
        self.counts = None
        self.entry = None
        self.synced = False

    def refresh(self, scene, planar, skin, reach, threaded, fluid_work, full):
        """What follows the pair list: its reach, the threads' blocks (``threaded``: a
        records.BlockBuffers or None), the fluid's work array, and run_steps' arguments;
        ``full`` also what holds a sphere's index (the fixities with the walls'), made again
        after a sort or a restore (the walls' members already follow the spheres)."""
        s, c, cell, servo = scene.spheres, scene.contacts, scene.cell, scene.servo
        self.skin, self.reach = skin, reach
        if full:
            w = scene.walls
            if not w.on:
                self.fixity, self.walls, self.has_fixity = s.fixity, None, self.held
            else:
                fixed = wall_logic.held_components(s.fixity, w.member)
                w_params = np.array([w.gain, w.normal_stress, w.max_velocity, float(w.servo)])
                self.fixity, self.has_fixity = fixed, bool(np.any(fixed))
                self.walls = WallState(w.member, w.position, w.velocity, w.x_velocity,
                                       w.stress, w_params)
            # (the same divisions motion made: the same bits)
            self.step_per_mass = np.stack((self.dt / s.mass, self.dt / s.inertia), axis=1)
        self.threaded = threaded
        if counts_contacts(self.beta, self.dashpot):
            if self.counts is None or self.counts.shape[1] != s.count:
                self.counts = np.zeros((2, s.count), np.int64)
        else:
            self.counts = None
        if self.lubrication is not None:   # the work array follows the list
            self.lubrication = self.lubrication._replace(work=fluid_work)
        # run_steps' arguments after the step count: the arrays are the scene's own, which
        # only a rebuild, a sort or a restore replaces (each refreshes the plan)
        self.effects = self.effects_on(scene)
        self.numbers[:RUN_THREADS] = (
            self.dt, servo.gain, servo.max_strain_rate, servo.mode, self.alpha, self.beta,
            self.dashpot, self.has_fixity, planar, self.skin, self.reach, OVERLAP_LIMIT,
            self.effects)
        self.args = (
            self.numbers,
            SphereArrays(s.position, s.velocity, s.angular_velocity, s.rotation, s.radius,
                         s.mass, s.inertia, self.step_per_mass, s.surface_type, self.fixity,
                         s.force, s.moment),
            PairArrays(c.start, c.first, c.second, c.history, c.drift),
            CellArrays(cell.lengths, cell.strain_rate, scene.stress),
            self.laws, self.gravity, self.lubrication, self.walls, self.threaded, self.counts)
        self.synced = False

    def effects_on(self, scene):
        """The effects this run carries (effects.py), as the step loops read them."""
        rates = scene.cell.strain_rate
        on = ["contacts"]
        if self.beta > 0.0:
            on.append("dashpots")
        if self.alpha > 0.0:
            on.append("mass damping")
        if self.gravity is not None:
            on.append("gravity")
        if self.has_fixity:
            on.append("fixity")
        if self.targets:
            on.append("servo")
        if rates[0] != 0.0 or rates[1] != 0.0 or rates[2] != 0.0 or rates[3] != 0.0:
            on.append("strain")
        if self.walls is not None:
            on.append("walls")
        if self.lubrication is not None:
            on.append("lubrication")
        return effects.mask(on)


class Watch:
    """Signs of a run going wrong that no single step shows, looked at between chunks."""
    __slots__ = ("ke", "growing", "warned")
    GROWTH = 10.0      # kinetic energy growing this much per chunk ...
    CHUNKS = 3         # ... this many chunks in a row, beyond the elastic energy, is a blow-up
    SWINGS = 4         # servo rate slammed from +edmax to -edmax this often in a chunk: hunting

    @staticmethod
    def _elastic(scene):
        """Energy in the normal springs (an upper bound's worth: the softest spring)."""
        c = scene.contacts
        kn = scene.materials.normal_stiffness
        if not c.normal_force.size or kn.max() <= 0:
            return 0.0
        return 0.5 * float(np.sum(c.normal_force ** 2)) / float(kn[kn > 0].min())

    def __init__(self):
        self.ke = None
        self.growing = 0
        self.warned = False

    def look(self, scene, targets, stats, notes):
        """The chunk's ``stats`` from the step loop (its count of servo swings is cleared; a
        servo that hunts adds a Note to ``notes``); the data of a run blowing up
        (errors.REASONS' blowing_up), else None."""
        ke = stats.item(STAT_KINETIC)
        last, self.ke = self.ke, ke
        if last is not None and ke > self.GROWTH * last and ke > self._elastic(scene):
            self.growing += 1
            if self.growing >= self.CHUNKS:
                return {"chunks": self.CHUNKS, "fraction": scene.time_step_fraction}
        else:
            self.growing = 0
        swings = stats.item(STAT_SERVO_SWINGS)
        if swings:
            stats[STAT_SERVO_SWINGS] = 0
            if targets and not self.warned and swings >= self.SWINGS:
                self.warned = True
                servo = scene.servo
                notes.append(Note(
                    "servo_hunting", f"the servo is hunting: its strain rate jumped between its "
                    f"limits +-{servo.max_strain_rate:g} {int(swings)} times in the last chunk; "
                    f"reduce its gain (now {servo.gain:g})", swings=int(swings),
                    rate_limit=servo.max_strain_rate, gain=servo.gain))
        return None
