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
* the containers' description and poses are packed into one array each (``geo``, ``pose``),
  and a particle's nearest wall is one row of one array (``_W_D``, ``_W_ID``): a call passes
  every array argument as a struct of its ~10 fields, and the wall tests, called a few
  thousand times per solver iteration, took ~100 ns a particle with the eleven arrays they
  used to take; the small wall helpers are inlined (``inline='always'``) into the wall test,
  which is ``_nrt=False`` (inlining the wall test itself into :func:`advance`, which allocates,
  was 1.4x slower, measured);
* the solver works on the active particles copied in the pairs' order, a particle's pairs are
  contiguous with its partners later in the order, so its own sums stay in registers while
  its partners' shares go to memory; in the same order of additions as pair by pair, so
  the result is the same to the bit;
* the indices of the hot loops (pairs, candidates, wall segments) are unsigned: numba indexes
  a signed integer with a negative-index wraparound (a few instructions per access; 1.2x on
  the whole step, measured), and a candidate pair is written always and kept when close
  rather than branched on (a branch taken by ~1 candidate in 8 is mispredicted often);
* a substep's wall tests run in one call per pass over the particles (:func:`_sides`,
  :func:`_collide_predicted`, :func:`_collide_solver`), the wall test inlined into each:
  called once per particle from :func:`advance`, which numba would not inline it into, every
  call passed its seven arrays as ~60 values (1.1x on the whole step, measured);
* an iteration's kernel terms (the square root and the two divisions of each pair) are
  computed a block of pairs at a time by a loop with no branch (:func:`_pair_terms`), which the
  compiler turns into four pairs per instruction; the sums then run pair by pair as before
  (1.05x, measured). Both leave every result the same to the bit;
* walls take part in the density constraint and in viscosity through the closed-form integral
  of the poly6 kernel over a half-space, so no boundary particles are needed.

Units are SI (m, s, m/s). Particles carry unit mass; densities are number densities (1/m^3).

Containers are indexed 0 (bottle, moving) and 1 (cup, static). Row ``geo[c]`` describes
container c in its own frame (m; built by :func:`pack_geometry`):

* ``geo[c, 0:5] = (wall_thickness, floor_z, rim_z, max_outer_radius, min_cos_slope)``;
* ``geo[c, 5:9] = (nprof, nseg, kmax, smax)``: counts of profile nodes and wall segments, and
  the room for them in the row;
* from ``_G_HEAD``: the inner profile nodes' z (kmax entries), their radii (kmax), the wall
  segments ``(rho0, z0, rho1, z1)`` (4 x smax), their outward normals ``(n_rho, n_z)``
  (2 x smax) and kinds (0 inner, 1 rim, 2 outer; smax).

The cup's probe ``probe = (radius, z_low, z_high, count)`` (m, in the cup's frame) counts in
``probe[3]`` every query of the cup's geometry made at a point inside that cylinder (see
:func:`_probe_cup`): a call that leaves it at 0 computed the same, bit for bit, for every cup
inside the cylinder at the same pose (see :mod:`pour_gym.liquid.replay`).

Poses ``poses[k, c, :]`` for k = 0..K: the rotation (container to world, row-major 3x3) in
entries 0-8 and the origin (m) in 9-11; k = 0 is the pose at the start of the control step, k
the pose at the end of substep k. ``pose`` below is one such ``(2, 12)`` slice.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

REGION_BOTTLE, REGION_FLIGHT, REGION_CUP, REGION_SPILLED = 0, 1, 2, 3
MAX_NEIGHBOURS = 64
# Row length of the threads' own scratch and probe counts (float64): 128 bytes, so that no two
# threads' rows share a cache line (a shared line, written at every wall test, made the
# threads' wall tests slower than one thread's).
_PAD = 16
_NO_WALL = -1
_TABLE = 2
_G_WALL, _G_FLOOR, _G_RIM, _G_OUTER, _G_COS, _G_NPROF, _G_NSEG, _G_KMAX, _G_SMAX = range(9)
_G_HEAD = 9
# A particle's nearest wall, one row per particle (one array: see the calls' cost above):
# distance (m), outward normal (entries 1-3, world frame), which (0 bottle, 1 cup, _TABLE,
# _NO_WALL).
_W_D, _W_ID = 0, 4


def pack_geometry(prof_z, prof_r, nprof, scal, segs, segn, segk, nseg) -> np.ndarray:
    """The ``geo`` array (see the module docstring) from per-container tables.

    Args:
        prof_z, prof_r: (2, kmax) inner profile nodes, m; ``nprof`` (2,) of them are used.
        scal: (2, 5) wall thickness, floor z, rim z, max outer radius (m), min cos slope.
        segs: (2, smax, 4) wall segments (m); segn (2, smax, 2) outward normals; segk (2, smax)
            kinds; ``nseg`` (2,) of them are used.
    """
    kmax = prof_z.shape[1]
    smax = segs.shape[1]
    geo = np.zeros((2, _G_HEAD + 2 * kmax + 7 * smax))
    for c in range(2):
        geo[c, :5] = scal[c]
        geo[c, 5:9] = (nprof[c], nseg[c], kmax, smax)
        o = _G_HEAD
        for block in (prof_z[c], prof_r[c], segs[c].ravel(), segn[c].ravel(), segk[c]):
            geo[c, o : o + len(block)] = block
            o += len(block)
    return geo


def pack_poses(Rs, ts) -> np.ndarray:
    """``poses`` (see the module docstring) from rotations ``Rs[k, c]`` (3x3) and origins ``ts[k, c]``."""
    k = Rs.shape[0]
    return np.concatenate((Rs.reshape(k, 2, 9), ts.reshape(k, 2, 3)), axis=2)


@njit(cache=True, _nrt=False, inline="always")
def _to_local(x, y, z, pose, c):
    """World point (m) in container c's frame (``pose`` as in the module docstring)."""
    dx = x - pose[c, 9]
    dy = y - pose[c, 10]
    dz = z - pose[c, 11]
    lx = pose[c, 0] * dx + pose[c, 3] * dy + pose[c, 6] * dz
    ly = pose[c, 1] * dx + pose[c, 4] * dy + pose[c, 7] * dz
    lz = pose[c, 2] * dx + pose[c, 5] * dy + pose[c, 8] * dz
    return lx, ly, lz


@njit(cache=True, _nrt=False, inline="always")
def _probe_cup(lx, ly, lz, probe):
    """Count a query of the cup's geometry at (lx, ly, lz) (cup frame, m) inside the probe's
    cylinder.

    Every query of the cup (its side, wall test, far test, cavity) starts with the early exit
    "beyond the outer radius plus the reach, or below / above the body by the reach", so a
    query outside a cylinder that holds the cup's body grown by the largest reach has the same
    effect for any cup the cylinder holds (not in the cavity, wall out of reach, far; the side,
    1 or 2, may differ, but only the wall and far tests read it, and both exit early for
    either); a call whose every query is outside computes the same for all of them.
    """
    if lz >= probe[1] and lz <= probe[2] and lx * lx + ly * ly <= probe[0] * probe[0]:
        probe[3] += 1.0


