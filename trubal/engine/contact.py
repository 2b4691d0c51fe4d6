"""The contact pass: forces between touching spheres, with Coulomb friction (thesis C.1).

The normal law is chosen per scene: TRUBAL's linear springs (``hertz`` is None), or the
Hertz-Mindlin law of the HERTZ command (contact_hertz.py), which then also sets the shear
stiffness from the normal force.  numba compiles a separate loop for each choice, so the linear
scene carries no Hertz code.  Everything else below is common to both laws.

Linear normal force  Fn = kn * overlap  (the total form; TRUBAL's incremental form gives the same
for linear springs except for the overlap already present at the step a contact forms).
Shear force   carried from step to step, turned into the current contact plane, incremented
by -ks * (tangential relative displacement of the contact point) and capped at mu * Fn.
Optional stiffness-proportional (Rayleigh) damping adds dashpots of coefficient beta*kn (normal)
and beta*ks (shear) on top of the springs; they are not part of the carried shear force.  The
explicit dashpot is unstable at TRUBAL's own time step once a sphere has several contacts (the
manual warns of this), so each dashpot is integrated semi-implicitly against the share of the
two spheres' mass it acts on:  F = -c v / (1 + c dt (Zi/mi + Zj/mj) g),  with Z the contacts of
each sphere in the previous step and g = 1 (normal) or 1 + r^2 m / I = 3.5 (shear, which also
turns the spheres).  For c dt / m << 1 this is the plain Rayleigh dashpot; for stiff dashpots it
can remove at most the relative velocity, never reverse it.

Forces are "on j from i"; the branch vector d points from i to j.  The stress sum collects
F (x) d over contacts; the cell stress is -sum/V (tension positive, TRUBAL's sign).
"""
import numba as nb
import numpy as np

from .contact_hertz import hertz_stiffness
from .periodic import branch_vector


