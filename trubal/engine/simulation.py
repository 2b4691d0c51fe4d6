"""The engine's face: a Simulation owns one Scene and offers the operations the commands need.

It knows nothing of command text.  Every method checks its physical arguments and raises
``EngineError`` (a reason code, its data and a plain statement: errors.py) before anything
reaches a kernel, so a refused call leaves the scene as it was.
"""
from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass

import numba
import numpy as np

from . import effects, laws, neighbors, ordering
from . import walls as wall_logic
from .cycle_prep import SceneSummary, scene_summary
from .fluid import FluidWork
from .plan import OVERLAP_LIMIT, RunPlan, Watch
from .recovery import Checkpoint, Recovery
from .laws.dashpots import EXPLICIT_DASHPOT_LIMITS, IMPLICIT as IMPLICIT_DASHPOT
from .laws.dashpots import NAMES as DASHPOT_NAMES, VARIANTS as DASHPOT_VARIANTS
from .laws.dashpots import counts_contacts, explicit_dashpot_load
from .errors import RANGE_QUANTITIES  # noqa: F401 (the engine's errors, for their callers)
from .errors import EngineError, InstabilityError, Note, OutOfRange  # noqa: F401
from .generate import place_spheres
from .measure import (LOADED_FRACTION, contact_statistics, coordination_measures,
                      inertial_number, solid_volume)
from .servo import check_targets, pack_targets
from .state import (N_TYPES, Cell, Scene)
from .stepper import (CELL_SHEAR_STEP, CELL_STRAIN_SINCE_BUILD, CELL_TIME,
                      RUN_THREADS, STAT_KINETIC, STAT_SERVO_SWINGS,
                      STAT_LUB_CAP, STAT_LUB_IMPLICIT, STAT_LUB_OUT, STAT_LUB_PAIRS,
                      STAT_NET_ITERATIONS, STAT_NET_UNCONVERGED,
                      STATUS_DONE, STATUS_FILMS, STATUS_NONFINITE, STATUS_OVERLAP,
                      STATUS_REBUILD, STATUS_UNCARRIED, STAT_LOOP, STAT_WORST_OVERLAP,
                      LOOP_BLOCKS, run_steps)

DEFAULT_SEED = 10001
# From this many spheres on, the contact pass runs a share of the pair chunks and a block of
# spheres per thread (contact.contact_pass_blocks), and motion over fixed chunks: the same bits as the serial
# passes for any number of threads (tests/test_threads.py).  Two threads pay from about 1,000
# spheres (6.0 M particle-steps/s against 4.6 M on one); smaller scenes, the thesis's 300
# among them, stay serial (a lubricated one then runs its fluid pass beside the contact pass).
THREADED_FROM = 1000
# From this many spheres on, the spheres are stored in space order, sorted again every
# SORT_EVERY cycles of the run's own count (sort_spheres): neighbours then lie near each other
# in memory, and a thread's block is a slab of the cell, with few pairs reaching out of it.
# The order does not depend on the thread count, so neither do the results.
SORT_FROM = THREADED_FROM
SORT_EVERY = 1000
# A checkpoint is copied at most this many steps apart; going back from an unstable chunk
# runs the steps since the checkpoint again (at most this many).
REPLAY_STEPS = 100

try:     # numba's own (C) summary of an argument's type, which its dispatcher keys on
    from numba._dispatcher import compute_fingerprint
except ImportError:      # pragma: no cover (a numba without it: the dispatcher serves)
    compute_fingerprint = None
_STEP_ENTRIES = {}       # the kinds of run_steps' arguments -> its compiled function for them


def _step_entry(args, called):
    """run_steps' compiled function for these arguments (after the step count), or run_steps
    itself while it has none yet (``called``: it has just been called with them; a miss then
    is kept, and the dispatcher serves from then on).  numba's dispatcher types all 28
    arguments at every call (1.5 us of a `c 1`); a plan's tuple holds the same objects until
    its next refresh, so they are typed here once, as the dispatcher would type them."""
    if compute_fingerprint is None:    # pragma: no cover
        return run_steps
    try:
        key = tuple(map(compute_fingerprint, args))
    except (TypeError, ValueError):    # pragma: no cover (an argument numba cannot key)
        return run_steps
    entry = _STEP_ENTRIES.get(key)
    if entry is None:
        sig = tuple(run_steps.typeof_pyval(a) for a in (0,) + args)
        found = run_steps.overloads.get(sig)
        if found is None:
            if called:
                _STEP_ENTRIES[key] = run_steps
            return run_steps
        entry = _STEP_ENTRIES[key] = found.entry_point
    return entry


def _thread_count():
    """How many threads the parallel passes split their work for (numba's setting; the
    split never changes the results)."""
    return numba.get_num_threads()


# numba threading layers that give every part of a parallel loop a thread of its own at once
# (TBB may queue two parts on one thread, which barriers between the parts would never let
# finish)
_CONCURRENT_LAYERS = ("omp", "workqueue")


def _threads_now():
    """The threads numba starts now, each running its part of a parallel loop at the same
    time as the others (0 when not known): the step loop runs its blocks as one parallel loop
    with barriers only with a thread for each (a test may ask _thread_count for more blocks
    than that)."""
    try:
        layer = numba.threading_layer()
    except ValueError:       # no parallel loop has run yet: the next chunk will know
        return 0
    if layer not in _CONCURRENT_LAYERS:
        return 0
    threads = numba.get_num_threads()
    if layer == "omp":
        # OpenMP may start fewer threads than asked for when told to adapt (OMP_DYNAMIC) or
        # capped (OMP_THREAD_LIMIT): then not every part would have a thread of its own
        if os.environ.get("OMP_DYNAMIC", "").strip().lower() in ("true", "1", "yes"):
            return 0
        limit = os.environ.get("OMP_THREAD_LIMIT", "").strip()
        if limit and (not limit.isdigit() or int(limit) < threads):
            return 0
    return threads
MAX_REYNOLDS_GRID = 400   # nodes per side: a finer grid only costs memory and time
# Verlet skin, of the smallest radius.  A pure cost setting (every pair in range is listed
# whatever it is; results are bit-identical): 0.1 lists 3.4 pairs per sphere in the dense
# scenes against 3.9 at 0.25, 8% faster at N = 3000, and the more frequent rebuilds of a fast
# compaction cost as much as they save (docs/performance.md)
SKIN = 0.1


# Cell widths: the volume (a product of three) and every width stay finite, normal numbers.
WIDTH_RANGE = (1e-100, 1e100)
# The largest cell width over the smallest radius: a centre is stored to about 1e-16 of the
# cell width, so at this ratio a contact's overlap is still known to about 1e-7 of a radius.
CELL_TO_RADIUS_MAX = 1e9
# Masses and moments of inertia are kept this far inside the double-precision range, so that
# the time step and dt / m, dt / I are finite, normal numbers.
MASS_RANGE = (1e-300, 1e300)
# Memory a sphere costs with its share of the pair list and the run's buffers (an estimate
# with room to spare, for the refusal of a GENerate that could never fit).
BYTES_PER_SPHERE = 2048
# Candidates drawn at once by GENerate (only a generation of millions reaches it).
MAX_CANDIDATE_BATCH = 1 << 24
_MASS_PER_R3 = 4.0 / 3.0 * math.pi       # mass = this x density x r^3
_INERTIA_PER_R5 = 0.4 * _MASS_PER_R3     # inertia = this x density x r^5


def _log_range(coefficient, power, lo=MASS_RANGE[0], hi=MASS_RANGE[1]):
    """log10 of the (low, high) x for which lo <= coefficient x^power <= hi."""
    c = math.log10(coefficient)
    return (math.log10(lo) - c) / power, (math.log10(hi) - c) / power


def _pow10(x):
    return 10.0 ** min(max(x, -307.0), 308.0)


def radius_range(density):
    """The radii for which spheres of ``density`` have a mass and an inertia in MASS_RANGE."""
    a = _log_range(_MASS_PER_R3 * density, 3)
    b = _log_range(_INERTIA_PER_R5 * density, 5)
    return _pow10(max(a[0], b[0])), _pow10(min(a[1], b[1]))