@njit(cache=True, _nrt=False, inline="always")
def _interp(z, g, c):
    """Inner radius of container c at height z of its frame (m), linear between profile nodes."""
    # Row c indexed in place (slicing rows costs reference counting).
    # Unsigned offsets: numba indexes them without its negative-index wraparound.
    u1 = np.uint64(1)
    last = np.uint64(g[c, _G_NPROF]) - u1
    oz = np.uint64(_G_HEAD)
    orr = oz + np.uint64(g[c, _G_KMAX])
    if z <= g[c, oz]:
        return g[c, orr]
    if z >= g[c, oz + last]:
        return g[c, orr + last]
    for k in range(last):
        if z <= g[c, oz + k + u1]:
            t = (z - g[c, oz + k]) / (g[c, oz + k + u1] - g[c, oz + k])
            return g[c, orr + k] + t * (g[c, orr + k + u1] - g[c, orr + k])
    return g[c, orr + last]


@njit(cache=True, _nrt=False, inline="always")
def _in_cavity(rho, z, c, g):
    if z < g[c, _G_FLOOR] or z > g[c, _G_RIM]:
        return False
    return rho <= _interp(z, g, c)


@njit(cache=True, _nrt=False, inline="always")
def _in_body(rho, z, c, g):
    # Inside the outer skin (cavity included), below the rim.
    if z < 0.0 or z > g[c, _G_RIM]:
        return False
    zc = max(z, g[c, _G_FLOOR])
    return rho <= _interp(zc, g, c) + g[c, _G_WALL]


@njit(cache=True, _nrt=False, inline="always")
def _closest(rho, z, c, g, mode):
    """Closest wall point in (rho, z). mode 0: inner skin, 1: rim and outer skin, 2: all."""
    best = 1e30
    qr = 0.0
    qz = 0.0
    nr = 1.0
    nz = 0.0
    # Unsigned offsets: numba indexes them without its negative-index wraparound.
    u1 = np.uint64(1)
    u2 = np.uint64(2)
    u4 = np.uint64(4)
    smax = np.uint64(g[c, _G_SMAX])
    o_seg = np.uint64(_G_HEAD) + u2 * np.uint64(g[c, _G_KMAX])
    o_nrm = o_seg + u4 * smax
    o_kind = o_nrm + u2 * smax
    for s in range(np.uint64(g[c, _G_NSEG])):
        kind = g[c, o_kind + s]
        if mode == 0 and kind != 0.0:
            continue
        if mode == 1 and kind == 0.0:
            continue
        b = o_seg + u4 * s
        ar = g[c, b]
        az = g[c, b + u1]
        dr = g[c, b + u2] - ar
        dz = g[c, b + np.uint64(3)] - az
        # The clamped ends need no division (the same t as clamping the quotient).
        num = (rho - ar) * dr + (z - az) * dz
        den = dr * dr + dz * dz
        if num <= 0.0:
            t = 0.0
        elif num >= den:
            t = 1.0
        else:
            t = num / den
        cr = ar + t * dr
        cz = az + t * dz
        d2 = (rho - cr) ** 2 + (z - cz) ** 2
        if d2 < best:
            best = d2
            qr = cr
            qz = cz
            nr = g[c, o_nrm + u2 * s]
            nz = g[c, o_nrm + u2 * s + u1]
    return math.sqrt(best), qr, qz, nr, nz


@njit(cache=True, _nrt=False, inline="always")
def _side(px, py, pz, c, pose, g, probe):
    """Which side of container c a point is on: 0 cavity, 1 beside (below rim, outside), 2 other."""
    lx, ly, lz = _to_local(px, py, pz, pose, c)
    if c == 1:
        _probe_cup(lx, ly, lz, probe)
    rho = math.sqrt(lx * lx + ly * ly)
    if _in_cavity(rho, lz, c, g):
        return 0
    if lz < g[c, _G_RIM] and not _in_body(rho, lz, c, g):
        return 1
    return 2


@njit(cache=True, _nrt=False, inline="always")
def _collide(p, i, c, mode, pose, rp, g, out, probe):
    """Project particle i out of container c's wall; the particle keeps its side.

    Writes into ``out``: (distance to the wall after projection, normal x, y, z) when the wall is
    within reach, else distance 1e30. Returns True when the particle was moved.
    """
    out[0] = 1e30
    lx, ly, lz = _to_local(p[i, 0], p[i, 1], p[i, 2], pose, c)
    if c == 1:
        _probe_cup(lx, ly, lz, probe)
    rho = math.sqrt(lx * lx + ly * ly)
    rim = g[c, _G_RIM]
    reach = 2.5 * rp
    if mode == 0 and lz > rim:
        mode = 2  # left through the opening: from now on the wall is seen from outside
    if mode != 0 and (rho > g[c, _G_OUTER] + reach or lz < -reach or lz > rim + reach):
        return False
    if mode == 0:
        # _in_cavity, with the radius kept for the clearance below.
        inside_ok = False
        if lz >= g[c, _G_FLOOR] and lz <= rim:
            r_in = _interp(lz, g, c)
            inside_ok = rho <= r_in
        if inside_ok and lz - g[c, _G_FLOOR] > reach:
            # Deep inside: the radial clearance bounds the wall distance from above by at most
            # 1/cos of the steepest profile slope (_G_COS); far enough means untouched.
            clear = r_in - rho
            if clear * g[c, _G_COS] > reach:
                return False
        d, qr, qz, nr, nz = _closest(rho, lz, c, g, 0)
    elif mode == 1:
        inside_ok = not _in_body(rho, lz, c, g)
        d, qr, qz, nr, nz = _closest(rho, lz, c, g, 1)
    else:
        in_wall = _in_body(rho, lz, c, g) and not _in_cavity(rho, lz, c, g)
        inside_ok = not in_wall
        d, qr, qz, nr, nz = _closest(rho, lz, c, g, 2)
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
        p[i, 0] = pose[c, 0] * nlx + pose[c, 1] * nly + pose[c, 2] * z_new + pose[c, 9]
        p[i, 1] = pose[c, 3] * nlx + pose[c, 4] * nly + pose[c, 5] * z_new + pose[c, 10]
        p[i, 2] = pose[c, 6] * nlx + pose[c, 7] * nly + pose[c, 8] * z_new + pose[c, 11]
    if d < reach:
        out[0] = d
        wx = nr * ex
        wy = nr * ey
        out[1] = pose[c, 0] * wx + pose[c, 1] * wy + pose[c, 2] * nz
        out[2] = pose[c, 3] * wx + pose[c, 4] * wy + pose[c, 5] * nz
        out[3] = pose[c, 6] * wx + pose[c, 7] * wy + pose[c, 8] * nz
    return moved