# error_model='numpy': no zero-division checks in the hot loop (the step loop checks the stress
# for non-finite values every step instead)
# pair_contact is the per-pair body of the threaded pass.  The serial contact_pass below keeps
# its own copy of the same lines on purpose: built on pair_contact (numba IR inlining) the
# serial pass ran 2.6x slower (655 against 250 ns per particle-step at N = 24,000), and without
# inlining 3.4x.  Change the two together; tests/test_threads.py checks they agree.
@nb.njit(cache=True, error_model="numpy", inline="always")
def pair_contact(p, pos, vel, angvel, radius, surface_type, first, second,
                 shear_force, normal_force, sliding, kn_table, ks_table, mu_table, beta, mass,
                 count_prev, lengths, shear_step, strain_rate, dt, hertz):
    """The contact of listed pair p for one step: updates its carried shear force, normal
    force and sliding flag, and returns (state, force on j (3), n x tangential force (3),
    branch vector (3), overlap / smaller radius) with state 0 apart, 1 sticking, 2 sliding."""
    i = first[p]
    j = second[p]
    dx, dy, dz = branch_vector(pos, i, j, lengths, shear_step)
    ri = radius[i]
    rj = radius[j]
    d2 = dx * dx + dy * dy + dz * dz
    reach = ri + rj
    if d2 >= reach * reach:
        if normal_force[p] != 0.0 or sliding[p] != 0:
            shear_force[p, 0] = 0.0
            shear_force[p, 1] = 0.0
            shear_force[p, 2] = 0.0
            normal_force[p] = 0.0
            sliding[p] = 0
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, dx, dy, dz, 0.0
    dist = np.sqrt(d2)
    inv = 1.0 / dist
    nx, ny, nz = dx * inv, dy * inv, dz * inv
    overlap = reach - dist
    ti = surface_type[i]
    tj = surface_type[j]
    mu = mu_table[ti, tj]
    if hertz is None:
        kn = kn_table[ti, tj]
        ks = ks_table[ti, tj]
        fn = kn * overlap
    else:
        kn, ks, fn = hertz_stiffness(hertz, i, j, ri, rj, overlap, kn_table[ti, tj],
                                     ks_table[ti, tj])
    # velocity of j's contact point relative to i's, including the affine field
    ed11, ed22, ed33 = strain_rate[0], strain_rate[1], strain_rate[2]
    gdot = 2.0 * strain_rate[3]
    wix, wiy, wiz = angvel[i, 0], angvel[i, 1], angvel[i, 2]
    wjx, wjy, wjz = angvel[j, 0], angvel[j, 1], angvel[j, 2]
    vx = vel[j, 0] - vel[i, 0] + ed11 * dx + gdot * dy
    vy = vel[j, 1] - vel[i, 1] + ed22 * dy
    vz = vel[j, 2] - vel[i, 2] + ed33 * dz
    # - (wj x rj n) - (wi x ri n)
    vx -= rj * (wjy * nz - wjz * ny) + ri * (wiy * nz - wiz * ny)
    vy -= rj * (wjz * nx - wjx * nz) + ri * (wiz * nx - wix * nz)
    vz -= rj * (wjx * ny - wjy * nx) + ri * (wix * ny - wiy * nx)
    vn = vx * nx + vy * ny + vz * nz
    tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
    # carried shear force: turn it into the current tangent plane, keep its size
    sx, sy, sz = shear_force[p, 0], shear_force[p, 1], shear_force[p, 2]
    old = sx * sx + sy * sy + sz * sz
    sn = sx * nx + sy * ny + sz * nz
    sx -= sn * nx
    sy -= sn * ny
    sz -= sn * nz
    if old > 0.0:
        now = sx * sx + sy * sy + sz * sz
        if now > 0.0:
            # back to the carried size: sqrt(old / now) = sqrt(1 + q); a series when the tilt
            # is small (always, in practice), none when the force lay mostly along the normal
            # (then what is left is rounding, not a shear force to restore)
            q = sn * sn / now
            if q < 1e-3:
                f = 1.0 + q * (0.5 - 0.125 * q)
            elif q < 1.0:
                f = np.sqrt(1.0 + q)
            else:
                f = 1.0
            sx *= f
            sy *= f
            sz *= f
    sx -= ks * tx * dt
    sy -= ks * ty * dt
    sz -= ks * tz * dt
    limit = mu * fn
    s2 = sx * sx + sy * sy + sz * sz
    state = 1
    if s2 > limit * limit:
        f = limit / np.sqrt(s2) if s2 > 0.0 else 0.0
        sx *= f
        sy *= f
        sz *= f
        state = 2
    shear_force[p, 0] = sx
    shear_force[p, 1] = sy
    shear_force[p, 2] = sz
    normal_force[p] = fn
    sliding[p] = state - 1
    # total force on j
    fx = fn * nx + sx
    fy = fn * ny + sy
    fz = fn * nz + sz
    if beta > 0.0:
        share = (max(count_prev[i], 1) / mass[i] + max(count_prev[j], 1) / mass[j]) * dt
        cn = beta * kn
        cn = cn * vn / (1.0 + cn * share)
        cs = beta * ks
        cs = cs / (1.0 + 3.5 * cs * share)
        fx -= cn * nx + cs * tx
        fy -= cn * ny + cs * ty
        fz -= cn * nz + cs * tz
    # the tangential part turns both spheres: each moment is -r (n x Ft)
    fdn = fx * nx + fy * ny + fz * nz
    ftx = fx - fdn * nx
    fty = fy - fdn * ny
    ftz = fz - fdn * nz
    cx = ny * ftz - nz * fty
    cy = nz * ftx - nx * ftz
    cz = nx * fty - ny * ftx
    return state, fx, fy, fz, cx, cy, cz, dx, dy, dz, overlap / min(ri, rj)


@nb.njit(cache=True, inline="always")
def _add_stress(stress_sum, c00, c01, c02, c10, c11, c12, c20, c21, c22):
    stress_sum[0, 0] += c00
    stress_sum[0, 1] += c01
    stress_sum[0, 2] += c02
    stress_sum[1, 0] += c10
    stress_sum[1, 1] += c11
    stress_sum[1, 2] += c12
    stress_sum[2, 0] += c20
    stress_sum[2, 1] += c21
    stress_sum[2, 2] += c22