def density_range(radius):
    """The densities for which spheres of ``radius`` have a mass and an inertia in MASS_RANGE."""
    lr = math.log10(radius)
    lo = max(math.log10(MASS_RANGE[0] / _MASS_PER_R3) - 3 * lr,
             math.log10(MASS_RANGE[0] / _INERTIA_PER_R5) - 5 * lr)
    hi = min(math.log10(MASS_RANGE[1] / _MASS_PER_R3) - 3 * lr,
             math.log10(MASS_RANGE[1] / _INERTIA_PER_R5) - 5 * lr)
    return _pow10(lo), _pow10(hi)


def _mass_in_range(radius, density):
    lr, ld = math.log10(radius), math.log10(density)
    lo, hi = math.log10(MASS_RANGE[0]), math.log10(MASS_RANGE[1])
    m = math.log10(_MASS_PER_R3) + ld + 3 * lr
    i = math.log10(_INERTIA_PER_R5) + ld + 5 * lr
    return lo <= m <= hi and lo <= i <= hi


def memory_bytes():
    """Physical memory of this machine (1 TiB assumed when it cannot be told)."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):    # pragma: no cover (not POSIX)
        return 1 << 40


@dataclass(slots=True)
class CycleReport:
    steps: int
    interrupted: bool = False
    hertz: bool = False      # Hertz contacts acted (the caller may compare stiffnesses)


def _named(quantity):
    """A quantity's code (errors.REASONS) as the engine's plain text names it."""
    return quantity.replace("_", " ")


def _not_negative(quantity, value, what):
    """Refuse a value that is not a finite number of at least zero; ``what`` names it."""
    if not (math.isfinite(value) and value >= 0.0):
        raise EngineError("negative", f"{what} must be finite and not negative (got "
                          f"{value:g})", quantity=quantity, value=value)


def _finite_positive(quantity, value, **where):
    if not (math.isfinite(value) and value > 0.0):
        raise EngineError("not_positive", f"the {_named(quantity)} must be a finite number "
                          f"greater than zero (got {value:g})", quantity=quantity, value=value,
                          **where)


def _type(quantity, value):
    if int(value) != value or not 1 <= value <= N_TYPES:
        raise EngineError("not_in_range", f"the {_named(quantity)} must be a whole number from "
                          f"1 to {N_TYPES} (got {value:g})", quantity=quantity, value=value,
                          low=1, high=N_TYPES)
    return int(value)


@dataclass(slots=True)
class _Kept:
    """Simulation.copy_state's copy."""
    scene: object
    rng: dict
    layout: object
    box_note: str
    notes: list
    fluid: object
    lubricated_pairs: int