@njit(cache=True, _nrt=False, inline="always")
def _far(p, i, c, mode, pose, reach, g, probe):
    """True when container c's wall is surely beyond ``reach`` of particle i: the early exits of
    :func:`_collide`, with ``reach`` given (so a particle found farther than its reach plus a
    margin stays out of reach while it moves less than the margin)."""
    lx, ly, lz = _to_local(p[i, 0], p[i, 1], p[i, 2], pose, c)
    if c == 1:
        _probe_cup(lx, ly, lz, probe)
    rho = math.sqrt(lx * lx + ly * ly)
    rim = g[c, _G_RIM]
    if mode == 0 and lz > rim:
        mode = 2
    if mode != 0:
        return rho > g[c, _G_OUTER] + reach or lz < -reach or lz > rim + reach
    if not _in_cavity(rho, lz, c, g) or lz - g[c, _G_FLOOR] <= reach:
        return False
    return (_interp(lz, g, c) - rho) * g[c, _G_COS] > reach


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


@njit(cache=True, _nrt=False, inline="always")
def _collide_all(p, i, side, pose, rp, g, wall, tmp, skip, probe):
    """Project particle i out of both containers' walls and the table top and record its nearest
    wall (distance, normal, which); the containers whose bit is set in ``skip`` are known to
    be out of reach (their test would change nothing)."""
    wall[i, _W_D] = 1e30
    wall[i, _W_ID] = _NO_WALL
    for c in range(2):
        if (skip >> c) & 1:
            continue
        # A projection onto one face can land too close to the next one at a corner (floor and
        # side wall); repeating it settles the particle in the corner.
        for _ in range(3):
            if not _collide(p, i, c, side[i, c], pose, rp, g, tmp, probe):
                break
        if tmp[0] < wall[i, _W_D]:
            wall[i, _W_D] = tmp[0]
            wall[i, 1] = tmp[1]
            wall[i, 2] = tmp[2]
            wall[i, 3] = tmp[3]
            wall[i, _W_ID] = c
    # Table top at z = 0.
    if p[i, 2] < rp:
        p[i, 2] = rp
    dt_ = p[i, 2]
    if dt_ < wall[i, _W_D]:
        wall[i, _W_D] = dt_
        wall[i, 1] = 0.0
        wall[i, 2] = 0.0
        wall[i, 3] = 1.0
        wall[i, _W_ID] = _TABLE


@njit(cache=True, _nrt=False, inline="always")
def _collide_table(p, i, rp, wall):
    """What :func:`_collide_all` does for a particle out of reach of both containers."""
    wall[i, _W_D] = 1e30
    wall[i, _W_ID] = _NO_WALL
    if p[i, 2] < rp:
        p[i, 2] = rp
    if p[i, 2] < wall[i, _W_D]:
        wall[i, _W_D] = p[i, 2]
        wall[i, 1] = 0.0
        wall[i, 2] = 0.0
        wall[i, 3] = 1.0
        wall[i, _W_ID] = _TABLE


@njit(cache=True, _nrt=False)
def _sides(x, act_idx, lo, hi, side, pose, g, probe):
    """:func:`_side` of the active particles ``act_idx[lo:hi]`` for both containers, into
    ``side``."""
    for a in range(lo, hi):
        i = act_idx[a]
        for c in range(2):
            side[i, c] = _side(x[i, 0], x[i, 1], x[i, 2], c, pose, g, probe)


@njit(cache=True, _nrt=False)
def _collide_predicted(p, act_idx, lo, hi, side, pose, rp, g, wall, tmp, far, p0, reach, probe):
    """The prediction's wall tests of the active particles ``act_idx[lo:hi]``: each projected
    out of the walls (:func:`_collide_all`), and ``far[i]`` given bit c when container c is
    beyond ``reach`` (then ``p0[i]`` keeps the position it was found at, see :func:`advance`)."""
    for a in range(lo, hi):
        i = act_idx[a]
        _collide_all(p, i, side, pose, rp, g, wall, tmp, 0, probe)
        far[i] = 0
        for c in range(2):
            if _far(p, i, c, side[i, c], pose, reach, g, probe):
                far[i] |= 1 << c
        if far[i]:
            p0[i, 0] = p[i, 0]
            p0[i, 1] = p[i, 1]
            p0[i, 2] = p[i, 2]


