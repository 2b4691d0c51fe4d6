"""The compiled step loop: one call runs many steps, with the servo inside.

Each step: contact forces (the contact-law kernel), body forces (only when switched on),
lubrication forces (only when VIScosity is positive; lubrication_pass.py), the cell stress,
the servo, the cell's own deformation, and motion (each moved centre wrapped into the new cell
in the same pass).  The loop returns early when the neighbour list must be rebuilt or when the
state stops making physical sense, so the Python driver only acts at those points and at the
chunk boundaries it asks for.

Adding an effect: write its kernel in a module of its own and call it here behind its switch.
An effect that is off is passed as None: numba then compiles a version of this loop without
that effect's code at all (it prunes `if x is not None` branches on None arguments), so a dry
scene neither runs nor even compiles the lubrication kernels, and a scene without gravity has
no gravity code in its loop.
"""
import numba as nb
import numpy as np
from numba.core import types
from numba.extending import overload

from .contact import (R_TOUCHING, chunk_share, contact_pass, contact_pass_blocks, segment_pairs,
                      sphere_sums, tally_totals)
from .effects import BLOCKS_CARRY, PHASES_CARRY
from .laws import NORMAL, ContactLaws
from .laws.dashpots import counts_contacts
from .gravity import add_gravity
from .lubrication_pass import apply_pair_forces, contact_and_pair_forces, pair_forces
from .squeeze_network import scratch_arrays as network_scratch
from .motion import CHUNK, _advance_range, advance, advance_blocks, chunk_totals
from .servo import SERVO_NAMES, servo_update
from .sync import N_BARRIER, atomic_add, barrier
from .walls import wall_update

N_SERVO = len(SERVO_NAMES)

STATUS_DONE = 0
STATUS_REBUILD = 1
STATUS_NONFINITE = 2
STATUS_OVERLAP = 3
STATUS_CELL = 4      # a cell width stopped being finite and positive
STATUS_UNCARRIED = 5  # an effect is on that this loop does not carry (effects.py): a bug
STATUS_FILMS = 6      # the stiff squeeze films' solve (squeeze_network) did not converge

# indices into the `cell_scalars` array
CELL_SHEAR_STEP, CELL_TIME, CELL_STRAIN_SINCE_BUILD = 0, 1, 2
# indices into the `stats` array filled by the loop
STAT_CONTACTS, STAT_SLIDING, STAT_WORST_OVERLAP = 0, 1, 2
# lubrication: pairs with a fluid force in the last step, then counts summed over the steps run
STAT_LUB_PAIRS, STAT_LUB_CAP, STAT_LUB_OUT, STAT_LUB_IMPLICIT = 3, 4, 5, 6
# steps in which a servo-driven rate jumped from one limit (+-edmax) to the other: hunting
STAT_SERVO_SWINGS = 7
STAT_KINETIC = 8     # kinetic energy after the last step (relative to the strain field)
STAT_LOOP = 9        # which loop ran the last call: LOOP_PHASES or LOOP_BLOCKS
# the squeeze network (summed over the steps run): conjugate-gradient iterations, and steps
# whose solve did not converge
STAT_NET_ITERATIONS, STAT_NET_UNCONVERGED = 10, 11
N_STATS = 12
LOOP_PHASES, LOOP_BLOCKS = 0, 1
# The run's numbers, one float array: numba unboxes every argument of every call, and one array
# instead of eleven scalars and four small arrays saves about 1 us of each `c 1`.  Settings
# first (flags as 0/1), then the cell's scalars (CELL_* within), the stats (STAT_* within),
# the servo's target values and which of them are active (0/1, in SERVO_NAMES' order), and
# room for the step's stress sum (3 x 3).
(RUN_DT, RUN_SERVO_GAIN, RUN_SERVO_MAX_RATE, RUN_SERVO_MODE, RUN_ALPHA, RUN_BETA,
 RUN_DASHPOT, RUN_HAS_FIXITY, RUN_PLANAR, RUN_SKIN, RUN_REACH, RUN_OVERLAP_LIMIT,
 RUN_EFFECTS) = range(13)
