"""Position Based Fluids kernels (Macklin & Mueller 2013), compiled with numba.

This is the one place in pour_gym where speed tricks are allowed. They are:

* helpers are compiled with ``_nrt=False``: they never allocate, and without numba's reference
  counting a call with array arguments costs ~3 ns instead of ~50 ns (measured);
* all substeps of one control step run inside a single compiled call (the container poses of
  every substep are passed in), so Python is entered once per control step;
* the pairs of neighbours are found once per substep and each pair is kept once (not once per
  particle): the solver's sums are symmetric or antisymmetric in a pair, so its kernel terms
  are computed once and applied to both particles, and the gradient and artificial pressure of
  an iteration's first sum are kept for its second (about 2x on the iterations). The
  pairs come from a dense cell grid over the particles' bounding box, with the positions
  copied in cell order so the 9 columns of 3 cells around a particle are 9 contiguous runs,
  of which only those later in the order are scanned (3x faster than a per-particle list,
  measured); when a droplet far away makes the box too large, from a hashed cell list
  (bounded memory), halved;
* containers are analytic: a particle is tested against the wall cross-section of a surface of
  revolution in the container's own frame, never against a mesh;
* walls take part in the density constraint and in viscosity through the closed-form integral
  of the poly6 kernel over a half-space, so no boundary particles are needed.

Units are SI (m, s, m/s). Particles carry unit mass; densities are number densities (1/m^3).

Containers are indexed 0 (bottle, moving) and 1 (cup, static). Their packed description:

* ``prof_z[c, k], prof_r[c, k]`` for ``k < nprof[c]``: inner profile nodes in the container frame;
* ``segs[c, s, :]`` ``(rho0, z0, rho1, z1)``, ``segn[c, s, :]`` outward normal, ``segk[c, s]`` kind
  (0 inner, 1 rim, 2 outer) for ``s < nseg[c]``;
* ``scal[c, :] = (wall_thickness, floor_z, rim_z, max_outer_radius, min_cos_slope)``.

Poses ``Rs[k, c]`` (3x3, container to world) and ``ts[k, c]`` (origin) for k = 0..K: k = 0 is the
pose at the start of the control step, k the pose at the end of substep k.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

REGION_BOTTLE, REGION_FLIGHT, REGION_CUP, REGION_SPILLED = 0, 1, 2, 3
MAX_NEIGHBOURS = 64
_NO_WALL = -1
_TABLE = 2


@njit(cache=True, _nrt=False)
def _interp(z, zs, rs, c, n):
    # Row c of the profile tables; indexed in place (slicing rows costs reference counting).
    if z <= zs[c, 0]:
        return rs[c, 0]
    if z >= zs[c, n - 1]:
        return rs[c, n - 1]
    for k in range(n - 1):
        if z <= zs[c, k + 1]:
            t = (z - zs[c, k]) / (zs[c, k + 1] - zs[c, k])
            return rs[c, k] + t * (rs[c, k + 1] - rs[c, k])
    return rs[c, n - 1]


@njit(cache=True, _nrt=False)
def _in_cavity(rho, z, c, prof_z, prof_r, nprof, scal):
    if z < scal[c, 1] or z > scal[c, 2]:
        return False
    return rho <= _interp(z, prof_z, prof_r, c, nprof[c])


@njit(cache=True, _nrt=False)
def _in_body(rho, z, c, prof_z, prof_r, nprof, scal):
    # Inside the outer skin (cavity included), below the rim.
    if z < 0.0 or z > scal[c, 2]:
        return False
    zc = max(z, scal[c, 1])
    return rho <= _interp(zc, prof_z, prof_r, c, nprof[c]) + scal[c, 0]


@njit(cache=True, _nrt=False)
def _closest(rho, z, c, segs, segn, segk, nseg, mode):
    """Closest wall point in (rho, z). mode 0: inner skin, 1: rim and outer skin, 2: all."""
    best = 1e30
    qr = 0.0
    qz = 0.0
    nr = 1.0
    nz = 0.0
    for s in range(nseg[c]):
        k = segk[c, s]
        if mode == 0 and k != 0:
            continue
        if mode == 1 and k == 0:
            continue
        ar = segs[c, s, 0]
        az = segs[c, s, 1]
        dr = segs[c, s, 2] - ar
        dz = segs[c, s, 3] - az
        t = ((rho - ar) * dr + (z - az) * dz) / (dr * dr + dz * dz)
        t = min(1.0, max(0.0, t))
        cr = ar + t * dr
        cz = az + t * dz
        d2 = (rho - cr) ** 2 + (z - cz) ** 2
        if d2 < best:
            best = d2
            qr = cr
            qz = cz
            nr = segn[c, s, 0]
            nz = segn[c, s, 1]
    return math.sqrt(best), qr, qz, nr, nz


@njit(cache=True, _nrt=False)
def _side(px, py, pz, c, R, t, prof_z, prof_r, nprof, scal):
    """Which side of container c a point is on: 0 cavity, 1 beside (below rim, outside), 2 other."""
    dx = px - t[c, 0]
    dy = py - t[c, 1]
    dz = pz - t[c, 2]
    lx = R[c, 0, 0] * dx + R[c, 1, 0] * dy + R[c, 2, 0] * dz
    ly = R[c, 0, 1] * dx + R[c, 1, 1] * dy + R[c, 2, 1] * dz
    lz = R[c, 0, 2] * dx + R[c, 1, 2] * dy + R[c, 2, 2] * dz
    rho = math.sqrt(lx * lx + ly * ly)
    if _in_cavity(rho, lz, c, prof_z, prof_r, nprof, scal):
        return 0
    if lz < scal[c, 2] and not _in_body(rho, lz, c, prof_z, prof_r, nprof, scal):
        return 1
    return 2


@njit(cache=True, _nrt=False)
def _collide(p, i, c, mode, R, t, rp, prof_z, prof_r, nprof, scal, segs, segn, segk, nseg, out):
    """Project particle i out of container c's wall; the particle keeps its side.

    Writes into ``out``: (distance to the wall after projection, normal x, y, z) when the wall is
    within reach, else distance 1e30. Returns True when the particle was moved.
    """
    out[0] = 1e30
    dx = p[i, 0] - t[c, 0]
    dy = p[i, 1] - t[c, 1]
    dz = p[i, 2] - t[c, 2]
    lx = R[c, 0, 0] * dx + R[c, 1, 0] * dy + R[c, 2, 0] * dz
    ly = R[c, 0, 1] * dx + R[c, 1, 1] * dy + R[c, 2, 1] * dz
    lz = R[c, 0, 2] * dx + R[c, 1, 2] * dy + R[c, 2, 2] * dz
    rho = math.sqrt(lx * lx + ly * ly)
    rim = scal[c, 2]
    reach = 2.5 * rp
    if mode == 0 and lz > rim:
        mode = 2  # left through the opening: from now on the wall is seen from outside
    if mode != 0 and (rho > scal[c, 3] + reach or lz < -reach or lz > rim + reach):
        return False
    if mode == 0:
        inside_ok = _in_cavity(rho, lz, c, prof_z, prof_r, nprof, scal)
        if inside_ok and lz - scal[c, 1] > reach:
            # Deep inside: the radial clearance bounds the wall distance from above by at most
            # 1/cos of the steepest profile slope (scal[c, 4]); far enough means untouched.
            clear = _interp(lz, prof_z, prof_r, c, nprof[c]) - rho
            if clear * scal[c, 4] > reach:
                return False
        d, qr, qz, nr, nz = _closest(rho, lz, c, segs, segn, segk, nseg, 0)
    elif mode == 1:
        inside_ok = not _in_body(rho, lz, c, prof_z, prof_r, nprof, scal)
        d, qr, qz, nr, nz = _closest(rho, lz, c, segs, segn, segk, nseg, 1)
    else:
        in_wall = _in_body(rho, lz, c, prof_z, prof_r, nprof, scal) and not _in_cavity(
            rho, lz, c, prof_z, prof_r, nprof, scal
        )
        inside_ok = not in_wall
        d, qr, qz, nr, nz = _closest(rho, lz, c, segs, segn, segk, nseg, 2)
    moved = False
    if inside_ok and d > 1e-9:
        # Normal from the closest point: exact for the side of the wall the particle is on.
        nr = (rho - qr) / d
        nz = (lz - qz) / d
    if (not inside_ok) or d < rp:
        rho_new = qr + nr * rp
        z_new = qz + nz * rp
        moved = True
        d = rp
    else:
        rho_new = rho
        z_new = lz
    if rho > 1e-12:
        ex = lx / rho
        ey = ly / rho
    else:
        ex = 1.0
        ey = 0.0
    if moved:
        nlx = rho_new * ex
        nly = rho_new * ey
        p[i, 0] = R[c, 0, 0] * nlx + R[c, 0, 1] * nly + R[c, 0, 2] * z_new + t[c, 0]
        p[i, 1] = R[c, 1, 0] * nlx + R[c, 1, 1] * nly + R[c, 1, 2] * z_new + t[c, 1]
        p[i, 2] = R[c, 2, 0] * nlx + R[c, 2, 1] * nly + R[c, 2, 2] * z_new + t[c, 2]
    if d < reach:
        out[0] = d
        wx = nr * ex
        wy = nr * ey
        out[1] = R[c, 0, 0] * wx + R[c, 0, 1] * wy + R[c, 0, 2] * nz
        out[2] = R[c, 1, 0] * wx + R[c, 1, 1] * wy + R[c, 1, 2] * nz
        out[3] = R[c, 2, 0] * wx + R[c, 2, 1] * wy + R[c, 2, 2] * nz
    return moved


@njit(cache=True, _nrt=False)
def _far(p, i, c, mode, R, t, reach, prof_z, prof_r, nprof, scal):
    """True when container c's wall is surely beyond ``reach`` of particle i: the early exits of
    :func:`_collide`, with ``reach`` given (so a particle found farther than its reach plus a
    margin stays out of reach while it moves less than the margin)."""
    dx = p[i, 0] - t[c, 0]
    dy = p[i, 1] - t[c, 1]
    dz = p[i, 2] - t[c, 2]
    lx = R[c, 0, 0] * dx + R[c, 1, 0] * dy + R[c, 2, 0] * dz
    ly = R[c, 0, 1] * dx + R[c, 1, 1] * dy + R[c, 2, 1] * dz
    lz = R[c, 0, 2] * dx + R[c, 1, 2] * dy + R[c, 2, 2] * dz
    rho = math.sqrt(lx * lx + ly * ly)
    rim = scal[c, 2]
    if mode == 0 and lz > rim:
        mode = 2
    if mode != 0:
        return rho > scal[c, 3] + reach or lz < -reach or lz > rim + reach
    if not _in_cavity(rho, lz, c, prof_z, prof_r, nprof, scal) or lz - scal[c, 1] <= reach:
        return False
    return (_interp(lz, prof_z, prof_r, c, nprof[c]) - rho) * scal[c, 4] > reach


@njit(cache=True, _nrt=False)
def _poly6_slab(u, h2):
    # Antiderivative of (h^2 - u^2)^4, expanded.
    u2 = u * u
    return (
        u * (h2**4 - 4.0 / 3.0 * h2**3 * u2 + 6.0 / 5.0 * h2**2 * u2**2 - 4.0 / 7.0 * h2 * u2**3)
        + u**9 / 9.0
    )


@njit(cache=True, _nrt=False)
def _wall_density(d, h):
    """Poly6 kernel integrated over the half-space beyond a plane at distance d (fraction of 1)."""
    if d >= h:
        return 0.0, 0.0
    dd = max(d, -h)
    h2 = h * h
    c = 315.0 / (256.0 * h**9)
    val = c * (_poly6_slab(h, h2) - _poly6_slab(dd, h2))
    dval = -c * (h2 - dd * dd) ** 4
    return val, dval


@njit(cache=True, _nrt=False)
def _collide_all(
    p, i, side, R, t, rp, prof_z, prof_r, nprof, scal, segs, segn, segk, nseg, wd, wn, wid, tmp
):
    wd[i] = 1e30
    wid[i] = _NO_WALL
    for c in range(2):
        # A projection onto one face can land too close to the next one at a corner (floor and
        # side wall); repeating it settles the particle in the corner.
        for _ in range(3):
            if not _collide(
                p,
                i,
                c,
                side[i, c],
                R,
                t,
                rp,
                prof_z,
                prof_r,
                nprof,
                scal,
                segs,
                segn,
                segk,
                nseg,
                tmp,
            ):
                break
        if tmp[0] < wd[i]:
            wd[i] = tmp[0]
            wn[i, 0] = tmp[1]
            wn[i, 1] = tmp[2]
            wn[i, 2] = tmp[3]
            wid[i] = c
    # Table top at z = 0.
    if p[i, 2] < rp:
        p[i, 2] = rp
    dt_ = p[i, 2]
    if dt_ < wd[i]:
        wd[i] = dt_
        wn[i, 0] = 0.0
        wn[i, 1] = 0.0
        wn[i, 2] = 1.0
        wid[i] = _TABLE


@njit(cache=True, _nrt=False)
def _collide_table(p, i, rp, wd, wn, wid):
    """What :func:`_collide_all` does for a particle out of reach of both containers."""
    wd[i] = 1e30
    wid[i] = _NO_WALL
    if p[i, 2] < rp:
        p[i, 2] = rp
    if p[i, 2] < wd[i]:
        wd[i] = p[i, 2]
        wn[i, 0] = 0.0
        wn[i, 1] = 0.0
        wn[i, 2] = 1.0
        wid[i] = _TABLE


@njit(cache=True, _nrt=False)
def _hash(ix, iy, iz, mask):
    return ((ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791)) & mask


@njit(cache=True, _nrt=False)
def _cell_code(ix, iy, iz):
    # Exact cell identity (21 bits per axis), so hash-bucket collisions are filtered out.
    return ((ix + 1048576) << 42) | ((iy + 1048576) << 21) | (iz + 1048576)


@njit(cache=True)
def _bucket(keys, act_idx, n_act, start, cell_items):
    """Counting sort of the active particles by cell: ``start`` (zeroed, one more entry than
    cells) gets each cell's first slot, ``cell_items[slot]`` the particle index, stable in
    particle order within a cell."""
    for a in range(n_act):
        start[keys[a] + 1] += 1
    for c in range(start.shape[0] - 1):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    for a in range(n_act):
        c = keys[a]
        cell_items[fill[c]] = act_idx[a]
        fill[c] += 1


@njit(cache=True)
def _build_neighbours_hashed(
    p, act_idx, n_act, h, table_size, nb, nbc, cell_start, cell_items, keys, codes
):
    mask = table_size - 1
    inv = 1.0 / h
    cell_start[:] = 0
    for a in range(n_act):
        i = act_idx[a]
        ix = int(math.floor(p[i, 0] * inv))
        iy = int(math.floor(p[i, 1] * inv))
        iz = int(math.floor(p[i, 2] * inv))
        keys[a] = _hash(ix, iy, iz, mask)
        codes[i] = _cell_code(ix, iy, iz)
    _bucket(keys, act_idx, n_act, cell_start, cell_items)
    h2 = h * h
    cap = nb.shape[1]
    for a in range(n_act):
        i = act_idx[a]
        cx = int(math.floor(p[i, 0] * inv))
        cy = int(math.floor(p[i, 1] * inv))
        cz = int(math.floor(p[i, 2] * inv))
        cnt = 0
        pix = p[i, 0]
        piy = p[i, 1]
        piz = p[i, 2]
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                for oz in range(-1, 2):
                    k = _hash(cx + ox, cy + oy, cz + oz, mask)
                    want = _cell_code(cx + ox, cy + oy, cz + oz)
                    for m in range(cell_start[k], cell_start[k + 1]):
                        j = cell_items[m]
                        if j == i or codes[j] != want:
                            continue
                        dx = pix - p[j, 0]
                        dy = piy - p[j, 1]
                        dz = piz - p[j, 2]
                        if dx * dx + dy * dy + dz * dz < h2 and cnt < cap:
                            nb[i, cnt] = j
                            cnt += 1
        nbc[i] = cnt


#: Largest dense cell grid per active particle before the hashed cell list takes over.
_GRID_CELLS_PER_PARTICLE = 64


@njit(cache=True, _nrt=False)
def _pair(p, i, j):
    """Separation of particles i and j, p_i - p_j (m), and its squared length."""
    dx = p[i, 0] - p[j, 0]
    dy = p[i, 1] - p[j, 1]
    dz = p[i, 2] - p[j, 2]
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


@njit(cache=True, _nrt=False)
def _scatter(acc, i, j, x, y, z):
    """A pair's antisymmetric term: (x, y, z) onto particle i, its opposite onto j."""
    acc[i, 0] += x
    acc[i, 1] += y
    acc[i, 2] += z
    acc[j, 0] -= x
    acc[j, 1] -= y
    acc[j, 2] -= z


