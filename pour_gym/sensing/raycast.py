"""Compiled kernels of the fast camera path: an analytic ray caster of the rigid scene and the
structured-light device model.

The scene seen in the per-step crop around the cup is the table plane and two surfaces of
revolution (the cup and the bottle), each the revolved wall cross-section of
:meth:`~pour_gym.world.geometry.Container.wall_segments` -- the same profile the mesh that
TinyRenderer draws is made from. A ray meets a revolved segment where a quadratic in the ray
parameter vanishes (a cone, or a plane for a horizontal segment), so a crop is cast in a fraction
of the time TinyRenderer needs to raster the meshes; ``tests/test_sensing.py`` holds the two to
the same depths and invalid masks.

Speed tricks live only here: numba, one pass per pixel, bounding-cylinder culling per body (a
moving body cast only on the pixels of its bounding box's projection, :func:`box_pixels`; the
body's transform and its segments' constants computed once per body, not per pixel), and the
device model's per-pixel work fused into one loop (the lateral jitter without branches: it is
random, so a branch on it is mispredicted half the time). The random numbers come from the caller
(the env's ``np_random``), so the noise draws are the same as the numpy path's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

BODY_NONE, BODY_TABLE = -1, 0
# The device's noise model, written once for this compiled path and the numpy reference
# (:mod:`pour_gym.sensing.camera_numpy` reads them from here). Axial noise of a Kinect v1
# (Nguyen, Izadi & Lovell 2012), m: AXIAL_BASE + AXIAL_QUADRATIC (z - AXIAL_Z0)^2, plus
# AXIAL_GRAZING th^2 / (sqrt(z) (pi/2 - th)^2) beyond AXIAL_GRAZING_FROM_DEG; lateral noise,
# px: LATERAL_BASE + LATERAL_SLOPE th / (pi/2 - th); both with the angle capped at
# ANGLE_CAP_DEG. The disparity noise is BLOCK_WEIGHT x a draw shared by a block of pixels
# (the correlation window) + WHITE_WEIGHT x a draw of its own (variance 0.8^2 + 0.6^2 = 1).
AXIAL_BASE = 0.0012
AXIAL_QUADRATIC = 0.0019
AXIAL_Z0 = 0.4
AXIAL_GRAZING = 0.0001
AXIAL_GRAZING_FROM_DEG = 60.0
LATERAL_BASE = 0.8
LATERAL_SLOPE = 0.035
ANGLE_CAP_DEG = 89.0
BLOCK_WEIGHT = 0.8
WHITE_WEIGHT = 0.6
_TWO_M32 = 2.0**-32


@njit(cache=True)
def _segment_table(segs, nseg):
    """Per segment of a revolved (rho, z) polygon, what :func:`_hit_revolved` needs of it that
    does not depend on the ray: horizontal (1.0) or not, then for a horizontal one its height
    and radius range, for a cone rho = a + k z its k, a and height range."""
    tab = np.empty((nseg, 5))
    for s in range(nseg):
        r0, z0, r1, z1 = segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3]
        if abs(z1 - z0) < 1e-12:
            tab[s, 0], tab[s, 1], tab[s, 2], tab[s, 3] = 1.0, z0, min(r0, r1), max(r0, r1)
        else:
            k = (r1 - r0) / (z1 - z0)
            tab[s, 0], tab[s, 1], tab[s, 2] = 0.0, k, r0 - k * z0
            tab[s, 3], tab[s, 4] = min(z0, z1), max(z0, z1)
    return tab


@njit(cache=True)
def _hit_revolved(ox, oy, oz, dx, dy, dz, tab, t_best):
    """Nearest ray parameter > 0 (below ``t_best``) on a revolved (rho, z) polygon, body frame,
    given as its :func:`_segment_table`.

    Returns (t, index of the segment hit or -1).
    """
    best, which = t_best, -1
    for s in range(tab.shape[0]):
        if tab[s, 0] == 1.0:
            # A horizontal annulus (floor, rim, bottom) at height z0.
            if abs(dz) < 1e-12:
                continue
            t = (tab[s, 1] - oz) / dz
            if t <= 1e-6 or t >= best:
                continue
            px, py = ox + t * dx, oy + t * dy
            rho = math.sqrt(px * px + py * py)
            if tab[s, 2] - 1e-9 <= rho <= tab[s, 3] + 1e-9:
                best, which = t, s
            continue
        # A cone rho = a + k z between z0 and z1: (ox + t dx)^2 + (oy + t dy)^2 = (a + k z)^2.
        k, a = tab[s, 1], tab[s, 2]
        m = a + k * oz
        qa = dx * dx + dy * dy - k * k * dz * dz
        qb = 2.0 * (ox * dx + oy * dy - k * dz * m)
        qc = ox * ox + oy * oy - m * m
        zlo, zhi = tab[s, 3], tab[s, 4]
        if abs(qa) < 1e-14:
            if abs(qb) < 1e-14:
                continue
            roots = (-qc / qb, -1.0)
        else:
            disc = qb * qb - 4.0 * qa * qc
            if disc < 0.0:
                continue
            sq = math.sqrt(disc)
            roots = ((-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa))
        for t in roots:
            if t <= 1e-6 or t >= best:
                continue
            z = oz + t * dz
            if z < zlo - 1e-9 or z > zhi + 1e-9 or a + k * z < 0.0:
                continue
            best, which = t, s
    return best, which


@njit(cache=True)
def cast_table(C, rays, table_lo, table_hi, out_z, out_body):
    """Cast every pixel's ray onto the table top (the plane z = 0), nothing else.

    Args:
        C: (3,) camera centre, world, m.
        rays: (H, W, 3) world ray directions with unit forward component (point = C + z ray).
        table_lo, table_hi: (2,) x, y bounds of the table top, m.
        out_z: (H, W) depth along the optical axis, m (inf: nothing).
        out_body: (H, W) ``BODY_TABLE`` where the table is hit, ``BODY_NONE`` elsewhere.
    """
    h, w = out_z.shape
    for i in range(h):
        for j in range(w):
            dxw, dyw, dzw = rays[i, j, 0], rays[i, j, 1], rays[i, j, 2]
            best = np.inf
            body = BODY_NONE
            if dzw < 0.0:
                t = -C[2] / dzw
                px, py = C[0] + t * dxw, C[1] + t * dyw
                if table_lo[0] <= px <= table_hi[0] and table_lo[1] <= py <= table_hi[1]:
                    best, body = t, BODY_TABLE
            out_z[i, j] = best
            out_body[i, j] = body


@njit(cache=True)
def cast_bodies(C, rays, segs, nseg, rot, pos, bound, first_id, z, body, rows, cols):
    """Cast every pixel's ray at revolved bodies over what is already in ``z``: a body's hit
    replaces a pixel only when it is nearer (so casting the table, then the cup, then the
    bottle gives the same frame as casting all at once).

    Args:
        C: (3,) camera centre, world, m. rays: (H, W, 3) as :func:`cast_table`.
        segs: (B, S, 4) wall cross-sections (rho0, z0, rho1, z1) of the B revolved bodies.
        nseg: (B,) segments per body. rot: (B, 3, 3) body-to-world rotations. pos: (B, 3).
        bound: (B, 3) bounding cylinder per body: radius, z min, z max (body frame), m.
        first_id: Body id of the first body (the others follow).
        z: (H, W) depth along the optical axis, m, updated in place.
        body: (H, W) body id per pixel, updated in place.
        rows, cols: (start, stop) of the pixels cast (the others are left as they are): the
            whole frame, or :func:`box_pixels` of the bodies.
    """
    # Body by body (each pixel still meets the bodies in order, so the same frame), the ray
    # origin in the body frame and the rotation read once per body.
    for b in range(segs.shape[0]):
        R = rot[b]
        r00, r01, r02 = R[0, 0], R[0, 1], R[0, 2]
        r10, r11, r12 = R[1, 0], R[1, 1], R[1, 2]
        r20, r21, r22 = R[2, 0], R[2, 1], R[2, 2]
        # Ray in the body frame: o = R^T (C - pos), d = R^T ray.
        ex, ey, ez = C[0] - pos[b, 0], C[1] - pos[b, 1], C[2] - pos[b, 2]
        ox = r00 * ex + r10 * ey + r20 * ez
        oy = r01 * ex + r11 * ey + r21 * ez
        oz = r02 * ex + r12 * ey + r22 * ez
        rad2, zlo, zhi = bound[b, 0] * bound[b, 0], bound[b, 1], bound[b, 2]
        oo = ox * ox + oy * oy - rad2
        tab, idb = _segment_table(segs[b], nseg[b]), first_id + b
        for i in range(rows[0], rows[1]):
            for j in range(cols[0], cols[1]):
                dxw, dyw, dzw = rays[i, j, 0], rays[i, j, 1], rays[i, j, 2]
                dx = r00 * dxw + r10 * dyw + r20 * dzw
                dy = r01 * dxw + r11 * dyw + r21 * dzw
                dz = r02 * dxw + r12 * dyw + r22 * dzw
                # Cull on the bounding cylinder: skip bodies whose cylinder the ray misses, or
                # crosses wholly above or below the body.
                qa = dx * dx + dy * dy
                if qa > 1e-14:
                    qb = ox * dx + oy * dy
                    disc = qb * qb - qa * oo
                    if disc < 0.0:
                        continue
                    sq = math.sqrt(disc)
                    za, zb = oz + dz * (-qb - sq) / qa, oz + dz * (-qb + sq) / qa
                    if max(za, zb) < zlo or min(za, zb) > zhi:
                        continue
                t, s = _hit_revolved(ox, oy, oz, dx, dy, dz, tab, z[i, j])
                if s < 0:
                    continue
                z[i, j] = t
                body[i, j] = idb


@njit(cache=True)
def box_pixels(C, R, focal, cx, cy, du, dv, rot, pos, bound, win):
    """The pixels whose rays can meet a revolved body: those whose sample point lies in the
    bounding box of the projections of its bounding cylinder's box, one pixel more to each side
    (a ray that meets the body meets that box, and the box projects into the hull of its
    corners when all of them lie in front of the camera; otherwise the whole window).

    Args:
        C: (3,) camera centre, world, m. R: (3, 3) camera-to-world rotation. focal: px.
        cx, cy: principal point, px. du, dv: the rays' sample offset from the pixel centres, px.
        rot, pos: the body's pose (body-to-world rotation (3, 3), origin (3,)).
        bound: (3,) its bounding cylinder: radius, z min, z max (body frame), m.
        win: (u0, v0, width, height) of the frame, full-frame px.

    Returns:
        (rows, cols): each (start, stop), clipped to the frame; empty when it misses the frame.
    """
    u0, v0, w, h = win[0], win[1], win[2], win[3]
    umin, umax, vmin, vmax = np.inf, -np.inf, np.inf, -np.inf
    for c in range(8):
        bx = bound[0] if c & 1 else -bound[0]
        by = bound[0] if c & 2 else -bound[0]
        bz = bound[2] if c & 4 else bound[1]
        ex = rot[0, 0] * bx + rot[0, 1] * by + rot[0, 2] * bz + pos[0] - C[0]
        ey = rot[1, 0] * bx + rot[1, 1] * by + rot[1, 2] * bz + pos[1] - C[1]
        ez = rot[2, 0] * bx + rot[2, 1] * by + rot[2, 2] * bz + pos[2] - C[2]
        xc = R[0, 0] * ex + R[1, 0] * ey + R[2, 0] * ez
        yc = R[0, 1] * ex + R[1, 1] * ey + R[2, 1] * ez
        zc = R[0, 2] * ex + R[1, 2] * ey + R[2, 2] * ez
        if zc < 1e-3:
            return (0, h), (0, w)
        u, v = xc * focal / zc + cx, yc * focal / zc + cy
        umin, umax = min(umin, u), max(umax, u)
        vmin, vmax = min(vmin, v), max(vmax, v)
    # Pixel j samples u0 + j + du: j from umin - u0 - du to umax - u0 - du.
    j0 = max(int(math.floor(umin - u0 - du)) - 1, 0)
    j1 = min(int(math.ceil(umax - u0 - du)) + 2, w)
    i0 = max(int(math.floor(vmin - v0 - dv)) - 1, 0)
    i1 = min(int(math.ceil(vmax - v0 - dv)) + 2, h)
    return (i0, max(i1, i0)), (j0, max(j1, j0))


@njit(cache=True)
def normals(C, z, rays, out):
    """Surface normals from the depth map by central differences, facing the camera (the same
    rule as the numpy path, so both paths grade grazing angles alike)."""
    h, w = z.shape
    for i in range(h):
        for j in range(w):
            if 0 < j < w - 1 and 0 < i < h - 1:
                za = z[i, j + 1] if np.isfinite(z[i, j + 1]) else 0.0
                zb = z[i, j - 1] if np.isfinite(z[i, j - 1]) else 0.0
                zc = z[i + 1, j] if np.isfinite(z[i + 1, j]) else 0.0
                zd = z[i - 1, j] if np.isfinite(z[i - 1, j]) else 0.0
                ux = za * rays[i, j + 1, 0] - zb * rays[i, j - 1, 0]
                uy = za * rays[i, j + 1, 1] - zb * rays[i, j - 1, 1]
                uz = za * rays[i, j + 1, 2] - zb * rays[i, j - 1, 2]
                vx = zc * rays[i + 1, j, 0] - zd * rays[i - 1, j, 0]
                vy = zc * rays[i + 1, j, 1] - zd * rays[i - 1, j, 1]
                vz = zc * rays[i + 1, j, 2] - zd * rays[i - 1, j, 2]
                nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
                ln = math.sqrt(nx * nx + ny * ny + nz * nz)
            else:
                ln = 0.0
            if ln > 0.0:
                nx, ny, nz = nx / ln, ny / ln, nz / ln
            else:
                nx, ny, nz = 0.0, 0.0, 1.0
            if nx * rays[i, j, 0] + ny * rays[i, j, 1] + nz * rays[i, j, 2] > 0.0:
                nx, ny, nz = -nx, -ny, -nz
            out[i, j, 0], out[i, j, 1], out[i, j, 2] = nx, ny, nz


@njit(cache=True)
def shade(normal, body, colors, light, out_rgb):
    """Flat Lambert colour: ``colors[body + 1] * (0.45 + 0.55 max(0, n . light))``, truncated
    to uint8 as ``ndarray.astype`` does.

    Args:
        normal: (H, W, 3) unit normals. body: (H, W) body ids (-1 none).
        colors: (B + 2, 3) colour per body id + 1, 0-255. light: (3,) unit light direction.
        out_rgb: (H, W, 3) uint8.
    """
    h, w = body.shape
    for i in range(h):
        for j in range(w):
            c = normal[i, j, 0] * light[0] + normal[i, j, 1] * light[1] + normal[i, j, 2] * light[2]
            s = 0.45 + 0.55 * min(max(c, 0.0), 1.0)
            k = body[i, j] + 1
            for ch in range(3):
                out_rgb[i, j, ch] = np.uint8(colors[k, ch] * s)


@njit(cache=True)
def _sigma_axial(z, th):
    # Nguyen, Izadi & Lovell (2012), as camera_numpy.sigma_axial.
    th = min(th, math.radians(ANGLE_CAP_DEG))
    s = AXIAL_BASE + AXIAL_QUADRATIC * (z - AXIAL_Z0) ** 2
    if th > math.radians(AXIAL_GRAZING_FROM_DEG):
        s += AXIAL_GRAZING * th * th / (math.sqrt(z) * (math.pi / 2 - th) ** 2)
    return s


@njit(cache=True)
def _sigma_lateral(th):
    th = min(th, math.radians(ANGLE_CAP_DEG))
    return LATERAL_BASE + LATERAL_SLOPE * th / (math.pi / 2 - th)


@njit(cache=True)
def device_geometry(
    z, rays, normal, disp_extra, invalid, fb, grazing, disp, sig, jump, flag, finite
):
    """The noise-free part of the device model, per pixel (it depends on the scene alone, so a
    static scene's can be kept and only the pixels that change redone).

    Args:
        z, rays, normal, disp_extra, invalid, fb, grazing: As :func:`device_report`.
        disp: (H, W) out: disparity, px. sig: (H, W) out: axial noise as disparity, px.
        jump: (H, W) out: probability that the lateral noise moves the sample by one pixel to
            either side, along each axis. flag: (H, W) out: invalid whatever the noise
            (invalid before the device, nothing there, grazing). finite: (H, W) out: a surface.
    """
    h, w = z.shape
    for i in range(h):
        for j in range(w):
            _geometry_pixel(
                z,
                rays,
                normal,
                disp_extra,
                invalid,
                fb,
                grazing,
                disp,
                sig,
                jump,
                flag,
                finite,
                i,
                j,
            )


@njit(cache=True)
def _geometry_pixel(
    z, rays, normal, disp_extra, invalid, fb, grazing, disp, sig, jump, flag, finite, i, j
):
    """:func:`device_geometry` of pixel (i, j)."""
    f = np.isfinite(z[i, j]) and z[i, j] > 0.0
    finite[i, j] = f
    d = disp_extra[i, j] if disp_extra[i, j] > 0.0 else fb / (z[i, j] if f else 1.0)
    disp[i, j] = d
    rx, ry, rz = rays[i, j, 0], rays[i, j, 1], rays[i, j, 2]
    ln = math.sqrt(rx * rx + ry * ry + rz * rz)
    c = -(normal[i, j, 0] * rx + normal[i, j, 1] * ry + normal[i, j, 2] * rz) / ln
    th = math.acos(min(1.0, max(-1.0, c)))
    za = fb / max(d, 1e-6)
    sig[i, j] = _sigma_axial(za, th) * fb / (za * za)
    # The sample position jitters by round(N(0, (sigma_L / 2)^2)) px, clipped to +-1:
    # one pixel to a side with probability P(N(0, 1) > 1 / sigma_L).
    jump[i, j] = 0.5 * math.erfc(1.0 / (_sigma_lateral(th) * math.sqrt(2.0)))
    flag[i, j] = invalid[i, j] or not f or th > grazing


@njit(cache=True)
def device_geometry_changed(
    z, rays, normal, disp_extra, invalid, fb, grazing, last, disp, sig, jump, flag, finite
):
    """:func:`device_geometry` redone only where a pixel's inputs differ from ``last``, the
    previous frame's ``(z, normal, disp_extra, invalid)`` per pixel ((H, W, 6), updated; NaN
    for none): a pixel whose inputs are the same keeps the same outputs, so the part of the
    frame that did not move (the table, the cup, a resting surface) is not redone. ``rays``,
    ``fb`` and ``grazing`` must be those of the frame the outputs were computed for.
    """
    h, w = z.shape
    for i in range(h):
        for j in range(w):
            zz, de, inv = z[i, j], disp_extra[i, j], 1.0 if invalid[i, j] else 0.0
            n0, n1, n2 = normal[i, j, 0], normal[i, j, 1], normal[i, j, 2]
            q = last[i, j]
            if (
                zz == q[0]
                and n0 == q[1]
                and n1 == q[2]
                and n2 == q[3]
                and de == q[4]
                and inv == q[5]
            ):
                continue
            q[0], q[1], q[2], q[3], q[4], q[5] = zz, n0, n1, n2, de, inv
            _geometry_pixel(
                z,
                rays,
                normal,
                disp_extra,
                invalid,
                fb,
                grazing,
                disp,
                sig,
                jump,
                flag,
                finite,
                i,
                j,
            )


@njit(cache=True)
def device_shadow(disp, finite, shadow):
    """Projector shadows (out: ``shadow``), on the noise-free disparity: the projector sits to
    the camera's right, a point's projector column is u - disparity; scanning right to left, a
    point whose projector column lies beyond the smallest one seen to its right is hidden."""
    h, w = disp.shape
    for i in range(h):
        run = np.inf
        for j in range(w - 1, -1, -1):
            up = j - (disp[i, j] if finite[i, j] else -1e9)
            shadow[i, j] = up > run + 1.0
            run = min(run, up)


@njit(cache=True)
def device_report(
    disp,
    sig,
    jump,
    flag,
    finite,
    shadow,
    fb,
    subpixel,
    z_min,
    z_max,
    edge_jump,
    noise,
    block,
    nb,
    white,
    bits_uv,
    w_out,
):
    """What the structured-light device reports from :func:`device_geometry` and
    :func:`device_shadow` on a frame: lateral and axial noise, quantisation, range, depth edges.
    With those two, the numpy path of ``RGBDSensor._device`` compiled (same formulas, same
    random numbers, drawn by the caller).

    Only the first ``w_out`` columns are reported; the columns to their right are the surfaces
    that can shadow them from the projector (it sits to the camera's right), read for that alone.

    Args:
        disp, sig, jump, flag, finite: (H, W) from :func:`device_geometry`, whose inputs are
            z: (H, W) depth along the optical axis, m (inf: nothing); rays: (H, W, 3) pixel
            rays; normal: (H, W, 3) surface normals; disp_extra: (H, W) disparity of refracted
            pixels, px (0: none); invalid: (H, W) pixels invalid before the device
            (transparent stream); grazing: rad. shadow: (H, W) from :func:`device_shadow`.
        fb: focal length x baseline, px m. subpixel: disparity step, px.
        z_min, z_max: valid range, m. edge_jump: depth jump of an edge, m.
        noise: whether to add noise. block: (H / nb, W / nb) standard normals of the correlated
            noise, nb its block size; white: (H, W) standard normals (white disparity noise);
            bits_uv: (H, W) uint64 random bits (the lateral jitter: low 32 in u, high 32 in v);
            both ``w_out`` columns wide.
        w_out: Columns reported (<= W).

    Returns:
        (H, w_out) reported depth, m (0 = invalid).
    """
    h, w = disp.shape
    out = np.empty((h, w_out))
    edge_d = np.empty((h, w_out))
    # Unsigned indices: numba checks a signed index for wraparound on every access.
    one, unb = np.uint64(1), np.uint64(nb)
    hm1, wm1, wo1 = np.uint64(h - 1), np.uint64(w - 1), np.uint64(w_out - 1)
    for i0 in range(h):
        i = np.uint64(i0)
        for j0 in range(w_out):
            j = np.uint64(j0)
            ii, jj = i, j
            if noise:
                # Lateral noise: the pixel reports a neighbour's (noisy) measurement.
                # 32 random bits per axis: below p one pixel back, above 1 - p one forward
                # (within the frame; a forward column may be a shadowing one). p < 1/2, so at
                # most one of the two moves applies; added as 0/1, not branched on.
                p = jump[i, j]
                bits = bits_uv[i, j]
                uu = (bits & np.uint64(0xFFFFFFFF)) * _TWO_M32
                uv = (bits >> np.uint64(32)) * _TWO_M32
                jj = j + np.uint64((uu >= 1.0 - p) & (j < wm1)) - np.uint64((uu < p) & (j > 0))
                ii = i + np.uint64((uv >= 1.0 - p) & (i < hm1)) - np.uint64((uv < p) & (i > 0))
            d = disp[ii, jj]
            if noise:
                # The draws cover the reported columns only: a sample moved into a shadowing
                # column (jj >= w_out) takes the last reported column's (indexing beyond it
                # read past the arrays' rows, and past their end on the last row).
                jn = jj if jj < wo1 else wo1
                d += sig[ii, jj] * (
                    BLOCK_WEIGHT * block[ii // unb, jn // unb] + WHITE_WEIGHT * white[ii, jn]
                )
            dq = np.round(d / subpixel) * subpixel
            depth = fb / max(dq, 1e-6)
            bad = flag[ii, jj] or depth < z_min or depth > z_max or shadow[ii, jj]
            out[i, j] = 0.0 if bad else depth
            edge_d[i, j] = depth if finite[ii, jj] else 1e3
    # Depth edges: neighbours whose depths (1e3 where nothing) jump by more than edge_jump.
    # In place: the test reads edge_d alone.
    for i0 in range(h):
        i = np.uint64(i0)
        for j0 in range(w_out):
            j = np.uint64(j0)
            e = edge_d[i, j]
            if j0 + 1 < w_out and abs(e - edge_d[i, j + one]) > edge_jump:
                out[i, j] = 0.0
                out[i, j + one] = 0.0
            if i0 + 1 < h and abs(e - edge_d[i + one, j]) > edge_jump:
                out[i, j] = 0.0
                out[i + one, j] = 0.0
    return out


@njit(cache=True, _nrt=False)
def systematic_error(depth, scale, bias):
    """The device's systematic error on a reported frame, in place: every valid depth (> 0, m)
    becomes ``depth * scale + bias`` (one pass; the numpy masked update of a crop costs ~30 us,
    a few % of a flow env step)."""
    h, w = depth.shape
    for i in range(h):
        for j in range(w):
            d = depth[i, j]
            if d > 0.0:
                depth[i, j] = d * scale + bias
