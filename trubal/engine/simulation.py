"""The engine's face: a Simulation owns one Scene and offers the operations the commands need.

It knows nothing of command text.  Every method checks its physical arguments and raises
``EngineError`` (with a plain reason) before anything reaches a kernel, so a refused call leaves
the scene as it was.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import neighbors
from .generate import place_spheres
from .measure import contact_statistics, solid_volume
from .servo import check_targets, pack_targets
from .state import (N_TYPES, Cell, Contacts, Scene)
from .stepper import (CELL_SHEAR_STEP, CELL_STRAIN_SINCE_BUILD, CELL_TIME, LAW_LINEAR, N_STATS,
                      STAT_LUB_CAP, STAT_LUB_IMPLICIT, STAT_LUB_OUT, STAT_LUB_PAIRS,
                      STATUS_DONE, STATUS_NONFINITE, STATUS_OVERLAP, STATUS_REBUILD, run_steps)

DEFAULT_SEED = 10001
OVERLAP_LIMIT = 0.5  # of the smaller radius: beyond this the run is not physical


class EngineError(Exception):
    """A request the engine refuses; the scene is unchanged."""


class InstabilityError(EngineError):
    """The run stopped because the state stopped making physical sense."""


@dataclass
class CycleReport:
    steps: int
    interrupted: bool = False


def _finite_positive(name, value):
    if not (math.isfinite(value) and value > 0.0):
        raise EngineError(f"{name} must be a finite number greater than zero (got {value:g})")


def _type(name, value):
    if int(value) != value or not 1 <= value <= N_TYPES:
        raise EngineError(f"{name} must be a whole number from 1 to {N_TYPES} (got {value:g})")
    return int(value)


class Simulation:
    def __init__(self, lengths, max_spheres: int, box_request: int = 0, seed: int = DEFAULT_SEED):
        lengths = [float(v) for v in lengths]
        for k, v in zip("xyz", lengths):
            _finite_positive(f"{k}max", v)
        if int(max_spheres) != max_spheres or max_spheres < 1:
            raise EngineError(f"nball must be a whole number of at least 1 (got {max_spheres:g})")
        self.scene = Scene(cell=Cell(np.array(lengths)), max_spheres=int(max_spheres),
                           box_request=int(box_request))
        self.rng = np.random.Generator(np.random.PCG64(seed))
        self.planar = False
        self.box_note = ""
        self._layout = None

    # ----- materials and settings -------------------------------------------------------
    def set_radius(self, radius, size_type):
        _finite_positive("radius", radius)
        self.scene.materials.radius[_type("isize", size_type)] = radius

    def set_density(self, density, size_type):
        _finite_positive("density", density)
        t = _type("isize", size_type)
        self.scene.materials.density[t] = density
        self._refresh_masses()

    def _pair_table(self, table, value, a, b):
        a = _type("isurf", a)
        b = _type("jsurf", b)
        table[a, b] = value
        table[b, a] = value

    def set_normal_stiffness(self, k, a, b):
        _finite_positive("normal stiffness", k)
        self._pair_table(self.scene.materials.normal_stiffness, k, a, b)

    def set_shear_stiffness(self, k, a, b):
        _finite_positive("shear stiffness", k)
        self._pair_table(self.scene.materials.shear_stiffness, k, a, b)

    def set_friction(self, mu, a, b):
        if not (math.isfinite(mu) and mu >= 0.0):
            raise EngineError(f"friction coefficient must be finite and not negative (got {mu:g})")
        self._pair_table(self.scene.materials.friction, mu, a, b)

    def set_damping(self, fraction, frequency, mass_off, stiffness_off):
        if not (math.isfinite(fraction) and fraction >= 0.0):
            raise EngineError(f"damping fraction must be finite and not negative (got {fraction:g})")
        if not (math.isfinite(frequency) and frequency >= 0.0):
            raise EngineError(f"damping frequency must be finite and not negative (got {frequency:g})")
        for name, v in (("imass", mass_off), ("istiff", stiffness_off)):
            if v not in (0, 1):
                raise EngineError(f"{name} must be 0 (on) or 1 (off) (got {v:g})")
        d = self.scene.damping
        d.critical_fraction, d.frequency = float(fraction), float(frequency)
        d.mass_off, d.stiffness_off = int(mass_off), int(stiffness_off)

    def set_time_step_fraction(self, f):
        if not (math.isfinite(f) and 0.0 < f <= 1.0):
            raise EngineError(f"the time-step fraction must lie in (0, 1] (got {f:g})")
        self.scene.time_step_fraction = float(f)

    def set_strain_rate(self, ed11, ed22, ed33, ed12, ed23=0.0, ed31=0.0):
        rates = np.array([ed11, ed22, ed33, ed12], dtype=float)
        if not np.all(np.isfinite(rates)) or not (math.isfinite(ed23) and math.isfinite(ed31)):
            raise EngineError("strain rates must be finite numbers")
        self.scene.cell.strain_rate[:] = rates
        return ed23 != 0.0 or ed31 != 0.0   # caller may warn: TRUBAL ignores them

    def set_servo_gain(self, gain, max_rate):
        if not math.isfinite(gain):
            raise EngineError(f"the servo gain must be a finite number (got {gain:g})")
        if not (math.isfinite(max_rate) and max_rate >= 0.0):
            raise EngineError(f"the strain-rate limit edmax must be finite and not negative "
                              f"(got {max_rate:g})")
        self.scene.servo.gain, self.scene.servo.max_strain_rate = float(gain), float(max_rate)

    def set_servo_mode(self, mode):
        if mode not in (0, 1):
            raise EngineError(f"servo mode must be 0 or 1 (got {mode:g})")
        self.scene.servo.mode = int(mode)

    def set_lubrication(self, viscosity, method="direct", grid=20, hmin=0.1, hmax=1.0):
        """VIScosity: pore-fluid lubrication between pairs closer than hmax (0 = off)."""
        from ..lubrication.constants import METHOD_NAMES
        if not (math.isfinite(viscosity) and viscosity >= 0.0):
            raise EngineError(f"the viscosity must be finite and not negative (got {viscosity:g})")
        name = str(method).lower()
        if name not in METHOD_NAMES:
            raise EngineError(f"unknown lubrication method {method!r}: use one of "
                              f"{', '.join(METHOD_NAMES)}")
        if int(grid) != grid or grid < 2:
            raise EngineError(f"the grid must be a whole number of at least 2 (got {grid:g})")
        for k, v in (("hmin", hmin), ("hmax", hmax)):
            if not math.isfinite(v):
                raise EngineError(f"{k} must be a finite number (got {v:g})")
        if not 0.0 < hmin < hmax:
            raise EngineError(f"the film limits must satisfy 0 < hmin < hmax (got hmin {hmin:g}, "
                              f"hmax {hmax:g})")
        lub = self.scene.lubrication
        before = self._reach() if self.scene.spheres.count else None
        lub.viscosity, lub.method, lub.grid = float(viscosity), METHOD_NAMES[name], int(grid)
        lub.hmin, lub.hmax = float(hmin), float(hmax)
        # the list range depends on hmax: build it again before the next step if it changed
        # (not otherwise, so that VIScosity 0 leaves a dry run exactly as it was)
        if before is not None and self._reach() != before:
            self.scene.contacts.valid = False

    def _lubrication_arrays(self):
        """(params, work) for the step loop; the database table is built here, once."""
        from ..lubrication.constants import M_DATABASE, M_DIRECT, M_THESIS, default_params, work_size
        lub = self.scene.lubrication
        params = default_params(hmin=lub.hmin, hmax=lub.hmax)
        if not lub.on:
            return params, np.zeros(1)
        if lub.method == M_DATABASE:
            from ..lubrication.database import get_database
            return params, get_database().packed()
        if lub.method in (M_DIRECT, M_THESIS):
            # one shared scratch field (no per-pair warm start: params[P_WARM] = 0)
            return params, np.zeros(work_size(lub.grid))
        return params, np.zeros(1)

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
            raise EngineError(f"{n} more spheres would exceed the limit of {self.scene.max_spheres} "
                              f"set by Start ({have} exist)")

    def _new_sphere_props(self, size_type, surface_type):
        t = _type("isize", size_type)
        _type("isurf", surface_type)
        r = self.scene.materials.radius[t]
        if r <= 0.0:
            raise EngineError(f"no radius is defined for size type {t}: give RAdius r {t} first")
        rho = self.scene.materials.density[t]
        return t, r, 4.0 / 3.0 * np.pi * rho * r ** 3

    def generate(self, n, size_type, surface_type, max_tries=None):
        """Place n spheres at random without overlap; returns (placed, tries)."""
        if int(n) != n or n < 0:
            raise EngineError(f"the number of spheres must be a whole number >= 0 (got {n:g})")
        n = int(n)
        self._check_room(n)
        t, r, m = self._new_sphere_props(size_type, surface_type)
        cell = self.scene.cell
        if 2 * r >= cell.lengths.min():
            raise EngineError(f"spheres of radius {r:g} do not fit in a cell of width "
                              f"{cell.lengths.min():g}")
        max_tries = max_tries or (200 * n + 10000)
        s = self.scene.spheres
        placed_all = []
        placed = 0
        tries = 0
        planar_z = 0.5 * cell.lengths[2] if self.planar else -1.0
        existing_pos, existing_rad = s.position, s.radius
        while placed < n and tries < max_tries:
            batch = min(max(4 * (n - placed), 64), max_tries - tries)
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
        pts = np.concatenate(placed_all) if placed_all else np.zeros((0, 3))
        s.append(pts, r, m, t, int(surface_type))
        self.scene.contacts.valid = False
        return pts.shape[0], tries

    def discard_random(self, n):
        if int(n) != n or n < 0:
            raise EngineError(f"Gen Seed needs a whole number >= 0 (got {n:g})")
        # TRUBAL draws one number at a time; we discard n uniform draws
        self.rng.random(int(n))

    def create(self, x, y, z, size_type, surface_type):
        """Place one sphere; returns the indices of spheres it overlaps (allowed, but odd)."""
        for name, v in (("x", x), ("y", y), ("z", z)):
            if not math.isfinite(v):
                raise EngineError(f"{name} must be a finite number")
        L = self.scene.cell.lengths
        for k, (name, v) in enumerate((("x", x), ("y", y), ("z", z))):
            if not 0.0 <= v < L[k]:
                raise EngineError(f"{name} = {v:g} lies outside the cell [0, {L[k]:g})")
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
            overlaps = list(np.nonzero(dist < s.radius + r)[0])
        s.append(p, r, m, t, int(surface_type))
        self.scene.contacts.valid = False
        return overlaps

    # ----- time step ----------------------------------------------------------------------
    def critical_time_step(self):
        """2 sqrt(m_min / (kn + ks)_max): one sphere on one set of normal and shear springs,
        smallest mass, stiffest pair of surface types present (TRUBAL's rule, with the two
        springs acting together; see docs/physics.md)."""
        s = self.scene.spheres
        if s.count == 0:
            return math.inf
        types = np.unique(s.surface_type)
        mat = self.scene.materials
        k = 0.0
        for a in types:
            for b in types:
                k = max(k, mat.normal_stiffness[a, b] + mat.shear_stiffness[a, b])
        mmin = float(s.mass.min())
        if k <= 0.0 or mmin <= 0.0:
            return math.inf
        return 2.0 * math.sqrt(mmin / k)

    def time_step(self):
        return self.scene.time_step_fraction * self.critical_time_step()

    # ----- neighbour list -----------------------------------------------------------------
    def _reach(self):
        s = self.scene.spheres
        rmin = float(s.radius.min())
        skin = 0.25 * rmin
        margin = skin
        lub = self.scene.lubrication
        if lub.on:
            # every pair with a surface gap up to hmax must be in the list
            margin = skin + lub.hmax
        reach = 2.0 * float(s.radius.max()) + margin
        return skin, margin, reach

    def rebuild_contacts(self):
        s = self.scene.spheres
        cell = self.scene.cell
        c = self.scene.contacts
        skin, margin, reach = self._reach()
        if cell.lengths.min() <= 2.0 * reach:
            raise EngineError(f"the cell (smallest width {cell.lengths.min():.4g}) has shrunk below "
                              f"twice the interaction reach ({reach:.4g}); the periodic images "
                              f"would touch themselves")
        layout, note = neighbors.box_layout(cell.lengths, reach, s.count, self.scene.box_request)
        if self._layout is None or not np.array_equal(layout, self._layout):
            self.box_note = note
            self._layout = layout
        start, first, second = neighbors.build_neighbor_list(
            s.position, s.radius, cell.lengths, cell.shear_step, layout, margin)
        shear, normal, sliding = neighbors.inherit_history(
            c.start, c.second, c.shear_force, c.normal_force, c.sliding, start, second)
        c.start, c.first, c.second = start, first, second
        c.shear_force, c.normal_force, c.sliding = shear, normal, sliding
        c.drift = np.zeros((s.count, 3))
        c.strain_since_build = 0.0
        c.skin = skin
        c.valid = True

    # ----- cycling ------------------------------------------------------------------------
    def check_cycle(self, targets: dict):
        s = self.scene.spheres
        if s.count == 0:
            raise EngineError("there are no spheres: GENerate or CReat some first")
        if np.any(s.mass <= 0.0):
            types = sorted(set(int(t) for t in s.size_type[s.mass <= 0.0]))
            raise EngineError(f"no density is defined for size type(s) {types}: give Density first")
        if not math.isfinite(self.critical_time_step()):
            raise EngineError("no contact stiffness is defined for the surface types present: "
                              "give Normal and SHear first")
        why = check_targets(targets, self.scene.servo.mode)
        if why:
            raise EngineError(why)

    def cycle(self, n, targets=None, chunk_callback=None, interrupt=None, chunk=None):
        """Run n steps.  ``chunk_callback(sim)`` runs after every chunk (of ``chunk`` steps);
        ``interrupt()`` is polled there and a True stops the run at that step boundary."""
        targets = targets or {}
        if int(n) != n or n < 0:
            raise EngineError(f"the number of cycles must be a whole number >= 0 (got {n:g})")
        self.check_cycle(targets)
        sc = self.scene
        s, c, cell = sc.spheres, sc.contacts, sc.cell
        dt = self.time_step()
        values, active = pack_targets(targets)
        if not c.valid or c.drift.shape[0] != s.count:
            self.rebuild_contacts()
        skin, _margin, reach = self._reach()
        scalars = np.array([cell.shear_step, sc.time, c.strain_since_build])
        stats = np.zeros(N_STATS)
        lub = sc.lubrication
        lub_params, lub_work = self._lubrication_arrays()
        alpha = sc.damping.mass_coefficient
        beta = sc.damping.stiffness_coefficient
        # effects that are off go in as None: the loop is compiled without them
        gravity = sc.gravity if np.any(sc.gravity != 0.0) else None
        lubrication = ((float(lub.viscosity), int(lub.method), int(lub.grid), lub_params,
                        lub_work) if lub.viscosity > 0.0 else None)
        has_fixity = bool(np.any(s.fixity))
        mat = sc.materials
        done = 0
        chunk = chunk or n or 1
        report = CycleReport(0)
        try:
            while done < n:
                goal = min(n, done + chunk)
                while done < goal:
                    steps, status = run_steps(
                        goal - done, dt, s.position, s.velocity, s.angular_velocity, s.rotation,
                        s.radius, s.mass, s.inertia, s.surface_type, s.fixity, s.force, s.moment,
                        c.first, c.second, c.shear_force, c.normal_force, c.sliding, c.drift,
                        mat.normal_stiffness, mat.shear_stiffness, mat.friction, LAW_LINEAR,
                        cell.lengths, scalars, cell.strain_rate,
                        values, active, sc.servo.gain, sc.servo.max_strain_rate, sc.servo.mode,
                        alpha, beta, gravity, has_fixity, self.planar,
                        skin, reach, OVERLAP_LIMIT, sc.stress, stats, lubrication)
                    done += steps
                    sc.cycle += steps
                    cell.shear_step, sc.time = scalars[CELL_SHEAR_STEP], scalars[CELL_TIME]
                    c.strain_since_build = scalars[CELL_STRAIN_SINCE_BUILD]
                    if status == STATUS_REBUILD:
                        self.rebuild_contacts()
                        scalars[CELL_STRAIN_SINCE_BUILD] = 0.0
                    elif status == STATUS_NONFINITE:
                        raise InstabilityError(
                            f"the forces became non-finite at cycle {sc.cycle}: the run is "
                            f"numerically unstable. Reduce FRAction (now "
                            f"{sc.time_step_fraction:g}), the stiffness ratio between surface "
                            f"types, or the servo GAIN")
                    elif status == STATUS_OVERLAP:
                        raise InstabilityError(
                            f"an overlap reached {stats[2]:.2f} of the smaller radius at cycle "
                            f"{sc.cycle} (limit {OVERLAP_LIMIT}): contacts this deep mean the "
                            f"springs are too soft for the load, the time step too large "
                            f"(FRAction {sc.time_step_fraction:g}) or the servo too aggressive "
                            f"(GAIN, edmax)")
                report.steps = done
                if chunk_callback is not None:
                    chunk_callback(self)
                if interrupt is not None and done < n and interrupt():
                    report.interrupted = True
                    break
        finally:
            report.steps = done
            if lub.on:
                lub.cap_hits += int(stats[STAT_LUB_CAP])
                lub.out_of_table += int(stats[STAT_LUB_OUT])
                lub.implicit_pairs += int(stats[STAT_LUB_IMPLICIT])
                self.lubricated_pairs = int(stats[STAT_LUB_PAIRS])
        return report

    # ----- measurements -------------------------------------------------------------------
    def measure(self):
        """Everything a history row or PRint needs, as plain numbers."""
        sc = self.scene
        s, c, cell = sc.spheres, sc.contacts, sc.cell
        n = s.count
        if n and c.valid and c.normal_force.shape[0] == c.first.shape[0]:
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

    # ----- snapshots ----------------------------------------------------------------------
    def save(self, path, extra_meta=None):
        from . import snapshot
        meta = {"rng": self.rng.bit_generator.state, "planar": self.planar}
        meta.update(extra_meta or {})
        snapshot.save(path, self.scene, {"meta": meta})

    @classmethod
    def from_snapshot(cls, path):
        """Returns (simulation, extra metadata) or raises snapshot.SnapshotError."""
        from . import snapshot
        scene, extra = snapshot.load(path)
        sim = cls.__new__(cls)
        sim.scene = scene
        sim.rng = np.random.Generator(np.random.PCG64())
        try:
            sim.rng.bit_generator.state = extra["meta"]["rng"]
        except (KeyError, TypeError, ValueError):
            raise snapshot.SnapshotError(f"{path}: its random-number state is damaged") from None
        sim.planar = bool(extra["meta"].get("planar", False))
        sim.box_note = ""
        sim._layout = None
        return sim, extra["meta"]