@njit(cache=True, _nrt=False)
def _half_pairs(act_idx, n_act, nb, nbc, pi, pj):
    """Each pair of a full neighbour table (``nb``/``nbc``) once, (i, j) with i < j, into
    ``pi``/``pj``; returns their count."""
    q = 0
    for a in range(n_act):
        i = act_idx[a]
        for m in range(nbc[i]):
            j = nb[i, m]
            if j > i:
                pi[q] = i
                pj[q] = j
                q += 1
    return q


@njit(cache=True)
def _build_pairs(
    p, act_idx, n_act, h, table_size, nb, nbc, cell_start, cell_items, keys, codes, pi, pj
):
    """Every pair of active particles closer than ``h``, once, into ``pi``/``pj``; returns their
    count.

    The solver's sums are symmetric in a pair (the density, the gradient norm) or antisymmetric
    (the gradient, the position correction, the viscous exchange), so each pair's kernel terms
    are computed once and applied to both particles: half the distance tests here and half the
    kernel evaluations in the iterations. On the dense grid (see the module docstring) the
    positions are in cell order, so a particle's partners later in that order are the rest of
    its own column of cells and the whole of the columns after it: the columns before it are
    not scanned. With a droplet far away the hashed cell list's neighbour table is halved
    instead (the same pairs). At most ``nb.shape[1]`` partners later in the order per particle.
    """
    if n_act == 0:
        return 0
    inv = 1.0 / h
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    for d in range(3):
        lo[d] = 1 << 62
        hi[d] = -(1 << 62)
    for a in range(n_act):
        i = act_idx[a]
        for d in range(3):
            c = int(math.floor(p[i, d] * inv))
            lo[d] = min(lo[d], c)
            hi[d] = max(hi[d], c)
    nx = hi[0] - lo[0] + 1
    ny = hi[1] - lo[1] + 1
    nz = hi[2] - lo[2] + 1
    if nx * ny * nz > max(_GRID_CELLS_PER_PARTICLE * n_act, 1 << 18):
        _build_neighbours_hashed(
            p, act_idx, n_act, h, table_size, nb, nbc, cell_start, cell_items, keys, codes
        )
        return _half_pairs(act_idx, n_act, nb, nbc, pi, pj)
    ncell = nx * ny * nz
    start = np.zeros(ncell + 1, np.int64)
    for a in range(n_act):
        i = act_idx[a]
        ix = int(math.floor(p[i, 0] * inv)) - lo[0]
        iy = int(math.floor(p[i, 1] * inv)) - lo[1]
        iz = int(math.floor(p[i, 2] * inv)) - lo[2]
        keys[a] = (ix * ny + iy) * nz + iz
    _bucket(keys, act_idx, n_act, start, cell_items)
    sp = np.empty((n_act, 3))
    for m in range(n_act):
        j = cell_items[m]
        sp[m, 0] = p[j, 0]
        sp[m, 1] = p[j, 1]
        sp[m, 2] = p[j, 2]
    h2 = h * h
    cap = nb.shape[1]
    q = 0
    for s in range(n_act):
        i = cell_items[s]
        pix = sp[s, 0]
        piy = sp[s, 1]
        piz = sp[s, 2]
        cx = int(math.floor(pix * inv)) - lo[0]
        cy = int(math.floor(piy * inv)) - lo[1]
        cz = int(math.floor(piz * inv)) - lo[2]
        own = cx * ny + cy
        z0 = max(cz - 1, 0)
        z1 = min(cz + 1, nz - 1)
        cnt = 0
        for ox in range(-1, 2):
            x = cx + ox
            if x < 0 or x >= nx:
                continue
            for oy in range(-1, 2):
                y = cy + oy
                if y < 0 or y >= ny or x * ny + y < own:
                    continue
                col = (x * ny + y) * nz
                m0 = start[col + z0]
                if x * ny + y == own:
                    m0 = s + 1
                for m in range(m0, start[col + z1 + 1]):
                    dx = pix - sp[m, 0]
                    dy = piy - sp[m, 1]
                    dz = piz - sp[m, 2]
                    if dx * dx + dy * dy + dz * dz < h2 and cnt < cap:
                        pi[q] = i
                        pj[q] = cell_items[m]
                        q += 1
                        cnt += 1
    return q