# (RUN_EFFECTS: the effects that are on, a bit each: effects.mask)
# numba's thread count for this call (set by the caller: read inside compiled code, numba's
# own count would keep this loop out of the kernel cache); blocks run as one parallel loop
# only when there is a thread for each (_run_blocks)
RUN_THREADS = 13
RUN_CELL = 14
RUN_STATS = RUN_CELL + 3
RUN_SERVO_VALUES = RUN_STATS + N_STATS
RUN_SERVO_ACTIVE = RUN_SERVO_VALUES + N_SERVO
RUN_STRESS_SUM = RUN_SERVO_ACTIVE + N_SERVO
N_RUN = RUN_STRESS_SUM + 9


def _count_rows(counts):
    """(this step's counts, the next step's): counts' rows, or (None, None)."""
    raise NotImplementedError("compiled code only")


@overload(_count_rows)
def _count_rows_overload(counts):
    if isinstance(counts, types.NoneType):
        return lambda counts: (None, None)
    return lambda counts: (counts[0], counts[1])


def _recount(count, first, second, history):
    """Each sphere's contacts now, from the pairs' normal forces, into count (nothing for
    None)."""
    raise NotImplementedError("compiled code only")


@overload(_recount)
def _recount_overload(count, first, second, history):
    if isinstance(count, types.NoneType):
        return lambda count, first, second, history: None

    def recount(count, first, second, history):
        count[:] = 0
        for p in range(first.shape[0]):
            if history[p, NORMAL] > 0.0:
                count[first[p]] += 1
                count[second[p]] += 1
    return recount


@nb.njit(cache=True)
def _run_settings(numbers):
    """The run's settings (RUN_* above), flags as booleans."""
    return (numbers[RUN_DT], numbers[RUN_SERVO_GAIN], numbers[RUN_SERVO_MAX_RATE],
            int(numbers[RUN_SERVO_MODE]), numbers[RUN_ALPHA], numbers[RUN_BETA],
            int(numbers[RUN_DASHPOT]), numbers[RUN_HAS_FIXITY] != 0.0, numbers[RUN_PLANAR] != 0.0,
            numbers[RUN_SKIN], numbers[RUN_REACH], numbers[RUN_OVERLAP_LIMIT])


@nb.njit(cache=True)
def _run_views(numbers):
    """Views of the run's numbers that the loop writes: the cell's scalars (CELL_*), the
    stats (STAT_*), the servo's targets and switches, and the step's stress sum (3 x 3)."""
    return (numbers[RUN_CELL:RUN_CELL + 3], numbers[RUN_STATS:RUN_STATS + N_STATS],
            numbers[RUN_SERVO_VALUES:RUN_SERVO_VALUES + N_SERVO],
            numbers[RUN_SERVO_ACTIVE:RUN_SERVO_ACTIVE + N_SERVO],
            numbers[RUN_STRESS_SUM:RUN_STRESS_SUM + 9].reshape((3, 3)))


@nb.njit(cache=True)
def _settle_forces(stress_sum, stress, lengths, stats, n_c, n_s, worst, overlap_limit,
                   any_servo, strain_rate, servo_values, servo_active, servo_gain,
                   servo_max_rate, servo_mode):
    """After a step's forces: the cell stress, the contact stats, the checks, and the servo's
    new strain rates.  STATUS_DONE, or why the run must stop here."""
    volume = lengths[0] * lengths[1] * lengths[2]
    for a in range(3):
        for b in range(3):
            stress[a, b] = -0.5 * (stress_sum[a, b] + stress_sum[b, a]) / volume
    stats[STAT_CONTACTS] = n_c
    stats[STAT_SLIDING] = n_s
    stats[STAT_WORST_OVERLAP] = worst
    if not np.isfinite(stress[0, 0] + stress[1, 1] + stress[2, 2] + stress[0, 1]):
        return STATUS_NONFINITE
    if worst > overlap_limit:
        return STATUS_OVERLAP
    if any_servo:
        before = strain_rate[0] + strain_rate[1] + strain_rate[2]
        servo_update(stress, strain_rate, servo_values, servo_active, servo_gain,
                     servo_max_rate, servo_mode)
        after = strain_rate[0] + strain_rate[1] + strain_rate[2]
        if servo_max_rate > 0.0 and abs(before - after) > 1.9 * servo_max_rate:
            stats[STAT_SERVO_SWINGS] += 1
    return STATUS_DONE


