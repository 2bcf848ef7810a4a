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
        (points selected, their mean height above the table in m, (3,) their mean point in the
        camera frame in m); zeros when none.
    """
    h, w = depth.shape
    k = 0
    sh = 0.0
    sp = np.zeros(3)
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
            if (
                math.hypot(
                    rx * e1[0] + ry * e1[1] + rz * e1[2], rx * e2[0] + ry * e2[1] + rz * e2[2]
                )
                >= r_max
            ):
                continue
            k += 1
            sh += hh
            sp[0] += x
            sp[1] += y
            sp[2] += z
    if k:
        sh /= k
        sp /= k
    return k, sh, sp