@nb.njit(cache=True, error_model="numpy")
def contact_pass(pos, vel, angvel, radius, surface_type, first, second,
                 shear_force, normal_force, sliding,
                 kn_table, ks_table, mu_table, beta, mass, count_prev, count_next,
                 lengths, shear_step, strain_rate, dt,
                 force, moment, stress_sum, hertz=None):
    """Accumulate contact forces and moments for one step.  ``hertz``: None (linear springs)
    or (size_type, shear modulus per size type, Poisson's ratio per size type).

    Returns (number of contacts, number sliding, largest overlap / smaller radius)."""
    ed11, ed22, ed33 = strain_rate[0], strain_rate[1], strain_rate[2]
    gdot = 2.0 * strain_rate[3]
    n_contacts = 0
    n_sliding = 0
    worst = 0.0
    # the list runs sphere by sphere (first is sorted): sphere i's sums stay in registers until
    # its pairs end, instead of a store and a reload per pair; unsigned indices spare numba's
    # negative-index test (together about 5% of the pass)
    cur = -1
    fix = fiy = fiz = mix = miy = miz = 0.0
    # the stress is summed per CHUNK of first spheres and the chunks' sums in order, as the
    # two-phase pass does, so that both passes give the same bits (the two sum forces and
    # moments in the same order too): the pass can follow the thread count
    chunk = -1
    c00 = c01 = c02 = c10 = c11 = c12 = c20 = c21 = c22 = 0.0
    for p in range(first.shape[0]):
        if first[p] != cur:
            if cur >= 0:
                force[cur, 0] += fix
                force[cur, 1] += fiy
                force[cur, 2] += fiz
                moment[cur, 0] += mix
                moment[cur, 1] += miy
                moment[cur, 2] += miz
                fix = fiy = fiz = mix = miy = miz = 0.0
            cur = first[p]
            if cur // CHUNK != chunk:
                chunk = cur // CHUNK
                _add_stress(stress_sum, c00, c01, c02, c10, c11, c12, c20, c21, c22)
                c00 = c01 = c02 = c10 = c11 = c12 = c20 = c21 = c22 = 0.0
        i = np.uint64(first[p])
        j = np.uint64(second[p])
        dx, dy, dz = branch_vector(pos, i, j, lengths, shear_step)
        ri = radius[i]
        rj = radius[j]
        d2 = dx * dx + dy * dy + dz * dz
        reach = ri + rj
        if d2 >= reach * reach:
            if normal_force[p] != 0.0 or sliding[p] != 0:
                shear_force[p, 0] = 0.0
                shear_force[p, 1] = 0.0
                shear_force[p, 2] = 0.0
                normal_force[p] = 0.0
                sliding[p] = 0
            continue
        dist = np.sqrt(d2)
        inv = 1.0 / dist
        nx, ny, nz = dx * inv, dy * inv, dz * inv
        overlap = reach - dist
        ti = np.uint64(surface_type[i])
        tj = np.uint64(surface_type[j])
        mu = mu_table[ti, tj]
        if hertz is None:
            kn = kn_table[ti, tj]
            ks = ks_table[ti, tj]
            fn = kn * overlap
        else:
            kn, ks, fn = hertz_stiffness(hertz, i, j, ri, rj, overlap, kn_table[ti, tj],
                                         ks_table[ti, tj])
        # velocity of j's contact point relative to i's, including the affine field
        wix, wiy, wiz = angvel[i, 0], angvel[i, 1], angvel[i, 2]
        wjx, wjy, wjz = angvel[j, 0], angvel[j, 1], angvel[j, 2]
        vx = vel[j, 0] - vel[i, 0] + ed11 * dx + gdot * dy
        vy = vel[j, 1] - vel[i, 1] + ed22 * dy
        vz = vel[j, 2] - vel[i, 2] + ed33 * dz
        # - (wj x rj n) - (wi x ri n)
        vx -= rj * (wjy * nz - wjz * ny) + ri * (wiy * nz - wiz * ny)
        vy -= rj * (wjz * nx - wjx * nz) + ri * (wiz * nx - wix * nz)
        vz -= rj * (wjx * ny - wjy * nx) + ri * (wix * ny - wiy * nx)
        vn = vx * nx + vy * ny + vz * nz
        tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        # carried shear force: turn it into the current tangent plane, keep its size
        sx, sy, sz = shear_force[p, 0], shear_force[p, 1], shear_force[p, 2]
        old = sx * sx + sy * sy + sz * sz
        sn = sx * nx + sy * ny + sz * nz
        sx -= sn * nx
        sy -= sn * ny
        sz -= sn * nz
        if old > 0.0:
            now = sx * sx + sy * sy + sz * sz
            if now > 0.0:
                # back to the carried size: sqrt(old / now) = sqrt(1 + q); a series when the
                # tilt is small (always, in practice), none when the force lay mostly along
                # the normal (then what is left is rounding, not a shear force to restore)
                q = sn * sn / now
                if q < 1e-3:
                    f = 1.0 + q * (0.5 - 0.125 * q)
                elif q < 1.0:
                    f = np.sqrt(1.0 + q)
                else:
                    f = 1.0
                sx *= f
                sy *= f
                sz *= f
        sx -= ks * tx * dt
        sy -= ks * ty * dt
        sz -= ks * tz * dt
        limit = mu * fn
        s2 = sx * sx + sy * sy + sz * sz
        slide = 0
        if s2 > limit * limit:
            f = limit / np.sqrt(s2) if s2 > 0.0 else 0.0
            sx *= f
            sy *= f
            sz *= f
            slide = 1
            n_sliding += 1
        shear_force[p, 0] = sx
        shear_force[p, 1] = sy
        shear_force[p, 2] = sz
        normal_force[p] = fn
        sliding[p] = slide
        n_contacts += 1
        r = overlap / min(ri, rj)
        if r > worst:
            worst = r
        # total force on j
        fx = fn * nx + sx
        fy = fn * ny + sy
        fz = fn * nz + sz
        if beta > 0.0:
            share = (max(count_prev[i], 1) / mass[i] + max(count_prev[j], 1) / mass[j]) * dt
            cn = beta * kn
            cn = cn * vn / (1.0 + cn * share)
            cs = beta * ks
            cs = cs / (1.0 + 3.5 * cs * share)
            fx -= cn * nx + cs * tx
            fy -= cn * ny + cs * ty
            fz -= cn * nz + cs * tz
            count_next[i] += 1
            count_next[j] += 1
        force[j, 0] += fx
        force[j, 1] += fy
        force[j, 2] += fz
        fix -= fx
        fiy -= fy
        fiz -= fz
        # moments of the tangential part about each centre: both are -r (n x Ft)
        ftx = fx - (fx * nx + fy * ny + fz * nz) * nx
        fty = fy - (fx * nx + fy * ny + fz * nz) * ny
        ftz = fz - (fx * nx + fy * ny + fz * nz) * nz
        cx = ny * ftz - nz * fty
        cy = nz * ftx - nx * ftz
        cz = nx * fty - ny * ftx
        mix -= ri * cx
        miy -= ri * cy
        miz -= ri * cz
        moment[j, 0] -= rj * cx
        moment[j, 1] -= rj * cy
        moment[j, 2] -= rj * cz
        c00 += fx * dx
        c01 += fx * dy
        c02 += fx * dz
        c10 += fy * dx
        c11 += fy * dy
        c12 += fy * dz
        c20 += fz * dx
        c21 += fz * dy
        c22 += fz * dz
    if cur >= 0:
        force[cur, 0] += fix
        force[cur, 1] += fiy
        force[cur, 2] += fiz
        moment[cur, 0] += mix
        moment[cur, 1] += miy
        moment[cur, 2] += miz
    _add_stress(stress_sum, c00, c01, c02, c10, c11, c12, c20, c21, c22)
    return n_contacts, n_sliding, worst