@nb.njit(cache=True)
def _deform_cell(lengths, strain_rate, cell_scalars, dt):
    """The cell deforms with the rates the spheres follow in this step; its new widths and
    shear step come before motion, so that the motion pass wraps each moved centre into the
    new cell at once.  STATUS_DONE, or STATUS_CELL for a cell gone wrong."""
    shear_step = cell_scalars[CELL_SHEAR_STEP]
    gdot = 2.0 * strain_rate[3]
    shear_step = shear_step * (1.0 + strain_rate[0] * dt) + gdot * lengths[1] * dt
    lengths[0] *= 1.0 + strain_rate[0] * dt
    lengths[1] *= 1.0 + strain_rate[1] * dt
    lengths[2] *= 1.0 + strain_rate[2] * dt
    if not (lengths[0] > 0.0 and lengths[1] > 0.0 and lengths[2] > 0.0
            and np.isfinite(lengths[0] + lengths[1] + lengths[2])):
        return STATUS_CELL
    shear_step -= lengths[0] * np.floor(shear_step / lengths[0])
    cell_scalars[CELL_SHEAR_STEP] = shear_step
    return STATUS_DONE


# (not inlined: numba's parallel loops hoist an array read out of the loop when the loop
# writes that array only inside calls, as the servo writes the strain rate in _run_blocks, and
# every step would then count the first step's rate)
@nb.njit(cache=True)
def _strain_of_step(strain_rate, dt):
    """The cell's strain in one step, as the list's reach counts it."""
    return (abs(strain_rate[0]) + abs(strain_rate[1]) + abs(strain_rate[2])
            + abs(2.0 * strain_rate[3])) * dt


