"""Compiled kernels of the fast camera path for the liquid in the cup: which pixels see its
surface, and the refraction trace of a transparent liquid.

They are the per-pixel loops of the numpy reference in :class:`~pour_gym.sensing.camera.RGBDSensor`
(used with ``CameraConfig(renderer="tinyrenderer")``), same formulas in the same order, so the
two paths give the same frames (``tests/test_sensing.py`` holds them together). Speed tricks
live only here: numba, one pass per pixel, the wall search per ray instead of over arrays,
and the refraction trace's Newton solve in a loop of its own with no branch, which the compiler
runs four rays at a time (the same operations per ray, so the same results).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _interp(x, xp, fp):
    """``np.interp`` for one value (numba's allocates per call): clamped to the ends, the same
    formula, so the same results."""
    n = xp.shape[0]
    if x <= xp[0]:
        return fp[0]
    if x >= xp[n - 1]:
        return fp[n - 1]
    j = 0
    while xp[j + 1] <= x:
        j += 1
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    return slope * (x - xp[j]) + fp[j]


@njit(cache=True)
def surface_pixels(C, rays, z, zs, cup_rot, cup_pos, r_in, out_on, opaque, color, normal, rgb):
    """The pixels whose ray meets the liquid surface inside the cup before the rigid scene; an
    opaque surface is drawn into the frame on the way (depth, normal +z, flat colour).

    Args:
        C: (3,) camera centre, world, m. rays: (H, W, 3) pixel rays (unit forward component).
        z: (H, W) depth of the rigid scene along the optical axis, m (inf: nothing).
        zs: World height of the liquid surface, m.
        cup_rot, cup_pos: The cup's pose (body-to-world rotation (3, 3), origin (3,)).
        r_in: Inner radius of the cup at the surface, m.
        out_on: (H, W) bool, whether the pixel sees the surface.
        opaque: Whether to draw the surface into ``z``, ``normal`` and ``rgb`` (in place).
        color: (3,) uint8 colour of the liquid. normal: (H, W, 3). rgb: (H, W, 3) uint8.

    Returns:
        The number of pixels that see it.
    """
    h, w = z.shape
    n = 0
    r_lo, r_hi = r_in * r_in * (1.0 - 1e-9), r_in * r_in * (1.0 + 1e-9)
    for i in range(h):
        for j in range(w):
            t = (zs - C[2]) / rays[i, j, 2]
            ex = C[0] + t * rays[i, j, 0] - cup_pos[0]
            ey = C[1] + t * rays[i, j, 1] - cup_pos[1]
            ez = C[2] + t * rays[i, j, 2] - cup_pos[2]
            lx = ex * cup_rot[0, 0] + ey * cup_rot[1, 0] + ez * cup_rot[2, 0]
            ly = ex * cup_rot[0, 1] + ey * cup_rot[1, 1] + ez * cup_rot[2, 1]
            # hypot (a library call) only where the squared radius is within 1e-9 of the
            # cup's: elsewhere it decides the same, hypot being within an ulp of sqrt(q).
            q = lx * lx + ly * ly
            if q < r_lo:
                inside = True
            elif q > r_hi:
                inside = False
            else:
                inside = math.hypot(lx, ly) < r_in
            on = t > 0.0 and t < z[i, j] - 1e-4 and inside
            out_on[i, j] = on
            n += on
            if on and opaque:
                z[i, j] = t
                normal[i, j, 0], normal[i, j, 1], normal[i, j, 2] = 0.0, 0.0, 1.0
                for ch in range(3):
                    rgb[i, j, ch] = color[ch]
    return n


@njit(cache=True)
def draw_refracted(on, disp, nrm, color, disp_extra, normal, rgb):
    """Draw a transparent surface into the frame, in place: the traced disparities and normals
    of the pixels that see it (in raster order) and the colour blended 70/30 with the scene's.

    Args:
        on: (H, W) bool, the pixels that see the surface. disp: (M,) px. nrm: (M, 3).
        color: (3,) liquid colour, 0-1. disp_extra: (H, W) px. normal: (H, W, 3).
        rgb: (H, W, 3) uint8.
    """
    h, w = on.shape
    k = 0
    for i in range(h):
        for j in range(w):
            if on[i, j]:
                disp_extra[i, j] = disp[k]
                normal[i, j, 0], normal[i, j, 1], normal[i, j, 2] = nrm[k, 0], nrm[k, 1], nrm[k, 2]
                for ch in range(3):
                    rgb[i, j, ch] = np.uint8(0.7 * rgb[i, j, ch] + 0.3 * 255 * color[ch])
                k += 1


@njit(cache=True)
def wall_hit(ax, ay, az, tx, ty, tz, s_end, prof_z, prof_r):
    """Where a ray inside a cup first leaves its wall: the smallest s in (0, s_end] with
    |a_xy + s t_xy| > r(a_z + s t_z), the cup's inner radius (piecewise linear in height).

    On each profile piece the squared radial distance minus the squared radius is a quadratic in
    s, so its roots are exact (the wall is a cone there); ``s_end`` if none (the ray is cut
    there).

    Args:
        ax, ay, az: Ray origin relative to the cup's axis at its inner floor, m.
        tx, ty, tz: Ray direction (going down, tz < 0).
        s_end: Largest s considered (the floor).
        prof_z, prof_r: The inner profile (height above the floor, radius), m.
    """
    A = tx * tx + ty * ty
    B = 2.0 * (ax * tx + ay * ty)
    C0 = ax * ax + ay * ay
    best = s_end
    n = prof_z.shape[0]
    for k in range(n - 1):
        z0, z1 = prof_z[k], prof_z[k + 1]
        m = (prof_r[k + 1] - prof_r[k]) / (z1 - z0)
        # s where the ray is at the piece's ends (z falls with s).
        sa = (z1 - az) / tz
        sb = (z0 - az) / tz
        if k == 0:
            sb = s_end  # below the lowest node: _interp's clamp keeps the first radius
        if k == n - 2:
            sa = -1e30  # above the highest node: the last radius (here: the same cone)
        lo = max(min(sa, sb), 0.0)
        hi = min(max(sa, sb), s_end)
        if lo > hi or lo >= best:
            continue
        # r(s) = alpha + beta s on this piece.
        alpha = prof_r[k] + m * (az - z0)
        beta = m * tz
        qa = A - beta * beta
        qb = B - 2.0 * alpha * beta
        qc = C0 - alpha * alpha
        # f(s) = qa s^2 + qb s + qc; the ray leaves where f turns positive.
        if abs(qa) < 1e-18:
            roots = (-qc / qb if qb != 0.0 else 1e30, 1e30)
        else:
            disc = qb * qb - 4.0 * qa * qc
            if disc < 0.0:
                roots = (1e30, 1e30)
            else:
                sq = math.sqrt(disc)
                # The numerically stable pair.
                q = -0.5 * (qb + math.copysign(sq, qb))
                r1 = q / qa
                r2 = qc / q if q != 0.0 else 1e30
                roots = (min(r1, r2), max(r1, r2))
        if qc + qb * lo + qa * lo * lo > 0.0:
            best = min(best, lo)  # already outside where the piece starts
            continue
        for r in roots:
            if lo <= r <= hi and r < best:
                # A crossing from inside to outside: f rises through it.
                if 2.0 * qa * r + qb > 0.0:
                    best = r
                    break
    return best


@njit(cache=True)
def refraction_trace(
    C, rays, on, m, zs, n_l, cup_pos, floor, bottom_radius, prof_z, prof_r, projector, R, focal
):
    """Disparity (px) the device measures for camera rays entering a transparent liquid, and the
    normal of the surface each refracted ray reaches (see ``RGBDSensor._trace_transparent``).

    Args:
        C: (3,) camera centre, world, m. rays: (H, W, 3) pixel rays. on: (H, W) bool, the
            pixels whose rays meet the surface (traced in raster order); m: how many.
        zs: World height of the liquid surface, m. n_l: Refractive index of the liquid.
        cup_pos: (3,) cup origin, world, m (the cup stands upright). floor: World height of the
            cup's inner floor, m. bottom_radius: Inner radius at the floor, m.
        prof_z, prof_r: The cup's inner profile (height above the floor, radius), m.
        projector: (3,) projector centre, world, m. R: (3, 3) camera-to-world rotation.
        focal: Focal length, px.

    Returns:
        disp: (M,) disparities, px. nrm: (M, 3) unit normals of the floor or wall hit.
    """
    # The rays that meet the surface gathered first, in raster order: the trace's loop over
    # one compact array ran ~1.3x faster than the same loop inside the pixel loop.
    sel = np.empty((m, 3))
    k = 0
    for i in range(on.shape[0]):
        for j in range(on.shape[1]):
            if on[i, j]:
                sel[k, 0], sel[k, 1], sel[k, 2] = rays[i, j, 0], rays[i, j, 1], rays[i, j, 2]
                k += 1
    disp = np.empty(m)
    nrm = np.empty((m, 3))
    eta = 1.0 / n_l
    H1 = projector[2] - zs
    # Per ray: where it ends (floor or wall) and its camera-frame slope; the Fermat solve of
    # every ray then runs in a second loop with no branch, which the compiler vectorises.
    hit = np.empty((4, m))  # the end point (3) and the ray's x / z in the camera frame
    for k in range(m):
        ln = math.sqrt(sel[k, 0] ** 2 + sel[k, 1] ** 2 + sel[k, 2] ** 2)
        dx, dy, dz = sel[k, 0] / ln, sel[k, 1] / ln, sel[k, 2] / ln
        t = (zs - C[2]) / dz
        sx, sy, sz = C[0] + t * dx, C[1] + t * dy, C[2] + t * dz
        # Snell at the horizontal surface, normal +z.
        cos_i = -dz
        sin2_t = eta**2 * (1.0 - cos_i**2)
        tx, ty = eta * dx, eta * dy
        tz = eta * dz + (eta * cos_i - math.sqrt(1.0 - sin2_t))
        # Meet the floor, or the wall if it comes first.
        s_floor = (floor - sz) / tz
        px, py, pz = sx + s_floor * tx, sy + s_floor * ty, sz + s_floor * tz
        nx, ny, nz = 0.0, 0.0, 1.0
        ex, ey = px - cup_pos[0], py - cup_pos[1]
        if ex * ex + ey * ey > bottom_radius * bottom_radius:
            hi = wall_hit(
                sx - cup_pos[0], sy - cup_pos[1], sz - floor, tx, ty, tz, s_floor, prof_z, prof_r
            )
            px, py, pz = sx + hi * tx, sy + hi * ty, sz + hi * tz
            rx, ry = px - cup_pos[0], py - cup_pos[1]
            lr = math.sqrt(rx * rx + ry * ry)
            nx, ny, nz = -rx / lr, -ry / lr, 0.0
        nrm[k, 0], nrm[k, 1], nrm[k, 2] = nx, ny, nz
        hit[0, k], hit[1, k], hit[2, k] = px, py, pz
        hit[3, k] = (dx * R[0, 0] + dy * R[1, 0] + dz * R[2, 0]) / (
            dx * R[0, 2] + dy * R[1, 2] + dz * R[2, 2]
        )
    _fermat(hit, zs, n_l, H1, projector, R, focal, disp)
    return disp, nrm


@njit(cache=True, error_model="numpy")
def _fermat(hit, zs, n_l, H1, projector, R, focal, disp):
    """The disparity of each traced ray (out: ``disp``, px): the projector's ray to the ray's
    end point through the surface, found by Fermat's principle, seen in the camera.

    A loop with no branch (``min``/``max`` are selects), and the numpy error model, so the
    compiler runs four rays per AVX2 instruction; its divisors are never zero (``r1``,
    ``r2`` > 0, ``dg`` > 0, the camera-frame depth of a projector ray > 0), so the results are
    those of the same formulas computed one ray at a time.

    Args:
        hit: (4, M) from :func:`refraction_trace`: the end point (world, m) and the camera ray's
            x / z in the camera frame.
        zs, n_l, projector, R, focal: As :func:`refraction_trace`. H1: projector height above
            the surface, m.
    """
    h1sq = H1 * H1
    zq = zs - projector[2]
    for k in range(hit.shape[1]):
        px, py, pz = hit[0, k], hit[1, k], hit[2, k]
        # In the vertical plane through the projector and P, find the crossing x with
        # x / |(x, H1)| = n (D - x) / |(D - x, H2)|; g(x) = sin(a) - n sin(b) rises
        # monotonically: Newton from the straight-line crossing.
        H2s = max(max(zs - pz, 0.0), 1e-9)
        hx, hy = px - projector[0], py - projector[1]
        D = math.sqrt(hx * hx + hy * hy)
        x = D * H1 / (H1 + H2s)
        h2sq = H2s * H2s
        for _ in range(6):
            # sqrt and products, not hypot and pow: the arguments are far from overflow.
            r1 = math.sqrt(x * x + h1sq)
            r2 = math.sqrt((D - x) * (D - x) + h2sq)
            g = x / r1 - n_l * (D - x) / r2
            dg = h1sq / (r1 * r1 * r1) + n_l * h2sq / (r2 * r2 * r2)
            x = min(max(x - g / dg, 0.0), D)
        f = x / max(D, 1e-12)
        qx, qy, qz = f * hx, f * hy, zq  # projector -> surface crossing
        xp = (qx * R[0, 0] + qy * R[1, 0] + qz * R[2, 0]) / (
            qx * R[0, 2] + qy * R[1, 2] + qz * R[2, 2]
        )
        disp[k] = focal * (hit[3, k] - xp)


@njit(cache=True)
def stream_coverage(ua, va, za, ub, vb, zb, rp, rad, u0, v0, z, cov, zst):
    """Rasterise the stream's capsules: per pixel, the fraction of it the stream covers in
    front of the scene, and the stream's nearest depth there.

    A capsule is the segment from end a to end b on the image, widened by its radius; a
    pixel's coverage is that of a box-filtered edge, clip(rp + 0.5 - d, 0, 1) with d its
    centre's distance to the segment, px; overlapping capsules keep the largest.

    Args:
        ua, va, za, ub, vb, zb: (K,) the capsules' ends as full-frame pixel coordinates and
            depths along the optical axis, m.
        rp: (K,) radius on the image, px. rad: (K,) radius, m.
        u0, v0: Full-frame pixel of the frame's (0, 0).
        z: (H, W) the scene's depth, m (the stream counts only in front of it).
        cov: (H, W) out, 0-1. zst: (H, W) out: the stream's depth, m (inf where none).
    """
    h, w = z.shape
    for i in range(h):
        for j in range(w):
            cov[i, j] = 0.0
            zst[i, j] = np.inf
    for k in range(ua.shape[0]):
        r = rp[k]
        lo_u = int(math.floor(min(ua[k], ub[k]) - r - 1.0)) - u0
        hi_u = int(math.ceil(max(ua[k], ub[k]) + r + 1.0)) - u0
        lo_v = int(math.floor(min(va[k], vb[k]) - r - 1.0)) - v0
        hi_v = int(math.ceil(max(va[k], vb[k]) + r + 1.0)) - v0
        eu, ev = ub[k] - ua[k], vb[k] - va[k]
        ee = eu * eu + ev * ev
        for i in range(max(lo_v, 0), min(hi_v + 1, h)):
            for j in range(max(lo_u, 0), min(hi_u + 1, w)):
                pu, pv = j + u0 - ua[k], i + v0 - va[k]
                t = min(max((pu * eu + pv * ev) / ee, 0.0), 1.0) if ee > 1e-12 else 0.0
                du, dv = pu - t * eu, pv - t * ev
                d = math.sqrt(du * du + dv * dv)
                c = min(max(r + 0.5 - d, 0.0), 1.0)
                if c <= 0.0:
                    continue
                # The capsule's near side over the axis point.
                q = min(d / max(r, 1e-9), 1.0)
                zk = za[k] + t * (zb[k] - za[k]) - rad[k] * math.sqrt(1.0 - q * q)
                if not zk < z[i, j] - 1e-4:
                    continue
                if c > cov[i, j]:
                    cov[i, j] = c
                if zk < zst[i, j]:
                    zst[i, j] = zk


@njit(cache=True)
def stream_window(
    cov, zst, win_px, seen_frac, lost_frac, transparent, color, facing, z, normal, rgb, invalid,
    disp_extra,
):  # fmt: skip
    """What the device returns where the stream is, by its correlation window: the window's
    matching peak belongs to the stream only where the stream fills enough of it.

    Per pixel, W is the stream's coverage summed over the ``win_px`` x ``win_px`` window
    centred on it, over the window's area (pixels beyond the frame count as none):

    * W >= ``seen_frac``: the window matches the stream: an opaque stream's depth (the
      coverage-weighted mean of the window's stream depths, in front of the pixel's scene),
      a transparent one scatters the pattern (invalid);
    * ``lost_frac`` <= W < ``seen_frac``: no clear peak: invalid;
    * W < ``lost_frac``: the window matches what lies behind the stream: the scene's depth.

    The colour image is not matched: an opaque stream colours the pixels it half covers.

    The rule is that of local block matching, which gives a window the disparity of what
    dominates it: a foreground strip narrower than about half the window is lost to its
    background, a wider one is fattened onto it (Scharstein & Szeliski 2002, "A taxonomy and
    evaluation of dense two-frame stereo correspondence algorithms", Sec. 5; Okutomi & Kanade
    1992, "A locally adaptive window for signal matching"); the Kinect v1 and the Xtion Pro
    match 9x9 px windows (Khoshelham & Oude Elberink 2012). The quarter below which the
    background wins outright is this model's choice.

    Args:
        cov, zst: (H, W) from :func:`stream_coverage`.
        win_px: Window side, px (odd). seen_frac, lost_frac: The two thresholds, 0-1.
        transparent: Whether the liquid is transparent. color: (3,) uint8. facing: (3,) normal
            toward the camera.
        z, normal, rgb, invalid, disp_extra: The frame, drawn into in place.
    """
    h, w = cov.shape
    half = win_px // 2
    area = float(win_px * win_px)
    sat = np.zeros((h + 1, w + 1))
    satz = np.zeros((h + 1, w + 1))
    for i in range(h):
        row, rowz = 0.0, 0.0
        for j in range(w):
            c = cov[i, j]
            row += c
            if c > 0.0:
                rowz += c * zst[i, j]
            sat[i + 1, j + 1] = sat[i, j + 1] + row
            satz[i + 1, j + 1] = satz[i, j + 1] + rowz
    for i in range(h):
        a, b = max(i - half, 0), min(i + half + 1, h)
        for j in range(w):
            c0, c1 = max(j - half, 0), min(j + half + 1, w)
            s = sat[b, c1] - sat[a, c1] - sat[b, c0] + sat[a, c0]
            if s <= 0.0:
                continue
            frac = s / area
            if not transparent and cov[i, j] >= 0.5:
                for ch in range(3):
                    rgb[i, j, ch] = color[ch]
            if frac >= seen_frac:
                if transparent:
                    invalid[i, j] = True
                    continue
                zm = (satz[b, c1] - satz[a, c1] - satz[b, c0] + satz[a, c0]) / s
                if zm < z[i, j]:
                    z[i, j] = zm
                    disp_extra[i, j] = 0.0
                    for ch in range(3):
                        normal[i, j, ch] = facing[ch]
            elif frac >= lost_frac:
                invalid[i, j] = True


@njit(cache=True)
def _field_height(hz, x0, y0, cell, x, y):
    """Bilinear height of a height field at world (x, y), m (clamped to the grid), as
    :meth:`~pour_gym.liquid.surface.HeightField.at`."""
    ny, nx = hz.shape
    fx = min(max((x - x0) / cell, 0.0), nx - 1.000001)
    fy = min(max((y - y0) / cell, 0.0), ny - 1.000001)
    j, i = int(fx), int(fy)
    a, b = fx - j, fy - i
    h = (1 - a) * (1 - b) * hz[i, j] + a * (1 - b) * hz[i, j + 1]
    h += (1 - a) * b * hz[i + 1, j] + a * b * hz[i + 1, j + 1]
    return h


@njit(cache=True)
def _field_gradient(hz, x0, y0, cell, x, y):
    """(dz/dx, dz/dy) of a height field at world (x, y): its nodes' central differences
    interpolated bilinearly (a normal that varies continuously across cells)."""
    ny, nx = hz.shape
    fx = min(max((x - x0) / cell, 0.0), nx - 1.000001)
    fy = min(max((y - y0) / cell, 0.0), ny - 1.000001)
    j, i = int(fx), int(fy)
    a, b = fx - j, fy - i
    gx = 0.0
    gy = 0.0
    for di in range(2):
        for dj in range(2):
            ii, jj = i + di, j + dj
            wgt = (a if dj else 1 - a) * (b if di else 1 - b)
            jl, jh = max(jj - 1, 0), min(jj + 1, nx - 1)
            il, ih = max(ii - 1, 0), min(ii + 1, ny - 1)
            gx += wgt * (hz[ii, jh] - hz[ii, jl]) / ((jh - jl) * cell)
            gy += wgt * (hz[ih, jj] - hz[il, jj]) / ((ih - il) * cell)
    return gx, gy


@njit(cache=True)
def field_pixels(
    C, rays, z, hz, x0, y0, cell, z_top, z_bot, floor, cup_pos, prof_z, prof_r, r_max, on, hit,
    nrm,
):  # fmt: skip
    """The pixels whose ray meets a height-field surface inside the cup before the rigid scene:
    where (depth along the optical axis, m) and the surface's normal there.

    Each ray is marched through the slab between the field's highest and lowest nodes in steps
    of at most half a cell across, and the first crossing is refined by regula falsi (Illinois)
    to 1e-8 m in height. A ray that passes the slab farther than the cup's widest radius from
    its axis is skipped unmarched.

    Args:
        C: (3,) camera centre, world, m. rays: (H, W, 3) pixel rays (unit forward component).
        z: (H, W) depth of the rigid scene along the optical axis, m (inf: nothing).
        hz, x0, y0, cell: The height field (:class:`~pour_gym.liquid.surface.HeightField`).
        z_top, z_bot: Its highest and lowest nodes, m. floor: World height of the cup's
            inner floor, m.
        cup_pos: (3,) cup origin, world, m. prof_z, prof_r: The cup's inner profile, m.
        r_max: The cup's widest inner radius, m.
        on: (H, W) int8 out: 1 where the ray meets the surface, else 0.
        hit: (H, W) out: depth of the crossing, m. nrm: (H, W, 3) out: unit normal there.

    Returns:
        The number of pixels that meet it.
    """
    h, w = z.shape
    ny, nx = hz.shape
    count = 0
    for i in range(h):
        for j in range(w):
            on[i, j] = 0
            dx, dy, dz = rays[i, j, 0], rays[i, j, 1], rays[i, j, 2]
            if dz >= 0.0:
                continue
            ta = (z_top + 1e-6 - C[2]) / dz
            tb = min((max(z_bot, floor) - 1e-6 - C[2]) / dz, z[i, j] - 1e-4)
            if tb <= ta or tb <= 0.0:
                continue
            ta = max(ta, 0.0)
            # The ray's closest approach to the cup's axis within the slab (a segment).
            ax, ay = C[0] + ta * dx - cup_pos[0], C[1] + ta * dy - cup_pos[1]
            bx, by = C[0] + tb * dx - cup_pos[0], C[1] + tb * dy - cup_pos[1]
            ex, ey = bx - ax, by - ay
            ee = ex * ex + ey * ey
            u = min(max(-(ax * ex + ay * ey) / ee, 0.0), 1.0) if ee > 0.0 else 0.0
            cx, cy = ax + u * ex, ay + u * ey
            if cx * cx + cy * cy > r_max * r_max:
                continue
            across = math.sqrt(dx * dx + dy * dy)
            n = int(math.ceil((tb - ta) * across / (0.5 * cell))) + 1
            step = (tb - ta) / n
            t0 = t1 = ta
            found = False
            for k in range(1, n + 1):
                t1 = ta + k * step
                px, py = C[0] + t1 * dx, C[1] + t1 * dy
                f1 = C[2] + t1 * dz - _field_height(hz, x0, y0, cell, px, py)
                if f1 <= 0.0:
                    found = True
                    break
                t0 = t1
            if not found:
                continue
            # Regula falsi with the Illinois step (the bracket's stale end halved): the field is
            # bilinear within a cell, so a few steps bring the crossing under 1e-8 m.
            lo, hi = t0, t1
            flo = C[2] + lo * dz - _field_height(hz, x0, y0, cell, C[0] + lo * dx, C[1] + lo * dy)
            fhi = f1
            side = 0
            t = hi
            for _ in range(12):
                t = (lo * fhi - hi * flo) / (fhi - flo) if fhi != flo else 0.5 * (lo + hi)
                ft = C[2] + t * dz - _field_height(hz, x0, y0, cell, C[0] + t * dx, C[1] + t * dy)
                if abs(ft) < 1e-8:
                    break
                if ft > 0.0:
                    lo, flo = t, ft
                    if side == 1:
                        fhi *= 0.5
                    side = 1
                else:
                    hi, fhi = t, ft
                    if side == -1:
                        flo *= 0.5
                    side = -1
            px, py, pz = C[0] + t * dx, C[1] + t * dy, C[2] + t * dz
            ex, ey = px - cup_pos[0], py - cup_pos[1]
            if math.sqrt(ex * ex + ey * ey) >= _interp(pz - floor, prof_z, prof_r):
                continue
            gx, gy = _field_gradient(hz, x0, y0, cell, px, py)
            ln = math.sqrt(gx * gx + gy * gy + 1.0)
            nrm[i, j, 0], nrm[i, j, 1], nrm[i, j, 2] = -gx / ln, -gy / ln, 1.0 / ln
            hit[i, j] = t
            on[i, j] = 1
            count += 1
    return count


@njit(cache=True)
def draw_field_opaque(on, hit, nrm, color, z, normal, rgb):
    """Draw an opaque height-field surface into the frame, in place: depth, normal, flat
    colour."""
    h, w = on.shape
    for i in range(h):
        for j in range(w):
            if on[i, j]:
                z[i, j] = hit[i, j]
                for ch in range(3):
                    normal[i, j, ch] = nrm[i, j, ch]
                    rgb[i, j, ch] = color[ch]


@njit(cache=True)
def field_refraction(
    C,
    rays,
    on,
    hit,
    nrm,
    n_l,
    cup_pos,
    floor,
    bottom_radius,
    prof_z,
    prof_r,
    projector,
    R,
    focal,
    color,
    disp_extra,
    normal,
    rgb,
    invalid,
):
    """Draw a transparent height-field surface into the frame, in place: the disparity the
    device measures for each pixel whose ray enters it (see :func:`refraction_trace`).

    The camera ray refracts at the surface's local normal (Snell) and meets the cup's floor or
    wall at P. The projector's ray to P is found by Fermat's principle on the plane tangent to
    the surface where the camera ray entered: for a plane the path lies in the plane holding
    the projector, P and the plane's normal, so the flat surface's one-dimensional solve
    applies in the plane's own frame. A ray that refracts upward, a tangent plane the projector
    does not see from above leaves the pixel invalid.
    """
    h, w = on.shape
    eta = 1.0 / n_l
    for i in range(h):
        for j in range(w):
            if on[i, j] == 0:
                continue
            for ch in range(3):
                rgb[i, j, ch] = np.uint8(0.7 * rgb[i, j, ch] + 0.3 * 255 * color[ch])
            ln = math.sqrt(rays[i, j, 0] ** 2 + rays[i, j, 1] ** 2 + rays[i, j, 2] ** 2)
            dx, dy, dz = rays[i, j, 0] / ln, rays[i, j, 1] / ln, rays[i, j, 2] / ln
            t = hit[i, j]
            sx, sy, sz = (
                C[0] + t * rays[i, j, 0],
                C[1] + t * rays[i, j, 1],
                C[2] + t * rays[i, j, 2],
            )
            nx, ny, nz = nrm[i, j, 0], nrm[i, j, 1], nrm[i, j, 2]
            cos_i = -(dx * nx + dy * ny + dz * nz)
            k = eta * cos_i - math.sqrt(max(1.0 - eta * eta * (1.0 - cos_i * cos_i), 0.0))
            tx, ty, tz = eta * dx + k * nx, eta * dy + k * ny, eta * dz + k * nz
            if tz >= -1e-9:
                invalid[i, j] = True
                continue
            s_floor = (floor - sz) / tz
            px, py, pz = sx + s_floor * tx, sy + s_floor * ty, sz + s_floor * tz
            ox, oy, oz = 0.0, 0.0, 1.0
            ex, ey = px - cup_pos[0], py - cup_pos[1]
            if ex * ex + ey * ey > bottom_radius * bottom_radius:
                s = wall_hit(
                    sx - cup_pos[0],
                    sy - cup_pos[1],
                    sz - floor,
                    tx,
                    ty,
                    tz,
                    s_floor,
                    prof_z,
                    prof_r,
                )
                px, py, pz = sx + s * tx, sy + s * ty, sz + s * tz
                rx, ry = px - cup_pos[0], py - cup_pos[1]
                lr = math.sqrt(rx * rx + ry * ry)
                ox, oy, oz = -rx / lr, -ry / lr, 0.0
            # The tangent plane's frame: heights along its normal, distances across it.
            H1 = (projector[0] - sx) * nx + (projector[1] - sy) * ny + (projector[2] - sz) * nz
            if H1 <= 1e-6:
                invalid[i, j] = True
                continue
            H2 = max((sx - px) * nx + (sy - py) * ny + (sz - pz) * nz, 1e-9)
            fpx, fpy, fpz = projector[0] - H1 * nx, projector[1] - H1 * ny, projector[2] - H1 * nz
            fqx, fqy, fqz = px + H2 * nx, py + H2 * ny, pz + H2 * nz
            hx, hy, hzv = fqx - fpx, fqy - fpy, fqz - fpz
            D = math.sqrt(hx * hx + hy * hy + hzv * hzv)
            x = D * H1 / (H1 + H2)
            for _ in range(8):
                r1 = math.sqrt(x * x + H1 * H1)
                r2 = math.sqrt((D - x) * (D - x) + H2 * H2)
                g = x / r1 - n_l * (D - x) / r2
                dg = H1 * H1 / (r1 * r1 * r1) + n_l * H2 * H2 / (r2 * r2 * r2)
                x = min(max(x - g / dg, 0.0), D)
            f = x / max(D, 1e-12)
            qx = fpx + f * hx - projector[0]
            qy = fpy + f * hy - projector[1]
            qz = fpz + f * hzv - projector[2]
            xp = (qx * R[0, 0] + qy * R[1, 0] + qz * R[2, 0]) / (
                qx * R[0, 2] + qy * R[1, 2] + qz * R[2, 2]
            )
            xc = (dx * R[0, 0] + dy * R[1, 0] + dz * R[2, 0]) / (
                dx * R[0, 2] + dy * R[1, 2] + dz * R[2, 2]
            )
            disp_extra[i, j] = focal * (xc - xp)
            normal[i, j, 0], normal[i, j, 1], normal[i, j, 2] = ox, oy, oz


@njit(cache=True)
def match_window(on, disp, ok, win_px, spread_px, out, bad):
    """The disparity the device matches for each pixel of a liquid surface: the median of the
    sub-ray disparities over its correlation window, invalid where they spread.

    A block matcher finds the shift that best aligns the pattern over a window. A slanted
    surface shifts the pattern linearly across the window and still matches at the centre's
    shift; a rippled, lensing one (a crater under a stream) shifts parts of it every which way,
    and where those shifts spread by more than about a pixel there is no clear peak. So each
    sub-ray's disparity is carried to the centre along the pixel's own gradient (central
    differences of its neighbours' disparities), and the pixel takes their median; their
    spread (interquartile range / 1.349, a standard deviation robust to a few stray sub-rays)
    decides the match. The window's sub-rays are the 3 x 3 pixel rays at its centre, edges and
    corners (``win_px // 2`` px apart) that meet the surface. Where the disparities vary
    linearly (a flat or sloping surface) every carried sample is the centre's value, so the
    pixel keeps its own.

    Args:
        on: (H, W) int8, the pixels whose ray meets the surface.
        disp: (H, W) each such pixel's own disparity, px. ok: (H, W) bool, whether it has one
            (a transparent ray refracted upward has none).
        win_px: Window side, px (odd). spread_px: Largest spread that still matches, px.
        out: (H, W) out: the matched disparity where ``on`` and not ``bad``.
        bad: (H, W) bool out: the pixels of the surface with no match (fewer than half of the
            window's surface sub-rays have a disparity, or they spread).
    """
    h, w = on.shape
    step = win_px // 2
    vals = np.empty(9)
    for i in range(h):
        for j in range(w):
            bad[i, j] = False
            if not on[i, j]:
                continue
            gu = _slope(disp, ok, i, j, 0, 1)
            gv = _slope(disp, ok, i, j, 1, 0)
            n = 0
            m = 0
            for di in range(-1, 2):
                ii = i + di * step
                if ii < 0 or ii >= h:
                    continue
                for dj in range(-1, 2):
                    jj = j + dj * step
                    if jj < 0 or jj >= w or not on[ii, jj]:
                        continue
                    m += 1
                    if ok[ii, jj]:
                        # Insertion into the sorted samples (at most 9).
                        d = disp[ii, jj] - gu * (dj * step) - gv * (di * step)
                        k = n
                        while k > 0 and vals[k - 1] > d:
                            vals[k] = vals[k - 1]
                            k -= 1
                        vals[k] = d
                        n += 1
            if n == 0 or 2 * n < m:
                bad[i, j] = True
                continue
            # The median, and the interquartile range (linear interpolation, as np.percentile).
            med = vals[n // 2] if n % 2 else 0.5 * (vals[n // 2 - 1] + vals[n // 2])
            q1, q3 = _sorted_quantile(vals, n, 0.25), _sorted_quantile(vals, n, 0.75)
            if q3 - q1 > 1.349 * spread_px:
                bad[i, j] = True
                continue
            out[i, j] = med


@njit(cache=True)
def _sorted_quantile(vals, n, q):
    """The q-quantile of the first n values of a sorted array (linear interpolation)."""
    x = q * (n - 1)
    k = int(x)
    if k >= n - 1:
        return vals[n - 1]
    return vals[k] + (x - k) * (vals[k + 1] - vals[k])


@njit(cache=True)
def _slope(disp, ok, i, j, di, dj):
    """The disparity's gradient at (i, j) along (di, dj), px per px: the central difference of
    its two neighbours, one-sided where one lacks a disparity, 0 where both do."""
    h, w = disp.shape
    ia, ja, ib, jb = i - di, j - dj, i + di, j + dj
    a = 0 <= ia < h and 0 <= ja < w and ok[ia, ja]
    b = 0 <= ib < h and 0 <= jb < w and ok[ib, jb]
    c = ok[i, j]
    if a and b:
        return 0.5 * (disp[ib, jb] - disp[ia, ja])
    if b and c:
        return disp[ib, jb] - disp[i, j]
    if a and c:
        return disp[i, j] - disp[ia, ja]
    return 0.0