# ----- threads --------------------------------------------------------------------------
# The parallel pass works in two phases so that no two threads add into the same sphere and
# every sum runs in an order fixed by the pair list alone: (1) each chunk of spheres computes
# the contacts of its own pairs (i < j, rows of the list) into per-pair buffers and sums its
# stress into its own slot; (2) each sphere gathers the forces of its pairs, as first sphere
# along its row and as second sphere along the reverse index.  Results are the same for any
# number of threads, and the same bits as the serial pass, which sums in the same order.
CHUNK = 256      # spheres per work item: fixed, so the grouping never depends on threads
N_CHUNK_STATS = 12   # 9 stress sums, contacts, sliding, worst overlap


@nb.njit(cache=True, error_model="numpy", parallel=True)
def contact_pass_parallel(pos, vel, angvel, radius, surface_type, start, first, second,
                          shear_force, normal_force, sliding,
                          kn_table, ks_table, mu_table, beta, mass, count_prev,
                          lengths, shear_step, strain_rate, dt,
                          pair_force, pair_turn, chunk_stats, hertz=None):
    n = start.shape[0] - 1
    n_chunks = (n + CHUNK - 1) // CHUNK
    for c in nb.prange(n_chunks):
        acc = np.zeros(N_CHUNK_STATS)
        for i in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            for p in range(start[i], start[i + 1]):
                state, fx, fy, fz, cx, cy, cz, dx, dy, dz, r = pair_contact(
                    p, pos, vel, angvel, radius, surface_type, first, second, shear_force,
                    normal_force, sliding, kn_table, ks_table, mu_table, beta, mass,
                    count_prev, lengths, shear_step, strain_rate, dt, hertz)
                pair_force[p, 0] = fx
                pair_force[p, 1] = fy
                pair_force[p, 2] = fz
                pair_turn[p, 0] = cx
                pair_turn[p, 1] = cy
                pair_turn[p, 2] = cz
                if state == 0:
                    continue
                acc[0] += fx * dx
                acc[1] += fx * dy
                acc[2] += fx * dz
                acc[3] += fy * dx
                acc[4] += fy * dy
                acc[5] += fy * dz
                acc[6] += fz * dx
                acc[7] += fz * dy
                acc[8] += fz * dz
                acc[9] += 1.0
                if state == 2:
                    acc[10] += 1.0
                if r > acc[11]:
                    acc[11] = r
        for k in range(N_CHUNK_STATS):
            chunk_stats[c, k] = acc[k]