@nb.njit(cache=True)
def run_steps(max_steps, numbers, spheres, pairs, cell, laws, gravity, lubrication,
              walls=None, threaded=None, counts=None):
    """``numbers``: the run's numbers (RUN_* above: settings, the cell's scalars, the stats
    this loop fills, the servo's targets); ``spheres``, ``pairs``, ``cell``: the records of
    records.py (the pairs' history: laws.HISTORY_COLUMNS); ``laws``: the contact laws' tables
    and switches (laws.kernel_laws); ``gravity``: None or the acceleration (3,);
    ``lubrication``: None or a records.FluidSettings; ``walls``: None or a records.WallState;
    ``threaded``: None for the serial passes, else a records.BlockBuffers: the contact pass
    and motion then run over its blocks (the same bits as the serial passes for any number of
    blocks); ``counts``: None, or a (2, spheres) int64 scratch for each sphere's contacts in
    this step and the last, where the implicit dashpots need them (and only there: without,
    the passes are compiled with no counting)."""
    (pos, vel, angvel, rotation, radius, mass, inertia, step_per_mass, surface_type, fixity,
     force, moment) = spheres
    start, first, second, history, drift = pairs
    lengths, strain_rate, stress = cell
    (dt, servo_gain, servo_max_rate, servo_mode, alpha, beta, dashpot_mode, has_fixity, planar,
     skin, pair_reach, overlap_limit) = _run_settings(numbers)
    cell_scalars, stats, servo_values, servo_active, stress_sum = _run_views(numbers)
    on = int(numbers[RUN_EFFECTS])
    if on & ~PHASES_CARRY:
        return 0, STATUS_UNCARRIED
    any_servo = False
    for k in range(servo_active.shape[0]):
        if servo_active[k]:
            any_servo = True
    # contacts per sphere, needed only by the implicit dashpots
    n = pos.shape[0]
    counting = counts_contacts(beta, dashpot_mode)
    if counting != (counts is not None):
        return 0, STATUS_UNCARRIED      # (counts where none are needed, or none: the plan's bug)
    count_prev, count_next = _count_rows(counts)
    _recount(count_prev, first, second, history)
    if counting and threaded is not None and threaded.results.shape[1] <= R_TOUCHING:
        return 0, STATUS_UNCARRIED      # (rows without the count: a bug in the plan)
    # a block per thread: the whole run in one parallel loop (threads meet at barriers), when
    # that loop carries every effect that is on (the None tests only spare compiling it for
    # scenes it never runs)
    if threaded is not None and lubrication is None and walls is None \
            and not on & ~BLOCKS_CARRY:
        blocks = threaded.bounds.shape[0] - 1
        if blocks > 1 and blocks == numbers[RUN_THREADS]:
            return _run_blocks(max_steps, numbers, spheres, pairs, cell, laws, gravity,
                               threaded, count_prev, count_next, any_servo)
    if lubrication is not None:
        # per-pair results of phase 1 (the list does not change within this call); a dry
        # scene's kernel has none of this (numba drops a branch on an argument that is None)
        npairs = first.shape[0]
        lub_share = np.zeros(n)
        lub_fz = np.empty(npairs)
        lub_st = np.empty(npairs, np.int64)
        lub_geo = np.empty((npairs, 9))
        contact_result = np.zeros(3)
        lub_network = network_scratch(n, npairs)
    stats[STAT_LOOP] = LOOP_PHASES
    # one block (one thread) runs the serial pass itself, with the same bits
    serial = threaded is None or threaded.bounds.shape[0] == 2
    steps = 0
    status = STATUS_DONE
    while steps < max_steps:
        stress_sum[:, :] = 0.0     # (the contact pass sets force and moment)
        shear_step = cell_scalars[CELL_SHEAR_STEP]
        if threaded is None and lubrication is not None:
            # the fluid's phase 1 runs beside the serial contact pass, on the other threads
            lub_eta, lub_method, lub_grid, lub_params, lub_lanes, lub_work = lubrication
            contact_and_pair_forces(
                pos, vel, angvel, radius, surface_type, start, first, second, history, laws,
                beta, dashpot_mode, mass, count_prev, count_next,
                lengths, shear_step, strain_rate, dt, force, moment, stress_sum,
                lub_eta, lub_method, lub_grid, lub_params, lub_work, lub_lanes, lub_fz, lub_st,
                lub_geo, contact_result)
            n_c = int(contact_result[0])
            n_s = int(contact_result[1])
            worst = contact_result[2]
        elif serial:
            n_c, n_s, worst = contact_pass(
                pos, vel, angvel, radius, surface_type, start, first, second, history, laws,
                beta, dashpot_mode, mass, count_prev, count_next,
                lengths, shear_step, strain_rate, dt, force, moment, stress_sum, threaded)
        else:
            t = threaded
            n_c, n_s, worst = contact_pass_blocks(
                t.bounds, t.segments, t.rows_before, t.incoming_start, t.incoming, t.results,
                t.tally, pos, vel, angvel, radius, surface_type, start, first, second, history,
                laws, beta, dashpot_mode, mass, count_prev, count_next, lengths, shear_step,
                strain_rate, dt, force, moment, stress_sum)
        if counting:
            count_prev, count_next = count_next, count_prev      # (the pass sets the next)
        if gravity is not None:
            add_gravity(force, mass, gravity)
        if lubrication is not None:
            lub_eta, lub_method, lub_grid, lub_params, lub_lanes, lub_work = lubrication
            if threaded is not None:
                pair_forces(pos, vel, angvel, radius, first, second, lengths, shear_step,
                            strain_rate, lub_eta, lub_method, lub_grid, lub_params, lub_work,
                            lub_fz, lub_st, lub_geo)
            n_l, n_cap, n_out, n_imp, n_it, n_bad = apply_pair_forces(
                radius, mass, first, second, dt, lub_eta, lub_method, lub_params, lub_work,
                lub_share, force, stress_sum, lub_fz, lub_st, lub_geo, vel, fixity, has_fixity,
                planar, alpha, lub_network)
            stats[STAT_NET_ITERATIONS] += n_it
            stats[STAT_NET_UNCONVERGED] += n_bad
            if n_bad:
                # forces from an unconverged solve can be far off at this stiffness: stop
                status = STATUS_FILMS
                break
            stats[STAT_LUB_PAIRS] = n_l
            stats[STAT_LUB_CAP] += n_cap
            stats[STAT_LUB_OUT] += n_out
            stats[STAT_LUB_IMPLICIT] += n_imp
        status = _settle_forces(stress_sum, stress, lengths, stats, n_c, n_s, worst,
                                overlap_limit, any_servo, strain_rate, servo_values,
                                servo_active, servo_gain, servo_max_rate, servo_mode)
        if status != STATUS_DONE:
            break
        if walls is not None:
            w_member, w_pos, w_vel, w_xvel, w_stress, w_params = walls
            wall_update(force, vel, angvel, w_member, w_pos, w_vel, w_xvel, w_stress, w_params,
                        lengths[0] * lengths[2], dt)
        status = _deform_cell(lengths, strain_rate, cell_scalars, dt)
        if status != STATUS_DONE:
            break
        shear_step = cell_scalars[CELL_SHEAR_STEP]
        if threaded is None:
            max_drift2, stats[STAT_KINETIC] = advance(
                pos, vel, angvel, rotation, mass, inertia, step_per_mass, force, moment, fixity,
                has_fixity, alpha, dt, lengths, shear_step, strain_rate, drift, planar)
        else:
            # (over the contact pass's blocks)
            max_drift2, stats[STAT_KINETIC] = advance_blocks(
                threaded.bounds, threaded.moved, pos, vel, angvel, rotation, mass, inertia,
                step_per_mass, force, moment, fixity, has_fixity, alpha, dt, lengths,
                shear_step, strain_rate, drift, planar)
        # a velocity gone non-finite shows in the kinetic energy even where no listed pair
        # (and so no stress) would see it
        if not np.isfinite(stats[STAT_KINETIC]):
            steps += 1
            status = STATUS_NONFINITE
            break
        cell_scalars[CELL_TIME] += dt
        cell_scalars[CELL_STRAIN_SINCE_BUILD] += _strain_of_step(strain_rate, dt)
        steps += 1
        # a pair outside the list could now be within reach: rebuild before the next step
        if 2.0 * np.sqrt(max_drift2) + cell_scalars[CELL_STRAIN_SINCE_BUILD] * pair_reach > skin:
            status = STATUS_REBUILD
            break
    return steps, status