@njit(cache=True, _nrt=False)
def _predict_range(
    lo, hi, x, v, p, act_idx, gravity, dt, vmax, side, pose0, pose1, rp, g, wall, tmp, far, p0,
    reach, probe,
):  # fmt: skip
    """A substep's prediction of the active particles ``act_idx[lo:hi]``: velocity under
    gravity within ``vmax``, the predicted position ``p``, the containers' sides at the start
    pose (:func:`_sides`) and the wall tests at the end pose (:func:`_collide_predicted`).
    Each particle's result depends on its own state alone, so any split of the range gives
    the same bits."""
    for a in range(lo, hi):
        i = act_idx[a]
        for d in range(3):
            v[i, d] += gravity[d] * dt
        sp = math.sqrt(v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
        if sp > vmax:
            s = vmax / sp
            v[i, 0] *= s
            v[i, 1] *= s
            v[i, 2] *= s
        for d in range(3):
            p[i, d] = x[i, d] + v[i, d] * dt
    _sides(x, act_idx, lo, hi, side, pose0, g, probe)
    _collide_predicted(p, act_idx, lo, hi, side, pose1, rp, g, wall, tmp, far, p0, reach, probe)


@njit(cache=True, parallel=True)
def _predict_chunks(
    n_act, chunks, x, v, p, act_idx, gravity, dt, vmax, side, pose0, pose1, rp, g, wall, tmp4,
    far, p0, reach, probes,
):  # fmt: skip
    """:func:`_predict_range` in ``chunks`` equal ranges of the active particles, in parallel,
    each with its own scratch and its own count of the cup's probe (``probes[t, 3]``)."""
    for t in prange(chunks):
        _predict_range(
            n_act * t // chunks, n_act * (t + 1) // chunks, x, v, p, act_idx, gravity, dt, vmax,
            side, pose0, pose1, rp, g, wall, tmp4[t], far, p0, reach, probes[t],
        )  # fmt: skip


@njit(cache=True, _nrt=False)
def _collide_solver(ps, lo, hi, sides, pose, rp, g, wall, tmp, fars, p0s, margin2, probe):
    """An iteration's wall tests of positions ``lo..hi-1`` (the solver's order): a container
    found beyond reach in the prediction is skipped while the particle stays within the margin
    (``margin2``, m^2) of where it was found."""
    for i in range(lo, hi):
        skip = 0
        if fars[i]:
            ex = ps[i, 0] - p0s[i, 0]
            ey = ps[i, 1] - p0s[i, 1]
            ez = ps[i, 2] - p0s[i, 2]
            if ex * ex + ey * ey + ez * ez < margin2:
                skip = fars[i]
        if skip == 3:
            _collide_table(ps, i, rp, wall)
        else:
            _collide_all(ps, i, sides, pose, rp, g, wall, tmp, skip, probe)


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
def _give(acc, j, x, y, z):
    """The partner's share of a pair's antisymmetric term (x, y, z): its opposite onto j."""
    acc[j, 0] -= x
    acc[j, 1] -= y
    acc[j, 2] -= z


#: Pairs per block of the solver's kernel terms (the block's scratch fits the L1/L2 caches).
_PAIR_BLOCK = 512


@njit(cache=True, _nrt=False, error_model="numpy")
def _pair_terms(blk, n, h, h2, poly6, spiky, rho0, inv_wq, scorr_k):
    """The kernel terms of ``n`` pairs from their separations, in one loop over the block.

    ``blk[0:4, k]`` holds pair k's separation p_i - p_j (m) and its squared length; written are
    ``blk[4, k]`` its poly6 density term, ``blk[5, k]`` its squared constraint gradient,
    ``blk[6:9, k]`` the gradient and ``blk[9, k]`` the artificial pressure (zero where the pair is
    out of reach or coincident). Every pair's terms are computed, the unused ones then dropped:
    with no branch and no error check (``error_model="numpy"``: a coincident pair's division by
    zero is computed and dropped) the compiler evaluates four pairs per instruction, and each
    result is the same to the bit as the same expression alone (IEEE operations, no fused or
    reordered arithmetic).
    """
    for k in range(n):
        dx = blk[0, k]
        dy = blk[1, k]
        dz = blk[2, k]
        r2 = blk[3, k]
        d3 = (h2 - r2) ** 3
        r = math.sqrt(r2)
        w = spiky * (h - r) ** 2 / r / rho0
        wr = d3 * inv_wq
        ok = (r2 < h2) & (r2 >= 1e-24)
        blk[4, k] = poly6 * d3
        blk[5, k] = w * w * r2
        blk[6, k] = w * dx if ok else 0.0
        blk[7, k] = w * dy if ok else 0.0
        blk[8, k] = w * dz if ok else 0.0
        blk[9, k] = -scorr_k * wr * wr * wr * wr if ok else 0.0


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


@njit(cache=True, _nrt=False)
def _dense_pairs(s0, s1, q0, sp, start, lo, nx, ny, nz, inv, h2, cap, pj, poff):
    """The dense grid's pairs of positions ``s0..s1-1`` (see :func:`_build_pairs`), written
    from ``pj[q0]`` on, with their offsets ``poff[s0:s1]``; returns the end of what was written
    (each position takes at most ``cap`` slots, and one more is written past the last kept)."""
    q = q0
    for s in range(s0, s1):
        poff[s] = q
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
                # Unsigned, so that numba indexes without its negative-index wraparound.
                for m in range(np.uint64(m0), np.uint64(start[col + z1 + 1])):
                    dx = pix - sp[m, 0]
                    dy = piy - sp[m, 1]
                    dz = piz - sp[m, 2]
                    # Written always, kept when close: ~1 candidate in 8 is, so a branch on
                    # it would be mispredicted often (pj has one slot of room for this).
                    ok = (dx * dx + dy * dy + dz * dz < h2) & (cnt < cap)
                    pj[q] = m
                    q += np.uint64(ok)
                    cnt += ok
    return q


@njit(cache=True, parallel=True)
def _dense_pairs_chunks(n_act, ends, sp, start, lo, nx, ny, nz, inv, h2, cap, pj, poff):
    """:func:`_dense_pairs` in ``ends.shape[0]`` equal ranges of the positions, in parallel:
    range t writes from ``s0 * cap + t`` on (past all that the ranges before it can write), its
    end in ``ends[t]``."""
    k = ends.shape[0]
    for t in prange(k):
        s0 = n_act * t // k
        ends[t] = _dense_pairs(
            s0, n_act * (t + 1) // k, np.uint64(s0 * cap + t), sp, start, lo, nx, ny, nz, inv,
            h2, cap, pj, poff,
        )  # fmt: skip


@njit(cache=True)
def _build_pairs(
    p,
    act_idx,
    n_act,
    h,
    table_size,
    nb,
    nbc,
    cell_start,
    cell_items,
    keys,
    codes,
    pi,
    pj,
    poff,
    order,
    chunks,
):
    """Every pair of active particles closer than ``h``, once; returns their count.

    ``order`` receives the active particles' indices in the order the solver works on them
    (the cell order on the dense grid, ``act_idx``'s on the hashed cell list), and the pairs
    are positions in it: the partners of position s are ``pj[poff[s]:poff[s + 1]]``, all
    later in the order and ascending. ``pi`` is scratch. ``chunks`` > 1 scans the dense grid
    in that many ranges of positions in parallel (the same pairs in the same order; ``pj``
    needs ``chunks - 1`` slots more than one pass).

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
        q = _half_pairs(act_idx, n_act, nb, nbc, pi, pj)
        # In the active particles' order: positions in act_idx.
        pos = np.empty(p.shape[0], np.int64)
        for a in range(n_act):
            order[a] = act_idx[a]
            pos[act_idx[a]] = a
        for a in range(n_act + 1):
            poff[a] = 0
        for m in range(q):
            pj[m] = pos[pj[m]]
            poff[pos[pi[m]] + 1] += 1
        for a in range(n_act):
            poff[a + 1] += poff[a]
        return q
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
    for s in range(n_act):
        order[s] = cell_items[s]
    grid = (sp, start, lo, nx, ny, nz, inv, h2, cap, pj, poff)
    if chunks == 1:
        q = _dense_pairs(0, n_act, np.uint64(0), *grid)
    else:
        # Each chunk of positions writes its pairs from a base that its predecessors cannot
        # reach (cap partners a position, plus the always-written slot), in parallel; the
        # blocks are then moved down to follow each other: the same pairs in the same order
        # as one pass.
        ends = np.empty(chunks, np.uint64)
        _dense_pairs_chunks(n_act, ends, *grid)
        q = ends[0]
        for t in range(1, chunks):
            s0 = n_act * t // chunks
            s1 = n_act * (t + 1) // chunks
            base = np.uint64(s0 * cap + t)
            shift = base - q
            for m in range(base, ends[t]):
                pj[m - shift] = pj[m]
            for s in range(s0, s1):
                poff[s] -= shift
            q = ends[t] - shift
    poff[n_act] = q
    return np.int64(q)


@njit(cache=True, _nrt=False)
def _classify(x, active, region, pose, g, rp, domain, probe, lo, hi):
    """The region of particles ``lo..hi-1`` from their positions: inside a container's cavity,
    in flight, or spilled (on the table outside the cup or out of the scene, then frozen for
    good: ``active`` cleared). Each particle's on its own, so any split gives the same bits."""
    for i in range(lo, hi):
        if not active[i]:
            region[i] = REGION_SPILLED
            continue
        px = x[i, 0]
        py = x[i, 1]
        pz = x[i, 2]
        r = REGION_FLIGHT
        for c in range(2):
            lx, ly, lz = _to_local(px, py, pz, pose, c)
            if c == 1:
                _probe_cup(lx, ly, lz, probe)
            if _in_cavity(math.sqrt(lx * lx + ly * ly), lz, c, g):
                r = REGION_BOTTLE if c == 0 else REGION_CUP
                break
        if r == REGION_FLIGHT:
            # Resting on the table outside the cup, or gone from the scene: spilled for good.
            far = abs(px) > domain or abs(py) > domain or pz > domain
            if pz < 1.5 * rp or far:
                r = REGION_SPILLED
                active[i] = False
        region[i] = r


@njit(cache=True, parallel=True)
def _classify_chunks(x, active, region, pose, g, rp, domain, probes):
    """:func:`_classify` of all particles in as many equal ranges as ``probes`` has rows, in
    parallel, each with its own count of the cup's probe (``probes[t, 3]``)."""
    n = x.shape[0]
    k = probes.shape[0]
    for t in prange(k):
        _classify(x, active, region, pose, g, rp, domain, probes[t], n * t // k, n * (t + 1) // k)


@njit(cache=True)
def _balance(poff, n_act, bounds):
    """Chunk boundaries of the solver's order (``bounds[0] = 0 <= ... <= bounds[-1] = n_act``)
    holding about equal numbers of pairs."""
    k = bounds.shape[0] - 1
    total = poff[n_act]
    s = 0
    for t in range(1, k):
        want = total * t // k
        while s < n_act and poff[s] < want:
            s += 1
        bounds[t] = s
    bounds[0] = 0
    bounds[k] = n_act


@njit(cache=True, _nrt=False)
def _first_cross(pj, q_lo, q_hi, hi):
    """The first of a particle's pairs ``q_lo..q_hi-1`` whose partner lies at or past ``hi``
    (another chunk's), ``q_hi`` when none does.

    A particle's partners are ascending, so those of later chunks are the tail of its pairs:
    the chunks' sums run over the two parts in two loops, each with its buffers, and no pair
    tests which buffer its partner's share goes to. Measured on the one-thread solver
    (``pour-gym bench --against``): a test per pair cost 3 %; a helper choosing the buffer per
    pair, inlined by numba, 3.3x; the loop's body as a helper called for each part, 12 %. So
    the bodies are written out twice."""
    one = np.uint64(1)
    cut = q_hi
    while cut > q_lo and pj[cut - one] >= hi:
        cut -= one
    return cut


@njit(cache=True)
def _density_chunk(
    lo, hi, ps, poff, pj, blk, h, h2, poly6, spiky, rho0, inv_wq, scorr_k,
    rho_acc, g_acc, g2_acc, pterm, x_rho, x_g, x_g2,
):  # fmt: skip
    """An iteration's density sums over the pairs of positions ``lo..hi-1`` of the solver's
    order, and each pair's kept terms (``pterm``). A partner at or past ``hi`` (another chunk's)
    gets its share in ``x_rho``/``x_g``/``x_g2``, added by :func:`_merge_cross`.

    A particle's pairs are contiguous and its partners come later in the order, so all of
    their terms within the chunk reach it before its own pairs start: its own sums are kept in
    registers (the same additions in the same order as one pair at a time). The pairs' kernel
    terms are computed a block of particles at a time: first each pair's separation gathered,
    then the terms of the block in one loop that the compiler vectorises (see _pair_terms),
    then summed pair by pair.
    """
    i0 = lo
    while i0 < hi:
        i1 = i0 + 1
        while i1 < hi and poff[i1 + 1] - poff[i0] <= _PAIR_BLOCK:
            i1 += 1
        q0 = poff[i0]
        for i in range(i0, i1):
            pix = ps[i, 0]
            piy = ps[i, 1]
            piz = ps[i, 2]
            for q in range(poff[i], poff[i + 1]):
                j = pj[q]
                k = q - q0
                dx = pix - ps[j, 0]
                dy = piy - ps[j, 1]
                dz = piz - ps[j, 2]
                blk[0, k] = dx
                blk[1, k] = dy
                blk[2, k] = dz
                blk[3, k] = dx * dx + dy * dy + dz * dz
        _pair_terms(blk, poff[i1] - q0, h, h2, poly6, spiky, rho0, inv_wq, scorr_k)
        for i in range(i0, i1):
            rho_i = rho_acc[i]
            gxi = g_acc[i, 0]
            gyi = g_acc[i, 1]
            gzi = g_acc[i, 2]
            g2i = g2_acc[i]
            # The partners in this chunk, then those in later chunks (see _first_cross): one
            # body written out for each, so that no pair chooses its partner's buffer.
            cut = _first_cross(pj, poff[i], poff[i + 1], hi)
            for q in range(poff[i], cut):
                j = pj[q]
                k = q - q0
                r2 = blk[3, k]
                if r2 < h2:
                    wpoly = blk[4, k]
                    rho_i += wpoly
                    rho_acc[j] += wpoly
                    if r2 >= 1e-24:
                        wx = blk[6, k]
                        wy = blk[7, k]
                        wz = blk[8, k]
                        gxi += wx
                        gyi += wy
                        gzi += wz
                        g2 = blk[5, k]
                        g2i += g2
                        _give(g_acc, j, wx, wy, wz)
                        g2_acc[j] += g2
                pterm[q, 0] = blk[9, k]
                pterm[q, 1] = blk[6, k]
                pterm[q, 2] = blk[7, k]
                pterm[q, 3] = blk[8, k]
            for q in range(cut, poff[i + 1]):
                j = pj[q]
                k = q - q0
                r2 = blk[3, k]
                if r2 < h2:
                    wpoly = blk[4, k]
                    rho_i += wpoly
                    x_rho[j] += wpoly
                    if r2 >= 1e-24:
                        wx = blk[6, k]
                        wy = blk[7, k]
                        wz = blk[8, k]
                        gxi += wx
                        gyi += wy
                        gzi += wz
                        g2 = blk[5, k]
                        g2i += g2
                        _give(x_g, j, wx, wy, wz)
                        x_g2[j] += g2
                pterm[q, 0] = blk[9, k]
                pterm[q, 1] = blk[6, k]
                pterm[q, 2] = blk[7, k]
                pterm[q, 3] = blk[8, k]
            rho_acc[i] = rho_i
            g_acc[i, 0] = gxi
            g_acc[i, 1] = gyi
            g_acc[i, 2] = gzi
            g2_acc[i] = g2i
        i0 = i1


@njit(cache=True, parallel=True)
def _density_chunks(
    bounds, ps, poff, pj, blk3, h, h2, poly6, spiky, rho0, inv_wq, scorr_k,
    rho_acc, g_acc, g2_acc, pterm, x_rho, x_g, x_g2,
):  # fmt: skip
    """:func:`_density_chunk` of every chunk, the chunks in parallel (one thread each)."""
    for t in prange(bounds.shape[0] - 1):
        _density_chunk(
            bounds[t], bounds[t + 1], ps, poff, pj, blk3[t], h, h2, poly6, spiky, rho0, inv_wq,
            scorr_k, rho_acc, g_acc, g2_acc, pterm, x_rho[t], x_g[t], x_g2[t],
        )  # fmt: skip


@njit(cache=True)
def _merge_cross(bounds, n_act, a1, a3, b1, x1, x3, y1):
    """Add the chunks' shares for later chunks' particles into ``a1``, ``a3``, ``b1`` (from
    ``x1``, ``x3``, ``y1``) and clear them.

    Component by component: ``a3[j] += x3[t, j]`` on rows would make a temporary array per
    particle. One signature only (no optional or constant argument): a kernel compiled in
    several variants is what numba's cache can mix up between processes."""
    for t in range(bounds.shape[0] - 2):
        for j in range(bounds[t + 1], n_act):
            a1[j] += x1[t, j]
            b1[j] += y1[t, j]
            x1[t, j] = 0.0
            y1[t, j] = 0.0
    _merge_cross3(bounds, n_act, a3, x3)


@njit(cache=True)
def _merge_cross3(bounds, n_act, a3, x3):
    """:func:`_merge_cross` of a buffer of 3-vectors alone."""
    for t in range(bounds.shape[0] - 2):
        for j in range(bounds[t + 1], n_act):
            a3[j, 0] += x3[t, j, 0]
            a3[j, 1] += x3[t, j, 1]
            a3[j, 2] += x3[t, j, 2]
            x3[t, j, 0] = 0.0
            x3[t, j, 1] = 0.0
            x3[t, j, 2] = 0.0


@njit(cache=True)
def _correction_chunk(lo, hi, lam, pterm, poff, pj, dp, x_dp):
    """An iteration's position corrections over the pairs of positions ``lo..hi-1`` (a partner
    in a later chunk gets its share in ``x_dp``)."""
    for i in range(lo, hi):
        li = lam[i]
        dxi = dp[i, 0]
        dyi = dp[i, 1]
        dzi = dp[i, 2]
        cut = _first_cross(pj, poff[i], poff[i + 1], hi)  # the two parts written out
        for q in range(poff[i], cut):
            j = pj[q]
            c = li + lam[j] + pterm[q, 0]
            ux = c * pterm[q, 1]
            uy = c * pterm[q, 2]
            uz = c * pterm[q, 3]
            dxi += ux
            dyi += uy
            dzi += uz
            _give(dp, j, ux, uy, uz)
        for q in range(cut, poff[i + 1]):
            j = pj[q]
            c = li + lam[j] + pterm[q, 0]
            ux = c * pterm[q, 1]
            uy = c * pterm[q, 2]
            uz = c * pterm[q, 3]
            dxi += ux
            dyi += uy
            dzi += uz
            _give(x_dp, j, ux, uy, uz)
        dp[i, 0] = dxi
        dp[i, 1] = dyi
        dp[i, 2] = dzi


@njit(cache=True, parallel=True)
def _correction_chunks(bounds, lam, pterm, poff, pj, dp, x_dp):
    """:func:`_correction_chunk` of every chunk, in parallel."""
    for t in prange(bounds.shape[0] - 1):
        _correction_chunk(bounds[t], bounds[t + 1], lam, pterm, poff, pj, dp, x_dp[t])


@njit(cache=True)
def _viscosity_chunk(lo, hi, ps, vel, poff, pj, h2, poly6, rho0, acc, x_acc):
    """XSPH smoothing over the pairs of positions ``lo..hi-1``, each pair once (equal and
    opposite; a partner in a later chunk gets its share in ``x_acc``)."""
    for i in range(lo, hi):
        axi = acc[i, 0]
        ayi = acc[i, 1]
        azi = acc[i, 2]
        cut = _first_cross(pj, poff[i], poff[i + 1], hi)  # the two parts written out
        for q in range(poff[i], cut):
            j = pj[q]
            _, _, _, r2 = _pair(ps, i, j)
            if r2 >= h2:
                continue
            w = poly6 * (h2 - r2) ** 3 / rho0
            ux = w * (vel[j, 0] - vel[i, 0])
            uy = w * (vel[j, 1] - vel[i, 1])
            uz = w * (vel[j, 2] - vel[i, 2])
            axi += ux
            ayi += uy
            azi += uz
            _give(acc, j, ux, uy, uz)
        for q in range(cut, poff[i + 1]):
            j = pj[q]
            _, _, _, r2 = _pair(ps, i, j)
            if r2 >= h2:
                continue
            w = poly6 * (h2 - r2) ** 3 / rho0
            ux = w * (vel[j, 0] - vel[i, 0])
            uy = w * (vel[j, 1] - vel[i, 1])
            uz = w * (vel[j, 2] - vel[i, 2])
            axi += ux
            ayi += uy
            azi += uz
            _give(x_acc, j, ux, uy, uz)
        acc[i, 0] = axi
        acc[i, 1] = ayi
        acc[i, 2] = azi


@njit(cache=True, parallel=True)
def _viscosity_chunks(bounds, ps, vel, poff, pj, h2, poly6, rho0, acc, x_acc):
    """:func:`_viscosity_chunk` of every chunk, in parallel."""
    for t in prange(bounds.shape[0] - 1):
        _viscosity_chunk(
            bounds[t], bounds[t + 1], ps, vel, poff, pj, h2, poly6, rho0, acc, x_acc[t]
        )


@njit(cache=True)
def _lambda_range(
    lo, hi, rho_acc, g_acc, g2_acc, wall_s, h, wall_w, rho0, cmin, eps, dp, wall_dval, lam
):
    """The constraint's multiplier of positions ``lo..hi-1`` from their sums and their wall
    (the walls' density and gradient joined), and their corrections cleared."""
    for i in range(lo, hi):
        rho = rho_acc[i]
        gx = g_acc[i, 0]
        gy = g_acc[i, 1]
        gz = g_acc[i, 2]
        dp[i, 0] = 0.0
        dp[i, 1] = 0.0
        dp[i, 2] = 0.0
        if wall_s[i, _W_D] < h:
            val, dval = _wall_density(wall_s[i, _W_D], h)
            val *= wall_w
            dval *= wall_w
            wall_dval[i] = dval
            rho += rho0 * val
            # d(rho_wall)/dp = dval * n; its constraint gradient joins the particle's own.
            gx += dval * wall_s[i, 1]
            gy += dval * wall_s[i, 2]
            gz += dval * wall_s[i, 3]
        C = rho / rho0 - 1.0
        if C < cmin:
            C = cmin  # bounded pull at the free surface (cohesion), none below cmin
        lam[i] = -C / (g2_acc[i] + gx * gx + gy * gy + gz * gz + eps)


@njit(cache=True, parallel=True)
def _lambda_chunks(
    bounds, rho_acc, g_acc, g2_acc, wall_s, h, wall_w, rho0, cmin, eps, dp, wall_dval, lam
):
    """:func:`_lambda_range` of every chunk, in parallel."""
    for t in prange(bounds.shape[0] - 1):
        _lambda_range(
            bounds[t], bounds[t + 1], rho_acc, g_acc, g2_acc, wall_s, h, wall_w, rho0, cmin,
            eps, dp, wall_dval, lam,
        )  # fmt: skip


@njit(cache=True)
def _move_range(
    lo, hi, lam, wall_dval, dp, h, omega, ps, sides, pose, rp, g, wall_s, tmp, fars, p0s,
    margin2, probe,
):  # fmt: skip
    """Positions ``lo..hi-1`` moved by their corrections (the wall's share joined, under-relaxed
    by ``omega``), then out of the walls (:func:`_collide_solver`)."""
    for i in range(lo, hi):
        if wall_s[i, _W_D] < h:
            li = lam[i] * wall_dval[i]
            dp[i, 0] += li * wall_s[i, 1]
            dp[i, 1] += li * wall_s[i, 2]
            dp[i, 2] += li * wall_s[i, 3]
        ps[i, 0] += omega * dp[i, 0]
        ps[i, 1] += omega * dp[i, 1]
        ps[i, 2] += omega * dp[i, 2]
    _collide_solver(ps, lo, hi, sides, pose, rp, g, wall_s, tmp, fars, p0s, margin2, probe)


@njit(cache=True, parallel=True)
def _move_chunks(
    bounds, lam, wall_dval, dp, h, omega, ps, sides, pose, rp, g, wall_s, tmp4, fars, p0s,
    margin2, probes,
):  # fmt: skip
    """:func:`_move_range` of every chunk, in parallel, each with its own scratch and its own
    count of the cup's probe (``probes[t, 3]``, summed by the caller)."""
    for t in prange(bounds.shape[0] - 1):
        _move_range(
            bounds[t], bounds[t + 1], lam, wall_dval, dp, h, omega, ps, sides, pose, rp, g,
            wall_s, tmp4[t], fars, p0s, margin2, probes[t],
        )  # fmt: skip


@njit(cache=True)
def advance(
    x,
    v,
    active,
    region,
    poses,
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
    geo,
    probe,
    chunks,
    p,
    nb,
    nbc,
    side,
    lam,
    dp,
):
    """Advance the liquid through ``poses.shape[0] - 1`` substeps of length ``dt``.

    Args:
        x, v: (N, 3) positions (m) and velocities (m/s), updated in place.
        active: (N,) False for frozen (spilled) particles.
        region: (N,) region code per particle, written after every substep.
        poses: (substeps + 1, 2, 12) container poses, see the module docstring.
        dt: substep, s. gravity: (3,) m/s^2. h: kernel radius, m. spacing: rest spacing, m.
        rho0: rest number density of the lattice, 1/m^3. eps: constraint relaxation.
        iters: solver iterations per substep. visc: XSPH/wall viscosity fraction per substep.
        skip_margin: margin of the wall-test skip, particle radii (0: no skip).
        vmax: speed limit, m/s. domain: half-size of the scene box, m.
        geo: the containers, see the module docstring.
        probe: the cup's probe, see the module docstring; ``probe[3]`` is added to.
        chunks: the solver's pair sums in this many chunks of the solver's order, one per
            thread (1: one pass, the same to the bit as ever; more: run in parallel, each sum
            the same terms added in another order).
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
    far = np.zeros(n, np.int64)
    p0 = np.empty((n, 3))
    # The same per-particle state in the solver's order (see below).
    order = np.empty(n, np.int64)
    poff = np.empty(n + 1, np.uint64)
    ps = np.empty((n, 3))
    p0s = np.empty((n, 3))
    sides = np.empty((n, 2), np.int64)
    wall = np.empty((n, 5))
    wall_s = np.empty((n, 5))
    fars = np.zeros(n, np.int64)
    # Each neighbour pair once (see _half_pairs) and its kernel terms within an iteration.
    max_pairs = n * nb.shape[1]
    # Indices of the hot loops are unsigned, so that numba indexes without its negative-index
    # wraparound (a few instructions per access).
    pi = np.empty(max_pairs + 1, np.uint32)
    pj = np.empty(max_pairs + chunks, np.uint32)  # room for each chunk's last written slot
    # A pair's kept terms side by side: its s_corr and its kernel gradient.
    pterm = np.empty((max_pairs, 4))
    # Per chunk of the solver's order (one per thread, see _density_chunks): the block's
    # scratch, and the shares of pairs whose partner lies in a later chunk.
    blk3 = np.empty((chunks, 10, _PAIR_BLOCK + nb.shape[1]))
    x_rho = np.zeros((chunks, n))
    x_g = np.zeros((chunks, n, 3))
    x_g2 = np.zeros((chunks, n))
    bounds = np.zeros(chunks + 1, np.int64)
    tmp4 = np.empty((chunks, _PAD))
    probes = np.zeros((chunks, _PAD))
    for t in range(chunks):
        probes[t, :3] = probe[:3]
    rho_acc = np.empty(n)
    g_acc = np.empty((n, 3))
    g2_acc = np.empty(n)
    wall_dval = np.empty(n)  # the wall's density gradient of an iteration, used twice
    far_margin = skip_margin * rp
    far_margin2 = far_margin * far_margin
    far_reach = 2.5 * rp + far_margin  # _collide's reach plus the margin
    n_steps = poses.shape[0] - 1
    for k in range(n_steps):
        pose0 = poses[k]
        pose1 = poses[k + 1]
        n_act = 0
        for i in range(n):
            if active[i]:
                act_idx[n_act] = i
                n_act += 1
        # Predict. A container whose wall is out of a particle's reach by a margin is skipped
        # in the iterations' wall tests while the particle moves less than the margin (the
        # test's outcome is then known): bit c of far[i] for container c.
        pred = (x, v, p, act_idx, gravity, dt, vmax, side, pose0, pose1, rp, geo, wall)
        if chunks == 1:
            _predict_range(0, n_act, *pred, tmp, far, p0, far_reach, probe)
        else:
            _predict_chunks(n_act, chunks, *pred, tmp4, far, p0, far_reach, probes)
            probe[3] += probes[:, 3].sum()
            probes[:, 3] = 0.0
        _build_pairs(  # the pairs: pj[poff[s]:poff[s + 1]] for position s
            p,
            act_idx,
            n_act,
            h,
            table_size,
            nb,
            nbc,
            cell_start,
            cell_items,
            keys,
            codes,
            pi,
            pj,
            poff,
            order,
            chunks,
        )
        # The solver works on the active particles copied in the pairs' order (the cell order
        # on the dense grid), so that a pair's two particles mostly lie close in memory; every
        # per-particle sum runs in the same order as on the particles' own indices, so the
        # result is the same to the bit.
        for s in range(n_act):
            i = order[s]
            for d in range(3):
                ps[s, d] = p[i, d]
                wall_s[s, 1 + d] = wall[i, 1 + d]
                p0s[s, d] = p0[i, d]
            sides[s, 0] = side[i, 0]
            sides[s, 1] = side[i, 1]
            wall_s[s, _W_D] = wall[i, _W_D]
            wall_s[s, _W_ID] = wall[i, _W_ID]
            fars[s] = far[i]
        _balance(poff, n_act, bounds)
        # Density constraint iterations, over each neighbour pair once: a pair's kernel terms
        # are the same for both particles (its gradient with the opposite sign), and the
        # gradient and s_corr of the first sum are kept for the second (positions move only
        # after both).
        for _it in range(iters):
            for i in range(n_act):
                rho_acc[i] = poly6 * h2**3
                g_acc[i, 0] = 0.0
                g_acc[i, 1] = 0.0
                g_acc[i, 2] = 0.0
                g2_acc[i] = 0.0
            if chunks == 1:
                _density_chunk(
                    0, n_act, ps, poff, pj, blk3[0], h, h2, poly6, spiky, rho0, inv_wq,
                    scorr_k, rho_acc, g_acc, g2_acc, pterm, x_rho[0], x_g[0], x_g2[0],
                )  # fmt: skip
            else:
                _density_chunks(
                    bounds, ps, poff, pj, blk3, h, h2, poly6, spiky, rho0, inv_wq, scorr_k,
                    rho_acc, g_acc, g2_acc, pterm, x_rho, x_g, x_g2,
                )  # fmt: skip
                _merge_cross(bounds, n_act, rho_acc, g_acc, g2_acc, x_rho, x_g, x_g2)
            lam_args = (
                rho_acc,
                g_acc,
                g2_acc,
                wall_s,
                h,
                wall_w,
                rho0,
                cmin,
                eps,
                dp,
                wall_dval,
                lam,
            )
            if chunks == 1:
                _lambda_range(0, n_act, *lam_args)
            else:
                _lambda_chunks(bounds, *lam_args)
            if chunks == 1:
                _correction_chunk(0, n_act, lam, pterm, poff, pj, dp, x_g[0])
            else:
                _correction_chunks(bounds, lam, pterm, poff, pj, dp, x_g)
                _merge_cross3(bounds, n_act, dp, x_g)
            move = (lam, wall_dval, dp, h, omega, ps, sides, pose1, rp, geo, wall_s)
            if chunks == 1:
                _move_range(0, n_act, *move, tmp, fars, p0s, far_margin2, probe)
            else:
                _move_chunks(bounds, *move, tmp4, fars, p0s, far_margin2, probes)
                probe[3] += probes[:, 3].sum()
                probes[:, 3] = 0.0
        # Velocity from positions.
        inv_dt = 1.0 / dt
        for i in range(n_act):
            for d in range(3):
                dp[i, d] = (ps[i, d] - x[order[i], d]) * inv_dt
            g_acc[i, 0] = 0.0
            g_acc[i, 1] = 0.0
            g_acc[i, 2] = 0.0
        # Viscosity: XSPH smoothing among neighbours (each pair once, equal and opposite), and
        # the same coupling to the wall's velocity.
        if chunks == 1:
            _viscosity_chunk(0, n_act, ps, dp, poff, pj, h2, poly6, rho0, g_acc, x_g[0])
        else:
            _viscosity_chunks(bounds, ps, dp, poff, pj, h2, poly6, rho0, g_acc, x_g)
            _merge_cross3(bounds, n_act, g_acc, x_g)
        for i in range(n_act):
            ax = g_acc[i, 0]
            ay = g_acc[i, 1]
            az = g_acc[i, 2]
            vw0 = 0.0
            vw1 = 0.0
            vw2 = 0.0
            if wall_s[i, _W_ID] != _NO_WALL and wall_s[i, _W_D] < h:
                val, _ = _wall_density(wall_s[i, _W_D], h)
                if wall_s[i, _W_ID] == 0:
                    # Velocity of the bottle's material point under the particle.
                    qx = ps[i, 0] - pose1[0, 9]
                    qy = ps[i, 1] - pose1[0, 10]
                    qz = ps[i, 2] - pose1[0, 11]
                    lx = pose1[0, 0] * qx + pose1[0, 3] * qy + pose1[0, 6] * qz
                    ly = pose1[0, 1] * qx + pose1[0, 4] * qy + pose1[0, 7] * qz
                    lz = pose1[0, 2] * qx + pose1[0, 5] * qy + pose1[0, 8] * qz
                    vw0 = (
                        ps[i, 0]
                        - (pose0[0, 0] * lx + pose0[0, 1] * ly + pose0[0, 2] * lz + pose0[0, 9])
                    ) * inv_dt
                    vw1 = (
                        ps[i, 1]
                        - (pose0[0, 3] * lx + pose0[0, 4] * ly + pose0[0, 5] * lz + pose0[0, 10])
                    ) * inv_dt
                    vw2 = (
                        ps[i, 2]
                        - (pose0[0, 6] * lx + pose0[0, 7] * ly + pose0[0, 8] * lz + pose0[0, 11])
                    ) * inv_dt
                # Wall shear, full at the first layer (d = rp) and fading with the kernel.
                fw = wall_visc * wall_w * val / val_rp
                vw0 = fw * (vw0 - dp[i, 0])
                vw1 = fw * (vw1 - dp[i, 1])
                vw2 = fw * (vw2 - dp[i, 2])
            o = order[i]
            v[o, 0] = dp[i, 0] + visc * ax + vw0
            v[o, 1] = dp[i, 1] + visc * ay + vw1
            v[o, 2] = dp[i, 2] + visc * az + vw2
        for s in range(n_act):
            i = order[s]
            for d in range(3):
                if not math.isfinite(ps[s, d]):
                    raise FloatingPointError("non-finite particle position")
                x[i, d] = ps[s, d]
        if chunks == 1:
            _classify(x, active, region, pose1, geo, rp, domain, probe, 0, n)
        else:
            _classify_chunks(x, active, region, pose1, geo, rp, domain, probes)
            probe[3] += probes[:, 3].sum()
            probes[:, 3] = 0.0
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