@njit(cache=True, _nrt=False)
def _classify(x, active, region, Rs, ts, prof_z, prof_r, nprof, scal, rp, domain):
    for i in range(x.shape[0]):
        if not active[i]:
            region[i] = REGION_SPILLED
            continue
        px = x[i, 0]
        py = x[i, 1]
        pz = x[i, 2]
        r = REGION_FLIGHT
        for c in range(2):
            dx = px - ts[c, 0]
            dy = py - ts[c, 1]
            dz = pz - ts[c, 2]
            lx = Rs[c, 0, 0] * dx + Rs[c, 1, 0] * dy + Rs[c, 2, 0] * dz
            ly = Rs[c, 0, 1] * dx + Rs[c, 1, 1] * dy + Rs[c, 2, 1] * dz
            lz = Rs[c, 0, 2] * dx + Rs[c, 1, 2] * dy + Rs[c, 2, 2] * dz
            if _in_cavity(math.sqrt(lx * lx + ly * ly), lz, c, prof_z, prof_r, nprof, scal):
                r = REGION_BOTTLE if c == 0 else REGION_CUP
                break
        if r == REGION_FLIGHT:
            # Resting on the table outside the cup, or gone from the scene: spilled for good.
            far = abs(px) > domain or abs(py) > domain or pz > domain
            if pz < 1.5 * rp or far:
                r = REGION_SPILLED
                active[i] = False
        region[i] = r