# where _run_blocks' threads leave word for each other, after the barrier's own counters: the
# lead's status and steps; then, per thread, the next segment and sphere chunk of its share
SYNC_STATUS, SYNC_STEPS, SYNC_NEXT = N_BARRIER, N_BARRIER + 1, N_BARRIER + 2


@nb.njit(cache=True, inline="always")
def _take(sync, at, share, b, blocks):
    """The next chunk for thread b: from its own share while there is one (share: the first
    chunk of each thread's, and the end), then from the others' (whoever is slower); -1 when
    all are taken.  Counters at sync[at + k], from zero: chunk share[k] + counter."""
    for o in range(blocks):
        k = (b + o) % blocks
        c = share[k] + atomic_add(sync, at + k, 1)
        if c < share[k + 1]:
            return c
    return -1


@nb.njit(cache=True, error_model="numpy", parallel=True)
def _run_blocks(max_steps, numbers, spheres, pairs, cell, laws, gravity, threaded, count_a,
                count_b, any_servo):
    """run_steps on a thread per block (no fluid, no walls): one parallel loop for the whole
    run instead of three a step.  Each thread takes the segments of its share, and then the
    chunks of spheres of its block, one at a time, and then what is left of the others'
    (atomic counters: one core of a shared machine often runs slower than the other, and a
    fixed split would leave the faster waiting); the first thread does the rest (the stress,
    the servo, the cell).  They meet at three barriers
    a step:
        segments | stress, servo, cell (first thread) | each sphere chunk's sums (and
        gravity) and motion | every thread: the drift and the rebuild test, alike.
    Every number is computed by the same operations in the same order as in run_steps, whoever
    takes a chunk, so the results are those of the serial passes (tests/test_threads.py)."""
    # (numba's parallel loops cannot take a tuple within a tuple: the records are unpacked
    # outside the loop, laws packed again inside)
    (bounds, _, incoming_start, incoming, results, tally, moved, segments,
     rows_before) = threaded
    (pos, vel, angvel, rotation, radius, mass, inertia, step_per_mass, surface_type, fixity,
     force, moment) = spheres
    start, first, second, history, drift = pairs
    lengths, strain_rate, stress = cell
    blocks = bounds.shape[0] - 1
    (dt, servo_gain, servo_max_rate, servo_mode, alpha, beta, dashpot_mode, has_fixity, planar,
     skin, pair_reach, overlap_limit) = _run_settings(numbers)
    cell_scalars, stats, servo_values, servo_active, stress_sum = _run_views(numbers)
    if int(numbers[RUN_EFFECTS]) & ~BLOCKS_CARRY:
        return 0, STATUS_UNCARRIED
    stats[STAT_LOOP] = LOOP_BLOCKS
    n = pos.shape[0]
    n_segments = segments.shape[0] - 1
    # (np.empty and plain stores: np.zeros in a parallel function is a parallel loop of its
    # own, another start of the threads)
    n_sync = SYNC_NEXT + 2 * blocks
    sync = np.empty(n_sync, np.int64)
    for k in range(n_sync):
        sync[k] = 0
    pair_share = np.empty(blocks + 1, np.int64)
    for k in range(blocks):
        pair_share[k] = chunk_share(k, blocks, n_segments)[0]
    pair_share[blocks] = n_segments
    # (the sphere blocks are bounds, on whole CHUNKs)
    sphere_share = np.empty(blocks + 1, np.int64)
    for k in range(blocks + 1):
        sphere_share[k] = (bounds[k] + CHUNK - 1) // CHUNK
    tables, hertz_arrays, roll = laws
    counting = count_a is not None     # (run_steps checked it against the settings)
    for b in nb.prange(blocks):
        lead = b == 0
        block_laws = ContactLaws(tables, hertz_arrays, roll)
        count_prev = count_a
        count_next = count_b
        since_build = cell_scalars[CELL_STRAIN_SINCE_BUILD]
        steps = 0
        status = STATUS_DONE
        while steps < max_steps:
            shear_step = cell_scalars[CELL_SHEAR_STEP]
            g = _take(sync, SYNC_NEXT, pair_share, b, blocks)
            while g >= 0:
                segment_pairs(g, segments, pos, vel, angvel, radius, surface_type, start,
                              first, second, history, block_laws, beta, dashpot_mode, mass,
                              count_prev, count_next, lengths, shear_step, strain_rate, dt,
                              force, moment, results, tally, rows_before)
                g = _take(sync, SYNC_NEXT, pair_share, b, blocks)
            barrier(sync, blocks)
            if lead:
                # (nobody takes chunks between these two barriers)
                for k in range(SYNC_NEXT, n_sync):
                    sync[k] = 0
                for a in range(3):
                    for e in range(3):
                        stress_sum[a, e] = 0.0
                n_c, n_s, worst = tally_totals(tally, stress_sum)
                word = _settle_forces(stress_sum, stress, lengths, stats, n_c, n_s, worst,
                                      overlap_limit, any_servo, strain_rate, servo_values,
                                      servo_active, servo_gain, servo_max_rate, servo_mode)
                if word == STATUS_DONE:
                    word = _deform_cell(lengths, strain_rate, cell_scalars, dt)
                sync[SYNC_STATUS] = word
            barrier(sync, blocks)
            status = sync[SYNC_STATUS]
            shear_step = cell_scalars[CELL_SHEAR_STEP]
            # each sphere chunk's forces, and its motion (the cell's new widths are set);
            # a step that stops still leaves its forces, as the serial loop does
            c = _take(sync, SYNC_NEXT + blocks, sphere_share, b, blocks)
            while c >= 0:
                lo = c * CHUNK
                hi = min(n, lo + CHUNK)
                sphere_sums(lo, hi, incoming_start, incoming, results, counting, count_next,
                            force, moment)
                if gravity is not None:
                    add_gravity(force, mass, gravity, lo, hi)
                if status == STATUS_DONE:
                    moved[c, 0], moved[c, 1] = _advance_range(
                        lo, hi, pos, vel, angvel, rotation, mass, inertia, step_per_mass,
                        force, moment, fixity, has_fixity, alpha, dt, strain_rate, drift,
                        planar, lengths, shear_step)
                c = _take(sync, SYNC_NEXT + blocks, sphere_share, b, blocks)
            if counting:
                # this step's counts (segment_pairs, sphere_sums) become the next step's
                count_prev, count_next = count_next, count_prev
            barrier(sync, blocks)
            if status != STATUS_DONE:
                break
            # every thread reads the same numbers here, so all take the same way out
            max_drift2, kinetic = chunk_totals(moved)
            if lead:
                stats[STAT_KINETIC] = kinetic
            steps += 1
            if not np.isfinite(kinetic):
                status = STATUS_NONFINITE
                break
            if lead:
                cell_scalars[CELL_TIME] += dt
            since_build += _strain_of_step(strain_rate, dt)
            if 2.0 * np.sqrt(max_drift2) + since_build * pair_reach > skin:
                status = STATUS_REBUILD
                break
        if lead:
            cell_scalars[CELL_STRAIN_SINCE_BUILD] = since_build
            sync[SYNC_STEPS] = steps
            sync[SYNC_STATUS] = status
    return sync[SYNC_STEPS], sync[SYNC_STATUS]