@nb.njit(cache=True, parallel=True)
def gather_pair_forces(start, incoming_start, incoming, radius, normal_force, pair_force,
                       pair_turn, force, moment, count_next, count):
    """Phase 2: force and moment of every sphere from its pairs, in the serial pass's order:
    first the pairs where it is the second sphere (list order), then the sum of its own row
    added at once (so that both passes give the same bits)."""
    n = start.shape[0] - 1
    for k in nb.prange(n):
        r = radius[k]
        fx = fy = fz = 0.0
        mx = my = mz = 0.0
        z = 0
        for q in range(incoming_start[k], incoming_start[k + 1]):   # k is second: +F
            p = incoming[q]
            fx += pair_force[p, 0]
            fy += pair_force[p, 1]
            fz += pair_force[p, 2]
            mx -= r * pair_turn[p, 0]
            my -= r * pair_turn[p, 1]
            mz -= r * pair_turn[p, 2]
            if normal_force[p] > 0.0:
                z += 1
        if start[k + 1] > start[k]:
            ox = oy = oz = 0.0
            px = py = pz = 0.0
            for p in range(start[k], start[k + 1]):       # k is the first sphere: -F
                ox -= pair_force[p, 0]
                oy -= pair_force[p, 1]
                oz -= pair_force[p, 2]
                px -= r * pair_turn[p, 0]
                py -= r * pair_turn[p, 1]
                pz -= r * pair_turn[p, 2]
                if normal_force[p] > 0.0:
                    z += 1
            fx += ox
            fy += oy
            fz += oz
            mx += px
            my += py
            mz += pz
        force[k, 0] = fx
        force[k, 1] = fy
        force[k, 2] = fz
        moment[k, 0] = mx
        moment[k, 1] = my
        moment[k, 2] = mz
        if count:
            count_next[k] = z


@nb.njit(cache=True)
def reduce_chunk_stats(chunk_stats, stress_sum):
    """Sum the chunks' stress in chunk order; returns (contacts, sliding, worst)."""
    n_c = 0
    n_s = 0
    worst = 0.0
    for c in range(chunk_stats.shape[0]):
        stress_sum[0, 0] += chunk_stats[c, 0]
        stress_sum[0, 1] += chunk_stats[c, 1]
        stress_sum[0, 2] += chunk_stats[c, 2]
        stress_sum[1, 0] += chunk_stats[c, 3]
        stress_sum[1, 1] += chunk_stats[c, 4]
        stress_sum[1, 2] += chunk_stats[c, 5]
        stress_sum[2, 0] += chunk_stats[c, 6]
        stress_sum[2, 1] += chunk_stats[c, 7]
        stress_sum[2, 2] += chunk_stats[c, 8]
        n_c += int(chunk_stats[c, 9])
        n_s += int(chunk_stats[c, 10])
        worst = max(worst, chunk_stats[c, 11])
    return n_c, n_s, worst
