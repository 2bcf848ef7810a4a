"""The flow liquid's substeps as one compiled call per control step.

The same model as :meth:`pour_gym.liquid.flow.FlowLiquid._substep` (kept there in numpy as the
reference, ``FlowConfig(compiled=False)``): tank level from the tilt table, lagged head,
Torricelli outflow over the wetted opening, one ballistic parcel per substep, landing, spill and
overflow. The speed trick is only that: the 24 substeps of a control step run in one numba call
over preallocated parcel arrays (order kept, so the drawn stream is the same), instead of some
forty small numpy calls each.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

G = 9.81


@njit(cache=True)
def _interp(x, xp, fp):
    """np.interp for one x (xp non-decreasing; clamped at the ends)."""
    n = len(xp)
    if x <= xp[0]:
        return fp[0]
    if x >= xp[n - 1]:
        return fp[n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:  # last index with xp[lo] <= x
        mid = (lo + hi) // 2
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    return fp[lo] + (fp[hi] - fp[lo]) * (x - xp[lo]) / (xp[hi] - xp[lo])


@njit(cache=True)
def _level(theta, volume, dtheta, levels, vols):
    x = min(max(theta, 0.0), math.pi) / dtheta
    i = min(int(x), levels.shape[0] - 2)
    w = x - i
    a = _interp(volume, vols[i], levels[i])
    b = _interp(volume, vols[i + 1], levels[i + 1])
    return (1.0 - w) * a + w * b


@njit(cache=True)
def advance(
    Rs,
    ts,
    dt,
    st,
    lip_prev,
    P,
    V,
    VOL,
    FATE,
    n,
    a,
    zr,
    cd_phi,
    lag,
    u,
    dtheta,
    levels,
    vols,
    cup_pos,
    cup_rim_z,
    cup_open_r,
    cup_floor_z,
    prof_z,
    prof_r,
    hs,
    hvols,
    capacity_ml,
    stream_r,
):
    """Advance the flow liquid through the substep poses ``Rs`` (k, 3, 3), ``ts`` (k, 3).

    State, updated in place: ``st`` = [bottle ml, cup ml, spilled ml, head m, lip_prev set],
    ``lip_prev`` (3,), parcels ``P``, ``V`` (cap, 3), ``VOL`` (cap,), ``FATE`` (cap,) of which
    the first ``n`` are live. The arrays hold at least ``n + k`` rows. Returns the new ``n``.
    """
    k_lag = 1.0 if lag <= 0.0 else 1.0 - math.exp(-dt / lag)
    nq = len(u)
    for step in range(Rs.shape[0]):
        R, t = Rs[step], ts[step]
        theta = math.acos(min(1.0, max(-1.0, R[2, 2])))
        bottle_ml = st[0]
        if bottle_ml <= 0.0:
            h_eq = -1.0
        else:
            lip_h = -a * math.sin(theta) + zr * math.cos(theta)
            h_eq = _level(theta, bottle_ml, dtheta, levels, vols) - lip_h
        st[3] += k_lag * (h_eq - st[3])
        head = st[3]
        # Outflow over the wetted part of the opening (midpoint rule across the chord range).
        q, yc, speed = 0.0, -a, 0.0
        if head > 0.0:
            s = max(math.sin(theta), 1e-6)
            top = min(a, -a + head / s)
            dy = (top + a) / nq
            area, flux, moment = 0.0, 0.0, 0.0
            for m in range(nq):
                y = -a + (top + a) * u[m]
                width = 2.0 * math.sqrt(max(a * a - y * y, 0.0))
                depth = max(head - s * (y + a), 0.0)
                area += width * dy
                flux += width * math.sqrt(2.0 * G * depth) * dy
                moment += width * y * dy
            if area > 0.0:
                q = cd_phi * flux
                yc = moment / area
                speed = q / area
        out_ml = min(q * dt * 1e6, bottle_ml)
        lip = np.empty(3)
        low = np.empty(3)
        for c in range(3):
            lip[c] = R[c, 1] * yc + R[c, 2] * zr + t[c]
            low[c] = R[c, 1] * (-a) + R[c, 2] * zr + t[c]
        lip_v = np.zeros(3)
        if st[4] > 0.0:
            for c in range(3):
                lip_v[c] = (low[c] - lip_prev[c]) / dt
        lip_prev[:] = low
        st[4] = 1.0
        n = _fly(
            dt,
            P,
            V,
            VOL,
            FATE,
            n,
            st,
            cup_pos,
            cup_rim_z,
            cup_open_r,
            cup_floor_z,
            prof_z,
            prof_r,
            hs,
            hvols,
            capacity_ml,
            stream_r,
        )
        if out_ml > 0.0:
            st[0] -= out_ml
            ax, ay, az = R[0, 2], R[1, 2], min(R[2, 2], 0.0)  # never upwards over the lip
            ln = max(math.sqrt(ax * ax + ay * ay + az * az), 1e-12)
            P[n, 0], P[n, 1], P[n, 2] = lip[0], lip[1], lip[2]
            V[n, 0] = lip_v[0] + speed * ax / ln
            V[n, 1] = lip_v[1] + speed * ay / ln
            V[n, 2] = lip_v[2] + speed * az / ln
            VOL[n] = out_ml
            FATE[n] = 0
            if lip[2] <= cup_pos[2] + cup_rim_z:
                FATE[n] = _fate(P[n], cup_pos, cup_open_r)
            n += 1
    return n


@njit(cache=True)
def _fate(p, cup_pos, cup_open_r):
    """Inside the rim the cup (1), outside spilled (2)."""
    rho = math.hypot(p[0] - cup_pos[0], p[1] - cup_pos[1])
    return 1 if rho < cup_open_r else 2


@njit(cache=True)
def _fly(
    dt,
    P,
    V,
    VOL,
    FATE,
    n,
    st,
    cup_pos,
    cup_rim_z,
    cup_open_r,
    cup_floor_z,
    prof_z,
    prof_r,
    hs,
    hvols,
    capacity_ml,
    stream_r,
):
    if n == 0:
        return 0
    rim = cup_pos[2] + cup_rim_z
    # The surface before this substep's landings (height function of the cup's volume).
    s = _interp(st[1] * 1e-6, hvols, hs) if st[1] > 0.0 else 0.0
    surface = cup_pos[2] + cup_floor_z + s
    landed, spilt = 0.0, 0.0
    keep = 0
    for i in range(n):
        V[i, 2] -= G * dt
        for c in range(3):
            P[i, c] += V[i, c] * dt
        if FATE[i] == 0 and P[i, 2] <= rim:
            FATE[i] = _fate(P[i], cup_pos, cup_open_r)
        if FATE[i] == 1:
            # Inside the cup a parcel keeps its course until it meets the wall, then runs down.
            dx, dy, dz = P[i, 0] - cup_pos[0], P[i, 1] - cup_pos[1], P[i, 2] - cup_pos[2]
            rho = math.hypot(dx, dy)
            r_max = max(_interp(max(dz - cup_floor_z, 0.0), prof_z, prof_r) - stream_r, 0.0)
            if rho > r_max:
                P[i, 0] = cup_pos[0] + dx * r_max / rho
                P[i, 1] = cup_pos[1] + dy * r_max / rho
                V[i, 0] = 0.0
                V[i, 1] = 0.0
        gone = False
        if FATE[i] == 1 and P[i, 2] <= surface:
            landed += VOL[i]
            gone = True
        elif FATE[i] == 2 and P[i, 2] <= 0.0:
            spilt += VOL[i]
            gone = True
        if not gone:
            if keep != i:  # compact in order (the drawn stream follows the parcels' order)
                for c in range(3):
                    P[keep, c] = P[i, c]
                    V[keep, c] = V[i, c]
                VOL[keep] = VOL[i]
                FATE[keep] = FATE[i]
            keep += 1
    if landed > 0.0 or spilt > 0.0:
        st[1] += landed
        st[2] += spilt
        over = st[1] - capacity_ml
        if over > 0.0:
            st[1] -= over
            st[2] += over
    return keep


@njit(cache=True)
def crater_field(gx, gy, cx, cy, width, depth, level, ax, ay, r_s, dry, out):
    """The crater's height field (see :meth:`pour_gym.liquid.surface.CraterModel.field`) in
    one pass: ``level - depth (bump - mean)`` with the Gaussian bump of ``width`` (m) at
    (cx, cy), its mean over the nodes inside radius ``r_s`` of the cup's axis (ax, ay), and no
    node below ``dry`` (m). ``gx``, ``gy``: (n, n) node positions, m. out: (n, n)."""
    n0, n1 = gx.shape
    inv = -0.5 / (width * width)
    total = 0.0
    count = 0
    for i in range(n0):
        for j in range(n1):
            dx, dy = gx[i, j] - cx, gy[i, j] - cy
            b = math.exp(inv * (dx * dx + dy * dy))
            out[i, j] = b
            ex, ey = gx[i, j] - ax, gy[i, j] - ay
            if ex * ex + ey * ey < r_s * r_s:
                total += b
                count += 1
    mean = total / count if count else 0.0
    for i in range(n0):
        for j in range(n1):
            out[i, j] = max(level - depth * (out[i, j] - mean), dry)
