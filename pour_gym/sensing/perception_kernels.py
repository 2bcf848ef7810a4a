"""Compiled kernel of the per-step measurement: the liquid region of a depth crop in one pass.

The same selection as the numpy formulation it replaces in
:meth:`~pour_gym.sensing.perception.LiquidHeightEstimator.measure` (back-project the valid
pixels, height above the table plane, distance from the cup's axis in the plane, keep those
within the reduced diameter and between the table and the rim), without the intermediate
(M, 3) arrays. Sums are accumulated in the pixels' raster order, so the means agree with
numpy's to rounding (~1e-15 relative).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def liquid_region(depth, u0, v0, cx, cy, focal, normal, offset, center, e1, e2, r_max, h_max):
    """Statistics of the points of a depth crop inside the liquid region.

    Args:
        depth: (H, W) depth along the optical axis, m (0 = invalid); pixel (0, 0) is full-frame
            pixel (u0, v0). cx, cy, focal: full-frame intrinsics, px.
        normal: (3,) table normal, camera frame; offset: plane offset, m (height = p . n - off).
        center: (3,) rim centre on the table plane, camera frame, m. e1, e2: (3,) in-plane axes.
        r_max: Largest distance from the cup's axis, m. h_max: Rim height above the table, m.

    Returns:
        (points selected, their mean height above the table in m, the standard deviation of
        their heights in m, (3,) their mean point in the camera frame in m); zeros when none.
    """
    h, w = depth.shape
    k = 0
    sh = sh2 = sx = sy = sz = 0.0
    # hypot (a library call) only where the squared distance is within 1e-9 of r_max's:
    # elsewhere it decides the same, hypot being within an ulp of the square root.
    r_lo, r_hi = r_max * r_max * (1.0 - 1e-9), r_max * r_max * (1.0 + 1e-9)
    for i in range(h):
        for j in range(w):
            z = np.float64(depth[i, j])
            if not z > 0.0:
                continue
            x = (j + u0 - cx) * z / focal
            y = (i + v0 - cy) * z / focal
            hh = x * normal[0] + y * normal[1] + z * normal[2] - offset
            if not (hh < h_max and hh > -0.01):
                continue
            rx, ry, rz = x - center[0], y - center[1], z - center[2]
            a = rx * e1[0] + ry * e1[1] + rz * e1[2]
            b = rx * e2[0] + ry * e2[1] + rz * e2[2]
            q = a * a + b * b
            if q > r_hi or (q >= r_lo and math.hypot(a, b) >= r_max):
                continue
            k += 1
            sh += hh
            sh2 += hh * hh
            sx += x
            sy += y
            sz += z
    sp = np.array([sx, sy, sz])
    sd = 0.0
    if k:
        sh /= k
        sp /= k
        sd = math.sqrt(max(sh2 / k - sh * sh, 0.0))
    return k, sh, sd, sp


@njit(cache=True)
def valid_points(depth, u0, v0, cx, cy, focal):
    """(M, 3) camera-frame points of the valid pixels of a depth image, m, in raster order
    (``DepthFrame.points_camera``).

    Args:
        depth: (H, W) depth along the optical axis, m (0 = invalid); pixel (0, 0) is full-frame
            pixel (u0, v0). cx, cy, focal: full-frame intrinsics, px.
    """
    h, w = depth.shape
    n = 0
    for i in range(h):
        for j in range(w):
            n += depth[i, j] > 0
    out = np.empty((n, 3))
    k = 0
    for i in range(h):
        for j in range(w):
            z = np.float64(depth[i, j])
            if z > 0.0:
                out[k, 0] = (j + u0 - cx) * z / focal
                out[k, 1] = (i + v0 - cy) * z / focal
                out[k, 2] = z
                k += 1
    return out


@njit(cache=True)
def ransac_plane(pts, sub, idx, tol):
    """The best plane through three of ``pts`` for each row of ``idx`` (hypotheses), scored by
    the number of ``sub`` points within ``tol`` (m). Degenerate triples are skipped.

    Returns:
        ((3,) unit normal, offset m: the plane p . n = offset, inliers in ``sub``); inliers -1
        when every triple was degenerate.
    """
    best_n = -1
    best = np.zeros(3)
    best_off = 0.0
    for h in range(idx.shape[0]):
        a, b, c = pts[idx[h, 0]], pts[idx[h, 1]], pts[idx[h, 2]]
        ux, uy, uz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        vx, vy, vz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        ln = math.sqrt(nx * nx + ny * ny + nz * nz)
        if ln < 1e-9:
            continue
        nx, ny, nz = nx / ln, ny / ln, nz / ln
        n = 0
        for k in range(sub.shape[0]):
            d = (sub[k, 0] - a[0]) * nx + (sub[k, 1] - a[1]) * ny + (sub[k, 2] - a[2]) * nz
            n += abs(d) < tol
        if n > best_n:
            best_n = n
            best[0], best[1], best[2] = nx, ny, nz
            best_off = a[0] * nx + a[1] * ny + a[2] * nz
    return best, best_off, best_n


@njit(cache=True)
def plane_inlier_moments(pts, nrm, off, tol, max_points):
    """Mean and scatter matrix of the inliers of the plane ``p . nrm = off`` (within ``tol``,
    m), taking every k-th inlier so that at most about ``max_points`` are used (the least-squares
    refinement of the RANSAC plane: its normal is the scatter's least eigenvector).

    Returns:
        (inliers used, (3,) mean, (3, 3) scatter of the used inliers about their mean).
    """
    m = pts.shape[0]
    count = 0
    for k in range(m):
        count += abs(pts[k, 0] * nrm[0] + pts[k, 1] * nrm[1] + pts[k, 2] * nrm[2] - off) < tol
    step = max(1, count // max_points)
    mean = np.zeros(3)
    used = 0
    seen = 0
    for k in range(m):
        if abs(pts[k, 0] * nrm[0] + pts[k, 1] * nrm[1] + pts[k, 2] * nrm[2] - off) < tol:
            if seen % step == 0:
                for c in range(3):
                    mean[c] += pts[k, c]
                used += 1
            seen += 1
    scatter = np.zeros((3, 3))
    if used == 0:
        return 0, mean, scatter
    mean /= used
    seen = 0
    for k in range(m):
        if abs(pts[k, 0] * nrm[0] + pts[k, 1] * nrm[1] + pts[k, 2] * nrm[2] - off) < tol:
            if seen % step == 0:
                for r in range(3):
                    for c in range(3):
                        scatter[r, c] += (pts[k, r] - mean[r]) * (pts[k, c] - mean[c])
            seen += 1
    return used, mean, scatter


@njit(cache=True)
def ransac_circle(xy, idx, tol, r_min, r_max):
    """The best circle through three of the 2-D points ``xy`` for each row of ``idx``, of radius
    in (r_min, r_max] m, scored by the number of points within ``tol`` (m) of it.

    Returns:
        (centre x, centre y, radius, inliers); inliers -1 when no triple gave such a circle.
    """
    best_n = -1
    bx_, by_, br_ = 0.0, 0.0, 0.0
    for h in range(idx.shape[0]):
        ax, ay = xy[idx[h, 0], 0], xy[idx[h, 0], 1]
        bx, by = xy[idx[h, 1], 0], xy[idx[h, 1], 1]
        cx, cy = xy[idx[h, 2], 0], xy[idx[h, 2], 1]
        d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
        if abs(d) < 1e-15:
            continue  # collinear
        a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
        ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
        uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
        r = math.hypot(ax - ux, ay - uy)
        if r <= r_min or r > r_max:
            continue
        n = 0
        for k in range(xy.shape[0]):
            n += abs(math.hypot(xy[k, 0] - ux, xy[k, 1] - uy) - r) < tol
        if n > best_n:
            best_n, bx_, by_, br_ = n, ux, uy, r
    return bx_, by_, br_, best_n