@njit(cache=True)
def advance(
    x,
    v,
    active,
    region,
    Rs,
    ts,
    dt,
    gravity,
    h,
    spacing,
    rho0,
    eps,
    iters,
    visc,
    vmax,
    domain,
    cmin,
    scorr_k,
    omega,
    wall_w,
    wall_visc,
    skip_margin,
    prof_z,
    prof_r,
    nprof,
    scal,
    segs,
    segn,
    segk,
    nseg,
    p,
    nb,
    nbc,
    side,
    wd,
    wn,
    wid,
    lam,
    dp,
):
    """Advance the liquid through ``Rs.shape[0] - 1`` substeps of length ``dt``.

    Args:
        x, v: (N, 3) positions (m) and velocities (m/s), updated in place.
        active: (N,) False for frozen (spilled) particles.
        region: (N,) region code per particle, written after every substep.
        Rs, ts: container poses per substep, see the module docstring.
        dt: substep, s. gravity: (3,) m/s^2. h: kernel radius, m. spacing: rest spacing, m.
        rho0: rest number density of the lattice, 1/m^3. eps: constraint relaxation.
        iters: solver iterations per substep. visc: XSPH/wall viscosity fraction per substep.
        skip_margin: margin of the wall-test skip, particle radii (0: no skip).
        vmax: speed limit, m/s. domain: half-size of the scene box, m.
        The remaining arrays are scratch space sized by the caller.
    """
    n = x.shape[0]
    rp = 0.5 * spacing
    h2 = h * h
    poly6 = 315.0 / (64.0 * math.pi * h**9)
    spiky = -45.0 / (math.pi * h**6)
    inv_wq = 1.0 / (h2 - (0.2 * h) ** 2) ** 3
    val_rp, _ = _wall_density(rp, h)
    act_idx = np.empty(n, np.int64)
    tmp = np.empty(4)
    table_size = 1
    while table_size < 2 * n:
        table_size *= 2
    cell_start = np.zeros(table_size + 1, np.int64)
    cell_items = np.empty(n, np.int64)
    keys = np.empty(n, np.int64)
    codes = np.empty(n, np.int64)
    far = np.zeros(n, np.bool_)
    p0 = np.empty((n, 3))
    # Each neighbour pair once (see _half_pairs) and its kernel terms within an iteration.
    max_pairs = n * nb.shape[1]
    pi = np.empty(max_pairs, np.int64)
    pj = np.empty(max_pairs, np.int64)
    pw = np.empty(max_pairs)
    pgx = np.empty(max_pairs)
    pgy = np.empty(max_pairs)
    pgz = np.empty(max_pairs)
    rho_acc = np.empty(n)
    g_acc = np.empty((n, 3))
    g2_acc = np.empty(n)
    wall_dval = np.empty(n)  # the wall's density gradient of an iteration, used twice
    far_margin = skip_margin * rp
    far_margin2 = far_margin * far_margin
    far_reach = 2.5 * rp + far_margin  # _collide's reach plus the margin
    n_steps = Rs.shape[0] - 1
    for k in range(n_steps):
        R0 = Rs[k]
        t0 = ts[k]
        R1 = Rs[k + 1]
        t1 = ts[k + 1]
        n_act = 0
        for i in range(n):
            if active[i]:
                act_idx[n_act] = i
                n_act += 1
        # Predict.
        for a in range(n_act):
            i = act_idx[a]
            for d in range(3):
                v[i, d] += gravity[d] * dt
            sp = math.sqrt(v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
            if sp > vmax:
                s = vmax / sp
                v[i, 0] *= s
                v[i, 1] *= s
                v[i, 2] *= s
            for c in range(2):
                side[i, c] = _side(
                    x[i, 0], x[i, 1], x[i, 2], c, R0, t0, prof_z, prof_r, nprof, scal
                )
            for d in range(3):
                p[i, d] = x[i, d] + v[i, d] * dt
        for a in range(n_act):
            i = act_idx[a]
            _collide_all(
                p,
                i,
                side,
                R1,
                t1,
                rp,
                prof_z,
                prof_r,
                nprof,
                scal,
                segs,
                segn,
                segk,
                nseg,
                wd,
                wn,
                wid,
                tmp,
            )
            # Particles out of reach of both walls by a margin skip the iterations' wall tests
            # while they move less than the margin (the tests' outcome is then known).
            far[i] = _far(p, i, 0, side[i, 0], R1, t1, far_reach, prof_z, prof_r, nprof, scal) and (
                _far(p, i, 1, side[i, 1], R1, t1, far_reach, prof_z, prof_r, nprof, scal)
            )
            if far[i]:
                p0[i, 0] = p[i, 0]
                p0[i, 1] = p[i, 1]
                p0[i, 2] = p[i, 2]
        n_pairs = _build_pairs(
            p, act_idx, n_act, h, table_size, nb, nbc, cell_start, cell_items, keys, codes, pi, pj
        )
        # Density constraint iterations, over each neighbour pair once: a pair's kernel terms
        # are the same for both particles (its gradient with the opposite sign), and the
        # gradient and s_corr of the first sum are kept for the second (positions move only
        # after both).
        for _it in range(iters):
            for a in range(n_act):
                i = act_idx[a]
                rho_acc[i] = poly6 * h2**3
                g_acc[i, 0] = 0.0
                g_acc[i, 1] = 0.0
                g_acc[i, 2] = 0.0
                g2_acc[i] = 0.0
            for q in range(n_pairs):
                i = pi[q]
                j = pj[q]
                dx, dy, dz, r2 = _pair(p, i, j)
                wx = 0.0
                wy = 0.0
                wz = 0.0
                sc = 0.0
                if r2 < h2:
                    wpoly = poly6 * (h2 - r2) ** 3
                    rho_acc[i] += wpoly
                    rho_acc[j] += wpoly
                    if r2 >= 1e-24:
                        r = math.sqrt(r2)
                        w = spiky * (h - r) ** 2 / r / rho0
                        wx = w * dx
                        wy = w * dy
                        wz = w * dz
                        _scatter(g_acc, i, j, wx, wy, wz)
                        g2 = w * w * r2
                        g2_acc[i] += g2
                        g2_acc[j] += g2
                        # Artificial pressure (Macklin & Mueller's s_corr) keeps neighbours
                        # from clumping where the constraint pulls.
                        wr = (h2 - r2) ** 3 * inv_wq
                        sc = -scorr_k * wr * wr * wr * wr
                pw[q] = sc
                pgx[q] = wx
                pgy[q] = wy
                pgz[q] = wz
            for a in range(n_act):
                i = act_idx[a]
                rho = rho_acc[i]
                gx = g_acc[i, 0]
                gy = g_acc[i, 1]
                gz = g_acc[i, 2]
                dp[i, 0] = 0.0
                dp[i, 1] = 0.0
                dp[i, 2] = 0.0
                if wd[i] < h:
                    val, dval = _wall_density(wd[i], h)
                    val *= wall_w
                    dval *= wall_w
                    wall_dval[i] = dval
                    rho += rho0 * val
                    # d(rho_wall)/dp = dval * n; its constraint gradient joins the particle's own.
                    gx += dval * wn[i, 0]
                    gy += dval * wn[i, 1]
                    gz += dval * wn[i, 2]
                C = rho / rho0 - 1.0
                if C < cmin:
                    C = cmin  # bounded pull at the free surface (cohesion), none below cmin
                lam[i] = -C / (g2_acc[i] + gx * gx + gy * gy + gz * gz + eps)
            for q in range(n_pairs):
                i = pi[q]
                j = pj[q]
                c = lam[i] + lam[j] + pw[q]
                _scatter(dp, i, j, c * pgx[q], c * pgy[q], c * pgz[q])
            for a in range(n_act):
                i = act_idx[a]
                if wd[i] < h:
                    li = lam[i] * wall_dval[i]
                    dp[i, 0] += li * wn[i, 0]
                    dp[i, 1] += li * wn[i, 1]
                    dp[i, 2] += li * wn[i, 2]
                p[i, 0] += omega * dp[i, 0]
                p[i, 1] += omega * dp[i, 1]
                p[i, 2] += omega * dp[i, 2]
                if far[i]:
                    ex = p[i, 0] - p0[i, 0]
                    ey = p[i, 1] - p0[i, 1]
                    ez = p[i, 2] - p0[i, 2]
                    if ex * ex + ey * ey + ez * ez < far_margin2:
                        _collide_table(p, i, rp, wd, wn, wid)
                        continue
                _collide_all(
                    p,
                    i,
                    side,
                    R1,
                    t1,
                    rp,
                    prof_z,
                    prof_r,
                    nprof,
                    scal,
                    segs,
                    segn,
                    segk,
                    nseg,
                    wd,
                    wn,
                    wid,
                    tmp,
                )
        # Velocity from positions.
        inv_dt = 1.0 / dt
        for a in range(n_act):
            i = act_idx[a]
            for d in range(3):
                dp[i, d] = (p[i, d] - x[i, d]) * inv_dt
            g_acc[i, 0] = 0.0
            g_acc[i, 1] = 0.0
            g_acc[i, 2] = 0.0
        # Viscosity: XSPH smoothing among neighbours (each pair once, equal and opposite), and
        # the same coupling to the wall's velocity.
        for q in range(n_pairs):
            i = pi[q]
            j = pj[q]
            _, _, _, r2 = _pair(p, i, j)
            if r2 >= h2:
                continue
            w = poly6 * (h2 - r2) ** 3 / rho0
            _scatter(
                g_acc,
                i,
                j,
                w * (dp[j, 0] - dp[i, 0]),
                w * (dp[j, 1] - dp[i, 1]),
                w * (dp[j, 2] - dp[i, 2]),
            )
        for a in range(n_act):
            i = act_idx[a]
            ax = g_acc[i, 0]
            ay = g_acc[i, 1]
            az = g_acc[i, 2]
            vw0 = 0.0
            vw1 = 0.0
            vw2 = 0.0
            if wid[i] != _NO_WALL and wd[i] < h:
                val, _ = _wall_density(wd[i], h)
                if wid[i] == 0:
                    # Velocity of the bottle's material point under the particle.
                    qx = p[i, 0] - t1[0, 0]
                    qy = p[i, 1] - t1[0, 1]
                    qz = p[i, 2] - t1[0, 2]
                    lx = R1[0, 0, 0] * qx + R1[0, 1, 0] * qy + R1[0, 2, 0] * qz
                    ly = R1[0, 0, 1] * qx + R1[0, 1, 1] * qy + R1[0, 2, 1] * qz
                    lz = R1[0, 0, 2] * qx + R1[0, 1, 2] * qy + R1[0, 2, 2] * qz
                    vw0 = (
                        p[i, 0]
                        - (R0[0, 0, 0] * lx + R0[0, 0, 1] * ly + R0[0, 0, 2] * lz + t0[0, 0])
                    ) * inv_dt
                    vw1 = (
                        p[i, 1]
                        - (R0[0, 1, 0] * lx + R0[0, 1, 1] * ly + R0[0, 1, 2] * lz + t0[0, 1])
                    ) * inv_dt
                    vw2 = (
                        p[i, 2]
                        - (R0[0, 2, 0] * lx + R0[0, 2, 1] * ly + R0[0, 2, 2] * lz + t0[0, 2])
                    ) * inv_dt
                # Wall shear, full at the first layer (d = rp) and fading with the kernel.
                fw = wall_visc * wall_w * val / val_rp
                vw0 = fw * (vw0 - dp[i, 0])
                vw1 = fw * (vw1 - dp[i, 1])
                vw2 = fw * (vw2 - dp[i, 2])
            v[i, 0] = dp[i, 0] + visc * ax + vw0
            v[i, 1] = dp[i, 1] + visc * ay + vw1
            v[i, 2] = dp[i, 2] + visc * az + vw2
        for a in range(n_act):
            i = act_idx[a]
            for d in range(3):
                if not math.isfinite(p[i, d]):
                    raise FloatingPointError("non-finite particle position")
                x[i, d] = p[i, d]
        _classify(x, active, region, R1, t1, prof_z, prof_r, nprof, scal, rp, domain)
        for i in range(n):
            if not active[i]:
                v[i, 0] = 0.0
                v[i, 1] = 0.0
                v[i, 2] = 0.0


@njit(cache=True)
def lattice_density(spacing, h):
    """Number density that the poly6 kernel gives on a cubic lattice, 1/m^3."""
    poly6 = 315.0 / (64.0 * math.pi * h**9)
    m = int(math.ceil(h / spacing)) + 1
    rho = 0.0
    h2 = h * h
    for a in range(-m, m + 1):
        for b in range(-m, m + 1):
            for c in range(-m, m + 1):
                r2 = (a * a + b * b + c * c) * spacing * spacing
                if r2 < h2:
                    rho += poly6 * (h2 - r2) ** 3
    return rho