class Simulation:
    def __init__(self, lengths, max_spheres: int, box_request: int = 0, seed: int = DEFAULT_SEED):
        lengths = [float(v) for v in lengths]
        for axis, v in enumerate(lengths):
            _finite_positive("cell_width", v, axis=axis)
            if not WIDTH_RANGE[0] <= v <= WIDTH_RANGE[1]:
                raise OutOfRange("cell_width", v, *WIDTH_RANGE, axis=axis)
        if int(max_spheres) != max_spheres or max_spheres < 1:
            raise EngineError("not_whole", f"the sphere limit must be a whole number of at "
                              f"least 1 (got {max_spheres:g})", quantity="sphere_limit",
                              value=max_spheres, low=1)
        if int(box_request) != box_request or box_request < 0:
            raise OutOfRange("box_request", box_request, 0)
        self._attach(Scene(cell=Cell(np.array(lengths)), max_spheres=int(max_spheres),
                           box_request=int(box_request)),
                     np.random.Generator(np.random.PCG64(seed)))

    def _attach(self, scene, rng, planar=False, window=None):
        """Every attribute a Simulation has, for a new scene (__init__) or a loaded one
        (from_snapshot): the scene and its random stream, the settings that live beside it,
        and what the runs keep between Cycles (made again when missing)."""
        self.scene = scene
        self.rng = rng
        self.planar = planar
        self.window = window     # Window x1 x2 y1 y2 z1 z2 (PRint only)
        self.box_note = ""
        self.notes = []          # warnings of the last cycle, for the caller to show
        self.lubricated_pairs = 0   # pairs with a fluid force in the last step
        self._layout = None      # the neighbour search's boxes
        self._plan = self._recovery = None     # what the next Cycle may continue (cycle)
        self._threaded = None    # the threads' blocks and buffers (_threaded_buffers)
        self._cp_floats = None   # the checkpoint's buffer (_checkpoint)
        self._targets_packed = None     # the servo's targets, packed (_check_cycle)
        self.fluid = FluidWork()   # the pore fluid's work array (fluid.py)

    # ----- materials and settings -------------------------------------------------------
    def set_radius(self, radius, size_type):
        _finite_positive("radius", radius)
        t = _type("size_type", size_type)
        self._check_scale(radius, t)
        self.scene.materials.radius[t] = radius

    def set_density(self, density, size_type):
        _finite_positive("density", density)
        t = _type("size_type", size_type)
        s = self.scene.spheres
        radii = set(s.radius[s.size_type == t].tolist()) if s.count else set()
        table = self.scene.materials.radius[t]
        if table > 0.0:
            radii.add(float(table))
        for r in sorted(radii):
            if not _mass_in_range(r, density):
                raise OutOfRange("density", density, *density_range(r), radius=r,
                                 size_type=t)
        self.scene.materials.density[t] = density
        self._refresh_masses()

    def _check_scale(self, radius, size_type):
        """Refuse a radius the cell or the number format cannot resolve (OutOfRange)."""
        lengths = self.scene.cell.lengths[:2] if self.planar else self.scene.cell.lengths
        width = float(lengths.max())
        if width / radius > CELL_TO_RADIUS_MAX:
            raise OutOfRange("cell_to_radius", width / radius, None, CELL_TO_RADIUS_MAX,
                             width=width, radius=radius, size_type=size_type, grown=False)
        density = self.scene.materials.density[size_type]
        if density > 0.0 and not _mass_in_range(radius, density):
            raise OutOfRange("radius", radius, *radius_range(density), density=float(density),
                             size_type=size_type)

    def _pair_table(self, table, value, a, b):
        a = _type("surface_type", a)
        b = _type("second_surface_type", b)
        table[a, b] = value
        table[b, a] = value

    def set_normal_stiffness(self, k, a, b):
        _finite_positive("normal_stiffness", k)
        self._pair_table(self.scene.materials.normal_stiffness, k, a, b)

    def set_shear_stiffness(self, k, a, b):
        _finite_positive("shear_stiffness", k)
        self._pair_table(self.scene.materials.shear_stiffness, k, a, b)

    def set_friction(self, mu, a, b):
        _not_negative("friction", mu, "friction coefficient")
        self._pair_table(self.scene.materials.friction, mu, a, b)

    def set_pair_parameter(self, name, value, a, b):
        """One value of a contact law's table per pair of surface types (laws.TABLES)."""
        if name not in laws.TABLE_INDEX:
            raise EngineError("unknown_name", f"no contact law has a table named {name!r}",
                              quantity="pair_table", value=name, known=sorted(laws.TABLE_INDEX))
        _not_negative(name, value, f"the {_named(name)}")
        self._pair_table(self.scene.materials.tables[name], float(value), a, b)
        self._plan = None

    def set_damping(self, fraction, frequency, mass_off, stiffness_off, dashpot=None):
        """Rayleigh damping; ``dashpot``: how the contact dashpots are written (a name of
        dashpots.VARIANTS), None to keep the current one."""
        _not_negative("damping_fraction", fraction, "damping fraction")
        _not_negative("damping_frequency", frequency, "damping frequency")
        for name, v in (("mass_damping_off", mass_off), ("stiffness_damping_off",
                                                          stiffness_off)):
            if v not in (0, 1):
                raise EngineError("not_in_range", f"the {_named(name)} switch must be 0 (on) "
                                  f"or 1 (off) (got {v:g})", quantity=name, value=v, low=0,
                                  high=1)
        if dashpot is not None and dashpot not in DASHPOT_VARIANTS:
            raise EngineError("unknown_name", f"no dashpot variant {dashpot!r} (one of "
                              f"{', '.join(DASHPOT_VARIANTS)})", quantity="dashpot",
                              value=dashpot, known=tuple(DASHPOT_VARIANTS))
        d = self.scene.damping
        if dashpot is not None:
            d.dashpot = DASHPOT_VARIANTS[dashpot]
        d.critical_fraction, d.frequency = float(fraction), float(frequency)
        d.mass_off, d.stiffness_off = int(mass_off), int(stiffness_off)

    def set_time_step_fraction(self, f):
        if not (math.isfinite(f) and 0.0 < f <= 1.0):
            raise EngineError("not_in_range", f"the time-step fraction must lie in (0, 1] "
                              f"(got {f:g})", quantity="time_step_fraction", value=f, low=0.0,
                              high=1.0)
        self.scene.time_step_fraction = float(f)

    def set_strain_rate(self, ed11, ed22, ed33, ed12, ed23=0.0, ed31=0.0):
        rates = np.array([ed11, ed22, ed33, ed12], dtype=float)
        if not np.all(np.isfinite(rates)) or not (math.isfinite(ed23) and math.isfinite(ed31)):
            raise EngineError("not_finite", "strain rates must be finite numbers",
                              quantity="strain_rate")
        self.scene.cell.strain_rate[:] = rates
        return ed23 != 0.0 or ed31 != 0.0   # caller may warn: TRUBAL ignores them

    def set_servo_gain(self, gain, max_rate):
        if not math.isfinite(gain):
            raise EngineError("not_finite", f"the servo gain must be a finite number (got "
                              f"{gain:g})", quantity="servo_gain", value=gain)
        _not_negative("rate_limit", max_rate, "the servo's strain-rate limit")
        self.scene.servo.gain, self.scene.servo.max_strain_rate = float(gain), float(max_rate)

    def set_servo_mode(self, mode):
        if mode not in (0, 1):
            raise EngineError("not_in_range", f"servo mode must be 0 or 1 (got {mode:g})",
                              quantity="servo_mode", value=mode, low=0, high=1)
        self.scene.servo.mode = int(mode)

    def set_lubrication(self, viscosity, method="direct", grid=20, hmin=0.1, hmax=1.0, tol=None,
                        squeeze=None):
        """VIScosity: pore-fluid lubrication between pairs closer than hmax (0 = off).
        ``squeeze``: how films too stiff for the time step are integrated, "pair" (each on
        its own) or "network" (all at once); None keeps the present choice."""
        from ..lubrication.constants import METHOD_NAMES, SQUEEZE_NAMES
        if squeeze is not None and str(squeeze).lower() not in SQUEEZE_NAMES:
            raise EngineError("unknown_name", f"unknown implicit squeeze scheme {squeeze!r}: "
                              f"use one of {', '.join(SQUEEZE_NAMES)}",
                              quantity="squeeze_scheme", value=squeeze,
                              known=tuple(SQUEEZE_NAMES))
        _not_negative("viscosity", viscosity, "the viscosity")
        name = str(method).lower()
        if name not in METHOD_NAMES:
            raise EngineError("unknown_name", f"unknown lubrication method {method!r}: use "
                              f"one of {', '.join(METHOD_NAMES)}",
                              quantity="lubrication_method", value=method,
                              known=tuple(METHOD_NAMES))
        if int(grid) != grid or not 2 <= grid <= MAX_REYNOLDS_GRID:
            raise EngineError("not_in_range", f"the grid must be a whole number from 2 to "
                              f"{MAX_REYNOLDS_GRID} (got {grid:g}); 20 is the thesis's, 80 is "
                              f"already within 0.01% of the exact squeeze force",
                              quantity="reynolds_grid", value=grid, low=2,
                              high=MAX_REYNOLDS_GRID)
        for k, v in (("hmin", hmin), ("hmax", hmax)):
            if not math.isfinite(v):
                raise EngineError("not_finite", f"{k} must be a finite number (got {v:g})",
                                  quantity=k, value=v)
        if not 0.0 < hmin < hmax:
            raise EngineError("film_limits", f"the film limits must satisfy 0 < hmin < hmax "
                              f"(got hmin {hmin:g}, hmax {hmax:g})", hmin=hmin, hmax=hmax)
        if tol is not None and not (math.isfinite(tol) and 0.0 < tol < 1.0):
            raise EngineError("not_in_range", f"the solver tolerance must lie between 0 and "
                              f"1 (got {tol:g})", quantity="tolerance", value=tol, low=0.0,
                              high=1.0)
        if name == "database" and viscosity > 0.0:
            from ..lubrication.database import DatabaseSpec
            table_hmin = DatabaseSpec().hmin
            if abs(hmin - table_hmin) > 1e-12:
                raise EngineError("database_hmin", f"the database of lubrication forces was "
                                  f"computed with hmin {table_hmin:g}, so hmin {hmin:g} cannot "
                                  f"be used with it (the direct and closed methods take any)",
                                  hmin=hmin, table_hmin=table_hmin)
        lub = self.scene.lubrication
        before = self._reach() if self.scene.spheres.count else None
        lub.viscosity, lub.method, lub.grid = float(viscosity), METHOD_NAMES[name], int(grid)
        lub.hmin, lub.hmax = float(hmin), float(hmax)
        if tol is not None:
            lub.tol = float(tol)
        if squeeze is not None:
            lub.squeeze = SQUEEZE_NAMES[str(squeeze).lower()]
        # the list range depends on hmax: build it again before the next step if it changed
        # (not otherwise, so that VIScosity 0 leaves a dry run exactly as it was)
        if before is not None and self._reach() != before:
            self.scene.contacts.valid = False

    def _lubrication_arrays(self):
        """(params, work) for the step loop (fluid.FluidWork.arrays)."""
        return self.fluid.arrays(self.scene.lubrication, self.scene.contacts.first.shape[0])

    def lubrication_measure(self):
        """Size of the fluid forces of the last step against the contact forces: a dict with
        the mean and largest fluid force (pairs with a fluid force), the mean and largest
        contact normal force, their ratios, and the fluid's share of the deviator stress.
        None when lubrication is off or no step has run with it."""
        sc = self.scene
        return self.fluid.measure(sc.lubrication, sc.contacts, sc.cell.volume, sc.stress)

    def _refresh_masses(self):
        s = self.scene.spheres
        if s.count:
            rho = self.scene.materials.density[s.size_type]
            s.mass = 4.0 / 3.0 * np.pi * rho * s.radius ** 3
            s.inertia = 0.4 * s.mass * s.radius ** 2

    # ----- spheres ------------------------------------------------------------------------
    def _check_room(self, n):
        have = self.scene.spheres.count
        if have + n > self.scene.max_spheres:
            raise EngineError("sphere_limit_reached", f"{n} more spheres would exceed the "
                              f"limit of {self.scene.max_spheres} ({have} exist)", more=n,
                              limit=self.scene.max_spheres, existing=have)

    def _new_sphere_props(self, size_type, surface_type):
        t = _type("size_type", size_type)
        _type("surface_type", surface_type)
        r = self.scene.materials.radius[t]
        if r <= 0.0:
            raise EngineError("no_radius", f"no radius is defined for size type {t}",
                              size_type=t)
        self._check_scale(float(r), t)
        rho = self.scene.materials.density[t]
        return t, r, 4.0 / 3.0 * np.pi * rho * r ** 3

    def generate(self, n, size_type, surface_type, max_tries=None):
        """Place n spheres at random without overlap; returns (placed, tries)."""
        if int(n) != n or n < 0:
            raise EngineError("not_whole", f"the number of spheres must be a whole number >= 0 "
                              f"(got {n:g})", quantity="spheres", value=n, low=0)
        n = int(n)
        self._check_room(n)
        t, r, m = self._new_sphere_props(size_type, surface_type)
        cell = self.scene.cell
        # in 2-D mode every centre lies on the mid-plane: z is no width a sphere must fit in
        widths = cell.lengths[:2] if self.planar else cell.lengths
        if 2 * r >= widths.min():
            raise EngineError("too_wide", f"spheres of radius {r:g} do not fit in a cell of "
                              f"width {widths.min():g}", radius=float(r),
                              width=float(widths.min()))
        memory = memory_bytes()
        if (self.scene.spheres.count + n) * BYTES_PER_SPHERE > memory:
            raise OutOfRange("spheres", self.scene.spheres.count + n, None,
                             memory // BYTES_PER_SPHERE, bytes=memory,
                             per_sphere=BYTES_PER_SPHERE, existing=self.scene.spheres.count)
        max_tries = max_tries or (200 * n + 10000)
        s = self.scene.spheres
        planar_z = 0.5 * cell.lengths[2] if self.planar else -1.0
        try:
            placed_all, tries = self._place(n, r, planar_z, s.position, s.radius, max_tries)
        except MemoryError:
            raise EngineError("no_memory", f"there is not enough free memory to place {n} "
                              f"more spheres; generate fewer at a time", more=n) from None
        pts = np.concatenate(placed_all) if placed_all else np.zeros((0, 3))
        s.append(pts, r, m, t, int(surface_type))
        self.scene.contacts.valid = False
        return pts.shape[0], tries

    def _place(self, n, r, planar_z, existing_pos, existing_rad, max_tries):
        """GENerate's candidates, batch by batch: (arrays of centres placed, tries)."""
        cell = self.scene.cell
        placed_all = []
        placed = tries = 0
        while placed < n and tries < max_tries:
            batch = min(max(4 * (n - placed), 64), max_tries - tries, MAX_CANDIDATE_BATCH)
            cand = self.rng.random((batch, 3))
            new, used = place_spheres(existing_pos, existing_rad, cell.lengths,
                                      cell.shear_step, cand, r, n - placed, planar_z)
            tries += used
            if new.shape[0]:
                placed_all.append(new)
                placed += new.shape[0]
                existing_pos = np.concatenate([existing_pos, new])
                existing_rad = np.concatenate([existing_rad, np.full(new.shape[0], r)])
            if used < batch:
                break
        return placed_all, tries

    def discard_random(self, n):
        if int(n) != n or n < 0:
            raise EngineError("not_whole", f"the count of random numbers to discard must be "
                              f"a whole number >= 0 (got {n:g})", quantity="draws", value=n,
                              low=0)
        # TRUBAL draws one number at a time; we discard n uniform draws (each takes one step
        # of the generator, so advancing it leaves the state drawing them would)
        self.rng.bit_generator.advance(int(n))

    def create(self, x, y, z, size_type, surface_type):
        """Place one sphere; returns the numbers (0-based) of spheres it overlaps (allowed,
        but odd)."""
        for k, (name, v) in enumerate((("x", x), ("y", y), ("z", z))):
            if not math.isfinite(v):
                raise EngineError("not_finite", f"{name} must be a finite number",
                                  quantity="coordinate", value=v, axis=k)
        L = self.scene.cell.lengths
        for k, (name, v) in enumerate((("x", x), ("y", y), ("z", z))):
            if not 0.0 <= v < L[k]:
                raise EngineError("outside_cell", f"{name} = {v:g} lies outside the cell "
                                  f"[0, {L[k]:g})", axis=k, value=v, width=float(L[k]))
        self._check_room(1)
        t, r, m = self._new_sphere_props(size_type, surface_type)
        s = self.scene.spheres
        p = np.array([[x, y, z]], dtype=float)
        if self.planar:
            p[0, 2] = 0.5 * L[2]
        overlaps = []
        if s.count:
            d = s.position - p
            d -= L * np.round(d / L)
            dist = np.sqrt((d ** 2).sum(axis=1))
            overlaps = sorted(int(k) for k in s.numbers()[np.nonzero(dist < s.radius + r)[0]])
        s.append(p, r, m, t, int(surface_type))
        self.scene.contacts.valid = False
        return overlaps

    # ----- the command set of issue 4: fixity, gravity, 2-D, Hertz, walls, the axes ------
    def set_gravity(self, gx, gy, gz):
        g = np.array([gx, gy, gz], dtype=float)
        if not np.all(np.isfinite(g)):
            raise EngineError("not_finite", "gravity components must be finite numbers",
                              quantity="gravity")
        if self.planar and g[2] != 0.0:
            raise EngineError("planar_gravity", "in planar mode the spheres cannot move in z: "
                              "the gravity's z component must be 0", gravity=tuple(g.tolist()))
        self.scene.gravity = g

    def set_fixity(self, flags, index=None):
        """Fix: hold (1) or free (0) the x y z velocities and x y z angular velocities of
        sphere number ``index`` (0-based, as made) or of every sphere (None).  Velocities are not changed."""
        flags = [int(f) for f in flags]
        if len(flags) != 6 or any(f not in (0, 1) for f in flags):
            raise EngineError("fixity_flags", "the six fixity flags must each be 0 (free) or "
                              "1 (held)", flags=tuple(flags))
        s = self.scene.spheres
        if s.count == 0:
            raise EngineError("no_spheres", "there are no spheres to fix", purpose="fix")
        if index is None:
            s.fixity[:, :] = np.array(flags, np.uint8)
        else:
            at = s.storage_index(index)
            if at < 0:
                raise EngineError("no_sphere", f"there is no sphere {index + 1}: spheres are "
                                  f"numbered 1 to {s.count}", number=index + 1, count=s.count)
            s.fixity[at, :] = np.array(flags, np.uint8)

    def zero_velocities(self):
        self.scene.spheres.velocity[:, :] = 0.0

    def reset_rotations(self):
        self.scene.spheres.rotation[:, :] = 0.0

    def set_planar(self):
        """2-D: motion in the x-y plane; spheres are generated on the mid-plane z = Lz/2.
        Spheres that already exist must all share one z (else they could never interact as
        in 2-D); they are moved to the mid-plane."""
        s = self.scene.spheres
        if s.count and np.ptp(s.position[:, 2]) > 1e-12 * self.scene.cell.lengths[2]:
            raise EngineError("planar_spread", "spheres at different z already exist; planar "
                              "mode must come before any sphere is made (it puts every sphere "
                              "on the mid-plane)")
        if self.scene.gravity[2] != 0.0:
            raise EngineError("planar_tilted", "gravity has a z component, which planar mode "
                              "cannot have", gravity=tuple(self.scene.gravity.tolist()))
        self.planar = True
        if s.count:
            s.position[:, 2] = 0.5 * self.scene.cell.lengths[2]
            s.velocity[:, 2] = 0.0
            s.angular_velocity[:, :2] = 0.0
        self.scene.contacts.valid = False
        self._layout = None

    def set_hertz(self, gmod, poiss, size_type):
        _finite_positive("shear_modulus", gmod)
        if not (math.isfinite(poiss) and -1.0 < poiss < 0.5):
            raise EngineError("not_in_range", f"Poisson's ratio must lie in (-1, 0.5) (got "
                              f"{poiss:g})", quantity="poisson_ratio", value=poiss, low=-1.0,
                              high=0.5)
        t = _type("size_type", size_type)
        self.scene.materials.hertz_shear_modulus[t] = gmod
        self.scene.materials.hertz_poisson[t] = poiss

    def hertz_check(self, factor=2.0):
        """Compare the linear stiffnesses (which set the time step) with the Hertz tangent
        stiffnesses at the mean normal force of the contacts.  Returns (kn_hertz, ks_hertz,
        kn_linear, ks_linear, mean force) or None when no contact carries force."""
        from .laws.hertz import hertz_tangent_stiffness
        sc = self.scene
        s, c, mat = sc.spheres, sc.contacts, sc.materials
        if not mat.hertz_on or not c.readable:
            return None
        loaded = c.normal_force > 0.0
        if not loaded.any():
            return None
        i, j = c.first[loaded], c.second[loaded]
        t = s.size_type[i].copy()
        t[mat.hertz_shear_modulus[t] <= 0.0] = s.size_type[j][mat.hertz_shear_modulus[t] <= 0.0]
        ok = mat.hertz_shear_modulus[t] > 0.0
        if not ok.any():
            return None
        rstar = s.radius[i] * s.radius[j] / (s.radius[i] + s.radius[j])
        kn_h, ks_h = hertz_tangent_stiffness(mat.hertz_shear_modulus[t][ok],
                                             mat.hertz_poisson[t][ok], rstar[ok],
                                             c.normal_force[loaded][ok])
        types = np.unique(s.surface_type)
        kn_l = max(mat.normal_stiffness[a, b] for a in types for b in types)
        ks_l = max(mat.shear_stiffness[a, b] for a in types for b in types)
        return (float(np.max(kn_h)), float(np.max(ks_h)), float(kn_l), float(ks_l),
                float(c.normal_force[loaded].mean()))

    # walls (WALL Pos / Gain / Nstress / Vel / Xvel)
    def _wall_members(self):
        w = self.scene.walls
        n = self.scene.spheres.count
        if w.member.shape[0] < n:     # spheres made after the walls are free
            w.member = np.concatenate([w.member, np.zeros(n - w.member.shape[0], np.int8)])

    def set_wall_positions(self, ybot, ytop):
        s = self.scene.spheres
        ly = self.scene.cell.lengths[1]
        if not (math.isfinite(ybot) and math.isfinite(ytop) and 0.0 <= ybot < ytop <= ly):
            raise EngineError("wall_positions", f"the wall positions must satisfy 0 <= bottom "
                              f"< top <= {ly:g} (got {ybot:g}, {ytop:g})", bottom=ybot, top=ytop,
                              height=float(ly))
        if s.count == 0:
            raise EngineError("nothing_to_capture", "there are no spheres for the walls to "
                              "capture: the walls are made of the spheres the planes cut, so "
                              "make a compacted sample first")
        member = wall_logic.capture(s.position, s.radius, ybot, ytop)
        nb, nt = int((member == 1).sum()), int((member == 2).sum())
        if nb == 0 or nt == 0:
            y = ybot if nb == 0 else ytop
            raise EngineError("empty_wall", f"the plane y = {y:g} cuts no sphere, so that wall "
                              f"would be empty; choose a plane through the sample", y=y)
        w = self.scene.walls
        w.on = True
        w.member = member
        w.position[:] = (ybot, ytop)
        w.velocity[:] = 0.0
        self.scene.contacts.valid = False
        return nb, nt, int((member == -1).sum())

    def _walls_needed(self):
        if not self.scene.walls.on:
            raise EngineError("no_walls", "no walls exist yet")
        return self.scene.walls

    def set_wall_gain(self, g):
        _not_negative("wall_gain", g, "the wall gain")
        self.scene.walls.gain = float(g)

    def set_wall_stress(self, sig):
        if not math.isfinite(sig):
            raise EngineError("not_finite", "the wall normal stress must be a finite number",
                              quantity="wall_stress", value=sig)
        self.scene.walls.normal_stress = float(sig)
        self.scene.walls.servo = True

    def set_wall_max_velocity(self, v):
        _not_negative("wall_velocity_limit", v, "the wall velocity limit")
        self.scene.walls.max_velocity = float(v)

    def set_wall_x_velocity(self, vbot, vtop):
        if not (math.isfinite(vbot) and math.isfinite(vtop)):
            raise EngineError("not_finite", "the wall x velocities must be finite numbers",
                              quantity="wall_x_velocity")
        self.scene.walls.x_velocity[:] = (vbot, vtop)

    # the axes, and the whole state: what a protocol that measures and then puts everything
    # back uses (PRObe, trubal/probe.py)
    def _permute(self, perm):
        """Relabel the axes of the scene: new axis k is old axis perm[k]."""
        sc = self.scene
        s = sc.spheres
        p = list(perm)
        for f in ("position", "velocity", "angular_velocity", "rotation", "force", "moment"):
            setattr(s, f, np.ascontiguousarray(getattr(s, f)[:, p]))
        s.fixity = np.ascontiguousarray(s.fixity[:, p + [3 + k for k in p]])
        for f in laws.VECTOR_FIELDS:
            v = getattr(sc.contacts, f.name)
            v[...] = v[:, p]
        sc.contacts.drift = np.ascontiguousarray(sc.contacts.drift[:, p])
        sc.cell.lengths = sc.cell.lengths[p].copy()
        sc.cell.reference_lengths = sc.cell.reference_lengths[p].copy()
        sc.gravity = sc.gravity[p].copy()
        sc.stress = np.ascontiguousarray(sc.stress[np.ix_(p, p)])
        self._layout = None
        sc.contacts.valid = False

    def permute_axes(self, perm):
        """Relabel the axes of the scene: new axis k is old axis perm[k] (a permutation of 0,
        1, 2).  Refused while the cell has a shear step (the step belongs to x across y) and
        in planar mode (its plane is x-y)."""
        perm = tuple(int(k) for k in perm)
        if sorted(perm) != [0, 1, 2]:
            raise ValueError(f"not a permutation of the axes 0, 1, 2: {perm}")
        if self.scene.cell.shear_step != 0.0:
            raise EngineError("axes_sheared", "the axes cannot be relabelled while the cell has "
                              "a shear step (it belongs to x across y)", perm=perm)
        if self.planar:
            raise EngineError("axes_planar", "the axes cannot be relabelled in planar mode (its "
                              "plane is x-y)", perm=perm)
        self._permute(perm)

    def copy_state(self):
        """A copy of everything a run changes, for restore_state to put back exactly: the scene,
        and what lives beside it (the random numbers, the box layout and its note, the notes,
        the direct method's pressure fields, which warm-start the next solves)."""
        return _Kept(copy.deepcopy(self.scene), self.rng.bit_generator.state, self._layout,
                     self.box_note, list(self.notes), self.fluid.copy(), self.lubricated_pairs)

    def restore_state(self, kept):
        """Put back what copy_state copied (once: the copy becomes the state).  The next Cycle
        starts afresh, with nothing of the runs since to continue."""
        if kept.scene is None:
            raise ValueError("this copy of the state has been put back already")
        self.scene, kept.scene = kept.scene, None
        self.rng.bit_generator.state = kept.rng
        self._layout, self.box_note, self.notes = kept.layout, kept.box_note, kept.notes
        self.fluid = kept.fluid
        self.lubricated_pairs = kept.lubricated_pairs
        self._plan = self._recovery = None

    # ----- time step ----------------------------------------------------------------------
    def critical_time_step(self):
        """2 sqrt(m_min / (kn + ks)_max): one sphere on one set of normal and shear springs,
        smallest mass, stiffest pair of surface types present (TRUBAL's rule, with the two
        springs acting together; see docs/physics.md)."""
        return self._summary().critical_time_step

    def time_step(self):
        return self.scene.time_step_fraction * self.critical_time_step()

    # ----- neighbour list -----------------------------------------------------------------
    def _reach(self):
        s = self.scene.spheres
        return self._reach_of(float(s.radius.min()), float(s.radius.max()))

    def _reach_of(self, rmin, rmax, width=math.inf):
        """(skin, list margin, pair reach) for spheres of radii rmin to rmax in a cell whose
        smallest width is ``width``.  The skin is SKIN times the smallest radius, less in a
        cell too small for that: the list's reach must stay below half the width (one nearest
        image per pair), so there the skin takes 40% of the room left above the physical range
        (2 rmax, plus hmax with the pore fluid), and the list is rebuilt more often."""
        lub = self.scene.lubrication
        hmax = lub.hmax if lub.on else 0.0    # every pair with a gap up to hmax is listed
        skin = SKIN * rmin
        room = 0.5 * width - (2.0 * rmax + hmax)
        if 2.0 * (2.0 * rmax + hmax + skin) >= width and room > 0.0:
            skin = 0.4 * room
        margin = skin + hmax
        return skin, margin, 2.0 * rmax + margin

    def _list_reach(self, rmax):
        """(skin, pair reach) of the current neighbour list."""
        lub = self.scene.lubrication
        skin = self.scene.contacts.skin
        return skin, 2.0 * rmax + skin + (lub.hmax if lub.on else 0.0)

    def sort_spheres(self):
        """Store the spheres in space order: by bins of one largest diameter, slab by slab in
        z, row by row in y, along x.  Every per-sphere array is permuted in place (so what
        holds one stays valid), the pair list is carried over to the new numbering (the same
        pairs, so no rebuild: a pair whose spheres swap order gets the opposite shear force,
        the force on its new second sphere), and the spheres keep their numbers in ``ident``.
        Deterministic: the order follows from the positions alone."""
        sc = self.scene
        sc.sorted_at = sc.cycle
        if sc.spheres.count < 2:
            return
        sc.spheres.numbers()      # (a scene whose arrays were set without numbers gets them)
        order = ordering.space_order(sc)
        if order is None:
            return
        ordering.reorder(sc, order)
        self._threaded = None
        # the direct method's stored fields belong to the old pairs: the next solves start cold
        self.fluid = FluidWork()

    def _sort_due(self):
        """Whether the spheres are to be sorted before the next step (SORT_FROM, SORT_EVERY):
        on each multiple of SORT_EVERY cycles, and at once in a scene never sorted (a fresh
        generation, an older snapshot), so that it does not run its first few hundred cycles
        in generation order (its threads' blocks would then not be slabs)."""
        sc = self.scene
        return (sc.spheres.count >= SORT_FROM and sc.sorted_at != sc.cycle
                and (sc.cycle % SORT_EVERY == 0 or sc.sorted_at < 0))

    def rebuild_contacts(self):
        s = self.scene.spheres
        cell = self.scene.cell
        c = self.scene.contacts
        # in 2-D mode every z is the same, so the z width needs no room for images
        widths = cell.lengths[:2] if self.planar else cell.lengths
        rmin, rmax = float(s.radius.min()), float(s.radius.max())
        if not float(widths.max()) / rmin <= CELL_TO_RADIUS_MAX:    # (grown under strain)
            raise OutOfRange("cell_to_radius", float(widths.max()) / rmin, None,
                             CELL_TO_RADIUS_MAX, width=float(widths.max()), radius=rmin,
                             size_type=None, grown=True)
        skin, margin, reach = self._reach_of(rmin, rmax, float(widths.min()))
        if widths.min() <= 2.0 * reach or skin < 1e-3 * rmin:
            lub = self.scene.lubrication
            what = (f"2 x largest radius + hmax = {2.0 * rmax + lub.hmax:.4g}" if lub.on
                    else f"2 x largest radius = {2.0 * rmax:.4g}")
            raise EngineError("cell_too_small", f"the cell (smallest width "
                              f"{widths.min():.4g}) has shrunk to twice the interaction range "
                              f"({what}) or below: the periodic images of a sphere would touch "
                              f"it. Use a larger cell (more spheres)"
                              + (" or a smaller hmax" if lub.on else ""),
                              width=float(widths.min()), reach=2.0 * rmax + (
                                  lub.hmax if lub.on else 0.0),
                              hmax=lub.hmax if lub.on else None)
        layout, note = neighbors.box_layout(cell.lengths, reach, s.count, self.scene.box_request)
        if self.planar:
            layout = layout.copy()
            layout[2] = 1     # one box in z (the manual's advice for 2-D mode)
        if self._layout is None or not np.array_equal(layout, self._layout):
            self.box_note = note
            self._layout = layout
        lanes = _thread_count() if s.count >= THREADED_FROM else 1
        # room for about as many pairs as the last list had (a lane that finds more scans again)
        expected = c.second.shape[0] / s.count if c.second.shape[0] and s.count else 8.0
        start, first, second = neighbors.build_neighbor_list(
            s.position, s.radius, cell.lengths, cell.shear_step, layout, margin, lanes,
            expected)
        w = self.scene.walls
        if w.on:
            self._wall_members()
            start, first, second = wall_logic.drop_pairs(start, first, second, w.member)
        self.fluid.inherit(self.scene.lubrication, c.relist(start, first, second, s.count, skin))
        self._threaded = None

    def _threaded_buffers(self, blocks=1):
        """Blocks and buffers of the threaded contact pass (contact.contact_pass_blocks) for
        ``blocks`` blocks, or None below THREADED_FROM; kept while the list and the block count
        stay the same."""
        s, c = self.scene.spheres, self.scene.contacts
        if s.count < THREADED_FROM:
            return None
        from .contact import block_buffers, result_columns
        d = self.scene.damping
        # (a row counts its contact only where the dashpots count them)
        columns = result_columns(counts_contacts(d.stiffness_coefficient, d.dashpot))
        buf = self._threaded
        if buf is None or buf.start is not c.start or buf.bounds.shape[0] != blocks + 1 \
                or buf.results.shape[1] != columns:
            buf = block_buffers(c.start, c.first, c.second, blocks, columns)
            self._threaded = buf
        return buf

    # ----- cycling ------------------------------------------------------------------------
    def _checkpoint(self):
        """A recovery.Checkpoint of the scene, with the fluid's work array (the direct
        method's pressure fields warm-start the next solves; a list rebuild replaces the
        array, so the copy is of the array itself)."""
        fluid = self.fluid.copy() if self.scene.lubrication.on and self.fluid.work is not None \
            else None
        cp = Checkpoint.take(self.scene, self._cp_floats, fluid)
        self._cp_floats = cp.buffer
        return cp

    def _restore(self, cp):
        fluid = cp.restore(self.scene)
        if fluid is not None:
            self.fluid = fluid.copy()

    def _summary(self, targets=None):
        """cycle_prep.scene_summary of the scene now, as a SceneSummary (the fastest strain
        rate with the servo's edmax when there are ``targets``)."""
        sc = self.scene
        s, mat, servo = sc.spheres, sc.materials, sc.servo
        summary = scene_summary(s.mass, s.radius, s.surface_type, s.fixity,
                                laws.time_step_stiffness(mat.tables), mat.hertz_shear_modulus,
                                sc.gravity, sc.cell.strain_rate, servo.max_strain_rate,
                                bool(targets))
        summary = SceneSummary._make(summary)
        if not summary.types_ok:
            raise EngineError("damaged_types", f"a surface type lies outside 1 to {N_TYPES}: "
                              f"the scene is damaged", high=N_TYPES)
        return summary

    def check_cycle(self, targets: dict):
        """Refuse a Cycle that cannot run; returns the time step."""
        return self._check_cycle(targets)[0]

    def _check_cycle(self, targets):
        """check_cycle's work: (time step, scene_summary)."""
        summary = self._summary(targets)
        count, mass_ok, critical = summary.spheres, summary.mass_ok, summary.critical_time_step
        if count == 0:
            raise EngineError("no_spheres", "there are no spheres", purpose="cycle")
        if not mass_ok:
            s = self.scene.spheres
            types = sorted(set(int(t) for t in s.size_type[s.mass <= 0.0]))
            rho = self.scene.materials.density
            unset = [t for t in types if rho[t] <= 0.0]
            if unset:
                raise EngineError("no_density", f"no density is defined for size type(s) "
                                  f"{unset}", size_types=unset)
            low = s.mass <= 0.0
            raise EngineError("zero_mass", f"spheres of size type(s) {types} have a zero mass "
                              f"although their density is set: their radius (smallest "
                              f"{float(s.radius[low].min()):g}) is too small for the number "
                              f"format", size_types=types, radius=float(s.radius[low].min()))
        if not math.isfinite(critical):
            raise EngineError("no_stiffness", "no contact stiffness is defined for the surface "
                              "types present")
        sc = self.scene
        key = (tuple(targets.items()), sc.servo.mode)
        packed = self._targets_packed
        # (a target of 0 is packed afresh: 0.0 == -0.0 would keep the other's sign)
        if packed is None or packed[0] != key or 0.0 in targets.values():
            why = check_targets(targets, sc.servo.mode)
            if why:
                raise EngineError("servo_targets", why, targets=tuple(sorted(targets)),
                                  mode=sc.servo.mode, why=why)
            # kept while the targets stay the same (the step loop only reads them)
            packed = self._targets_packed = (key, pack_targets(targets))
        dt = sc.time_step_fraction * critical
        if not dt > 0.0:
            raise EngineError("time_step_underflow", f"the time step underflows to {dt:g} "
                              f"(fraction {sc.time_step_fraction:g} of the critical "
                              f"{critical:.4g}): the spheres would never move; give a larger "
                              f"time-step fraction", time_step=dt,
                              fraction=sc.time_step_fraction, critical=critical)
        # a strain rate that changes the cell by more than 5% in one step is no loading
        worst = summary.fastest_rate * dt
        if not math.isfinite(worst) or worst > 0.05:
            raise EngineError("strain_too_fast", f"the strain rates would change the cell by "
                              f"{worst:.3g} of its size in one step (time step {dt:.4g}); keep "
                              f"|rate| x dt below 0.05 (the cell's strain rates, or the servo's "
                              f"rate limit)", change=worst, time_step=dt)
        self._check_dashpots(dt)
        return dt, summary, packed[1]

    def _check_dashpots(self, dt):
        """Refuse explicit dashpots stiffer than the time step can carry (dashpots.py)."""
        sc = self.scene
        d = sc.damping
        beta = d.stiffness_coefficient
        if beta <= 0.0 or d.dashpot == IMPLICIT_DASHPOT:
            return
        s, mat = sc.spheres, sc.materials
        present = np.unique(s.surface_type)
        kn = float(mat.normal_stiffness[np.ix_(present, present)].max())
        ks = float(mat.shear_stiffness[np.ix_(present, present)].max())
        load = explicit_dashpot_load(d.dashpot, beta, kn, ks, dt, float(s.mass.min()))
        limit = EXPLICIT_DASHPOT_LIMITS[d.dashpot]
        if load > limit:
            raise OutOfRange("explicit_dashpot", load, high=limit,
                             variant=DASHPOT_NAMES[d.dashpot],
                             fraction=sc.time_step_fraction,
                             largest_fraction=sc.time_step_fraction * limit / load)

    def _plan_run(self, targets):
        """Check the scene and gather what the step loop takes besides the state
        (plan.RunPlan)."""
        dt, summary, (values, active) = self._check_cycle(targets)
        sc = self.scene
        s, c = sc.spheres, sc.contacts
        if not c.valid or c.drift.shape[0] != s.count:
            self.rebuild_contacts()
        c.fit_history(laws.history_width(sc.materials.tables))
        fluid = self._lubrication_arrays() if sc.lubrication.viscosity > 0.0 else None
        # (the thread count is read here: numba cannot cache a kernel that asks for it)
        plan = RunPlan(sc, targets, dt, summary, values, active, fluid, _thread_count())
        plan.sorting = s.count >= SORT_FROM
        self._refresh_plan(plan, full=True)
        return plan

    def _refresh_plan(self, plan, full=False):
        """What follows the pair list (the list's reach, the threads' buffers, the fluid's
        work array, run_steps' arguments); ``full`` also what holds a sphere's index (the
        fixities with the walls'), made again after a sort or a restore."""
        sc = self.scene
        skin, reach = self._list_reach(plan.rmax)
        if full and sc.walls.on:
            self._wall_members()
        # a block per thread: any number of blocks gives the same bits (and asking numba for
        # its thread count costs microseconds: small scenes do not ask)
        threaded = None if sc.spheres.count < THREADED_FROM else \
            self._threaded_buffers(_thread_count())
        work = self._lubrication_arrays()[1] if plan.lubrication is not None else None
        plan.refresh(sc, self.planar, skin, reach, threaded, work, full)
        plan.entry = _step_entry(plan.args, False)

    @property
    def last_effects(self):
        """The effects (effects.EFFECTS' names) the last Cycle carried, [] before any."""
        return [] if self._plan is None else effects.names(self._plan.effects)

    @property
    def last_loop(self):
        """Which step loop ran the last Cycle: "phases" (stepper.run_steps) or "blocks"
        (stepper._run_blocks), None before any."""
        plan = self._plan
        if plan is None:
            return None
        return "blocks" if plan.stats[STAT_LOOP] == LOOP_BLOCKS else "phases"

    def _run_chunk(self, plan, count):
        """Run ``count`` steps (fewer when the state goes wrong) with the list rebuilt where
        the loop asks; returns (steps run, status)."""
        sc = self.scene
        cell, c = sc.cell, sc.contacts
        scalars = plan.scalars
        if not plan.synced:     # (else the last chunk left them there, and nothing since)
            scalars[CELL_SHEAR_STEP] = cell.shear_step
            scalars[CELL_TIME] = sc.time
            scalars[CELL_STRAIN_SINCE_BUILD] = c.strain_since_build
            plan.synced = True
        if plan.threaded is not None:
            # (a thread for each block, or the blocks' passes one after another: stepper)
            plan.numbers[RUN_THREADS] = _threads_now()
        done = 0
        while True:
            steps, status = plan.entry(count - done, *plan.args)
            if plan.entry is run_steps:     # (the first call of its kind in this process)
                plan.entry = _step_entry(plan.args, True)
            done += steps
            sc.cycle += steps
            cell.shear_step, sc.time, c.strain_since_build = scalars.tolist()
            if status == STATUS_UNCARRIED:      # pragma: no cover (a bug, not a user's)
                raise RuntimeError(f"a step loop was given effects it does not carry: "
                                   f"{effects.names(plan.effects)}")
            if status != STATUS_REBUILD:     # done, or gone wrong
                return done, status
            self.rebuild_contacts()
            c = sc.contacts
            self._refresh_plan(plan)    # the skin can follow the cell
            scalars[CELL_STRAIN_SINCE_BUILD] = 0.0
            plan.synced = True
            if done == count:
                return done, STATUS_DONE

    def _recover(self):
        """Go back to the start of the chunk that just failed: to the last checkpoint, then
        forward again through the chunks run since (the same bits: a run is deterministic)."""
        rec, self._recovery, self._plan = self._recovery, None, None
        self._restore(rec.checkpoint)
        for plan, count in rec.log:
            self._refresh_plan(plan, full=True)
            kept = plan.stats.copy()     # (the counts of the first pass stay as they were)
            steps, status = self._run_chunk(plan, count)
            plan.stats[:] = kept
            if status != STATUS_DONE or steps != count:   # pragma: no cover (a bug, not a user's)
                raise RuntimeError("replaying a run that went well went wrong")

    def cycle(self, n, targets=None, chunk_callback=None, interrupt=None, chunk=None,
              resume=False):
        """Run n steps.  ``chunk_callback(sim)`` runs after every chunk: at each cycle count
        that is a whole multiple of ``chunk``, and at the end; ``interrupt()`` is polled there
        and a True stops the run at that step boundary.  ``resume=True`` promises that nothing
        has touched the scene since the last cycle() returned: the checks and preparations of
        that call, and its recovery point, are then used again (so that `c 1` given many times
        costs about what one long Cycle does per step).  ``chunk`` may be a tuple of intervals:
        the chunks then end at the multiples of each."""
        targets = targets or {}
        if n.__class__ is not int:
            if not math.isfinite(n) or int(n) != n:
                raise EngineError("not_whole", f"the number of cycles must be a whole number "
                                  f">= 0 (got {n:g})", quantity="cycles", value=n, low=0)
            n = int(n)
        if n < 0:
            raise EngineError("not_whole", f"the number of cycles must be a whole number >= 0 "
                              f"(got {n})", quantity="cycles", value=n, low=0)
        sc = self.scene
        plan = self._plan if resume else None
        if plan is None or plan.scene is not sc or plan.at != sc.cycle or plan.has_zero \
                or plan.targets != targets:
            self._plan = None
            plan = self._plan_run(targets)
        rec = self._recovery if resume else None
        if rec is not None and (rec.scene is not sc or rec.at != sc.cycle):
            rec = None
        self._recovery = rec
        stats = plan.stats
        stats.fill(0.0)
        done = 0
        chunks = tuple(k for k in (chunk if chunk.__class__ is tuple else (chunk,)) if k) \
            or (n or 1,)
        first = sc.cycle
        report = CycleReport(0, False, plan.hertz_on)
        if self.notes:
            self.notes = []
        watch = plan.watch       # (a Cycle that continues the last one goes on watching)
        try:
            while done < n:
                # chunks end on whole multiples of each interval in the run's own cycle
                # count, so a history every 50 cycles stays on cycles 50, 100, ... after an
                # odd-sized Cycle
                goal = n
                for chunk in chunks:
                    end = done + chunk - (first + done) % chunk
                    if end < goal:
                        goal = end
                if plan.sorting:
                    if self._sort_due():
                        self.sort_spheres()
                        self._refresh_plan(plan, full=True)
                        rec = self._recovery = None   # a restore never reaches back across a sort
                    goal = min(goal, done + SORT_EVERY - sc.cycle % SORT_EVERY)
                if rec is None or sc.cycle - rec.cycle >= REPLAY_STEPS:
                    rec = self._recovery = Recovery(self._checkpoint(), sc)
                steps, status = self._run_chunk(plan, goal - done)
                done += steps
                if status != STATUS_DONE:
                    # unstable: go back to the last good state (the chunk's start)
                    at = sc.cycle
                    self._recover()
                    kept = f"; the state is kept as it was at cycle {sc.cycle}"
                    fraction = sc.time_step_fraction
                    if status == STATUS_NONFINITE:
                        raise InstabilityError(
                            "non_finite", f"the forces became non-finite at cycle {at}: the "
                            f"run is numerically unstable. Reduce the time-step fraction (now "
                            f"{fraction:g}), the stiffness ratio between surface types, the "
                            f"damping, or the servo's gain" + kept,
                            at=at, kept=sc.cycle, fraction=fraction)
                    if status == STATUS_FILMS:
                        lub = sc.lubrication
                        raise InstabilityError(
                            "films_unconverged", f"the solve of the squeeze films too stiff "
                            f"for the time step did not converge at cycle {at} (viscosity "
                            f"{lub.viscosity:g}): lower the viscosity or the time-step fraction "
                            f"(now {fraction:g}), or switch the fluid on more gently (a "
                            f"lower viscosity first)" + kept, at=at, kept=sc.cycle,
                            fraction=fraction, viscosity=lub.viscosity)
                    if status == STATUS_OVERLAP:
                        overlap = float(stats[STAT_WORST_OVERLAP])
                        raise InstabilityError(
                            "overlap", f"an overlap reached {overlap:.2f} of the smaller radius "
                            f"at cycle {at} (limit {OVERLAP_LIMIT}): contacts this deep mean "
                            f"the springs are too soft for the load, the time step too large "
                            f"(fraction {fraction:g}) or the servo too aggressive (its gain, "
                            f"its rate limit)" + kept, overlap=overlap, limit=OVERLAP_LIMIT,
                            at=at, kept=sc.cycle, fraction=fraction)
                    raise InstabilityError(
                        "cell_lost", f"a cell width stopped being finite and positive at cycle "
                        f"{at}: the strain rates (the cell's, or the servo's rate limit) are "
                        f"far too large" + kept, at=at, kept=sc.cycle)
                # the watch has something to weigh only after a jump in kinetic energy or a
                # servo swing; a quiet chunk is settled here, without the call
                ke = stats.item(STAT_KINETIC)
                if (watch.ke is not None and ke > Watch.GROWTH * watch.ke) \
                        or stats.item(STAT_SERVO_SWINGS):
                    why = watch.look(sc, targets, stats, self.notes)
                    if why:
                        at = sc.cycle
                        self._recover()
                        raise InstabilityError(
                            "blowing_up", f"the kinetic energy grew more than tenfold in each "
                            f"of the last {why['chunks']} chunks, past the elastic energy, by "
                            f"cycle {at}: the run is blowing up. Reduce the time-step fraction "
                            f"(now {why['fraction']:g}) or the stiffness; the state is kept as "
                            f"it was at cycle {sc.cycle}", at=at, kept=sc.cycle, **why)
                else:
                    watch.ke, watch.growing = ke, 0
                rec.log.append((plan, steps))
                rec.at = plan.at = sc.cycle
                if chunk_callback is not None:
                    chunk_callback(self)
                if interrupt is not None and done < n and interrupt():
                    report.interrupted = True
                    break
            report.steps = done
            plan.at = sc.cycle
            self._plan = plan
        except BaseException:
            # (an error between chunks leaves the state consistent, but nothing to resume)
            if self._recovery is not None and self._recovery.at != sc.cycle:
                self._recovery = None
            raise
        finally:
            if plan.lubrication is not None:
                lub = sc.lubrication
                lub.cap_hits += int(stats[STAT_LUB_CAP])
                lub.out_of_table += int(stats[STAT_LUB_OUT])
                lub.implicit_pairs += int(stats[STAT_LUB_IMPLICIT])
                lub.network_iterations += int(stats[STAT_NET_ITERATIONS])
                lub.network_unconverged += int(stats[STAT_NET_UNCONVERGED])
                self.lubricated_pairs = int(stats[STAT_LUB_PAIRS])
        return report

    # ----- measurements -------------------------------------------------------------------
    def measure(self):
        """Everything a history row or PRint needs, as plain numbers."""
        sc = self.scene
        s, c, cell = sc.spheres, sc.contacts, sc.cell
        n = s.count
        if n and c.readable:
            n_c, n_s, mean_c, mean_r, ke = contact_statistics(
                c.normal_force, c.shear_force, c.sliding, s.force, s.mass, s.inertia,
                s.velocity, s.angular_velocity)
        else:
            n_c, n_s, mean_c, mean_r = 0, 0, 0.0, 0.0
            ke = float(0.5 * np.sum(s.mass[:, None] * s.velocity ** 2)) if n else 0.0
        st = sc.stress
        vol = cell.volume
        strain = cell.lengths / cell.reference_lengths - 1.0
        coord = 2.0 * n_c / n if n else 0.0
        slide = n_s / n_c if n_c else 0.0
        if n and c.readable:
            mechanical, loaded, rattlers = coordination_measures(
                c.first, c.second, c.normal_force, n, LOADED_FRACTION)
        else:
            mechanical, loaded, rattlers = 0.0, 0.0, n
        return {
            "cycle": sc.cycle, "time": sc.time,
            "s11": st[0, 0], "s22": st[1, 1], "s33": st[2, 2],
            "s12": st[0, 1], "s23": st[1, 2], "s31": st[2, 0],
            "mean_stress": float(np.trace(st) / 3.0),
            "deviator": float(st[2, 2] - 0.5 * (st[0, 0] + st[1, 1])),
            "e11": strain[0], "e22": strain[1], "e33": strain[2],
            "volumetric_strain": vol / float(np.prod(cell.reference_lengths)) - 1.0,
            "porosity": 1.0 - solid_volume(s.radius) / vol if n else 1.0,
            "coordination": coord,
            "coordination_mechanical": mechanical,
            "coordination_loaded": loaded,
            "rattlers": rattlers,
            "sliding_fraction": slide,
            "constraint_ratio": coord / 3.0 * (2.0 - slide),
            "kinetic_energy": ke,
            "unbalanced_force": mean_r / mean_c if mean_c > 0 else 0.0,
            "contacts": n_c,
            "spheres": n,
            "ed11": cell.strain_rate[0], "ed22": cell.strain_rate[1],
            "ed33": cell.strain_rate[2], "ed12": cell.strain_rate[3],
            "shear_step": cell.shear_step,
            "width_x": cell.lengths[0], "width_y": cell.lengths[1], "width_z": cell.lengths[2],
        }

    def inertial_number(self):
        """(I, shear rate, mean diameter, density, pressure) of the cell's current strain
        rates and stress: measure.inertial_number."""
        s = self.scene.spheres
        return inertial_number(self.scene.cell.strain_rate, s.radius, s.mass,
                               self.scene.stress)

    # ----- snapshots ----------------------------------------------------------------------
    def save(self, path, extra_meta=None):
        from . import snapshot
        meta = {"rng": self.rng.bit_generator.state, "planar": self.planar,
                "window": None if self.window is None else [float(v) for v in self.window]}
        meta.update(extra_meta or {})
        arrays, fluid_meta = self.fluid.for_snapshot(self.scene.lubrication)
        meta.update(fluid_meta)
        snapshot.save(path, self.scene, {"meta": meta, "arrays": arrays})

    @classmethod
    def from_snapshot(cls, path):
        """Returns (simulation, extra metadata) or raises snapshot.SnapshotError."""
        from . import snapshot
        scene, extra = snapshot.load(path)
        rng = np.random.Generator(np.random.PCG64())
        meta = extra["meta"]
        if not isinstance(meta, dict):
            raise snapshot.SnapshotError(f"{path} holds an impossible state: its extra metadata "
                                         f"is not an object", "invalid")
        try:
            rng.bit_generator.state = meta["rng"]
        except (KeyError, TypeError, ValueError):
            raise snapshot.SnapshotError(f"{path}: its random-number state is damaged") from None
        planar = meta.get("planar", False)
        win = meta.get("window")
        if type(planar) is not bool or not (win is None or (
                isinstance(win, list) and len(win) == 6
                and all(type(v) in (int, float) and math.isfinite(v) for v in win))):
            raise snapshot.SnapshotError(f"{path} holds an impossible state: its planar flag "
                                         f"or window is malformed", "invalid", "planar_window",
                                         path=path)
        sim = cls.__new__(cls)
        sim._attach(scene, rng, planar, None if win is None else tuple(float(v) for v in win))
        key = meta.get("lubrication_work_key")
        work = extra.get("arrays", {}).get("lubrication_work")
        if key is not None and work is not None and work.dtype == np.float64 and work.ndim == 1:
            if not FluidWork.fits(key, work, MAX_REYNOLDS_GRID):
                raise snapshot.SnapshotError(f"{path} holds an impossible state: its "
                                             f"lubrication work array does not match its "
                                             f"method, grid and pairs", "invalid")
            sim.fluid = FluidWork(work.copy(), tuple(key))
        return sim, meta
