"""The numpy reference of the camera's per-pixel work: the device model, the liquid surface and
its refraction trace and the normals of a rendered depth map.

:class:`~pour_gym.sensing.camera.RGBDSensor` uses it with ``CameraConfig(renderer="tinyrenderer")``
and for full frames of a moving scene; by default the same steps run compiled
(:mod:`pour_gym.sensing.raycast`, :mod:`pour_gym.sensing.liquid_kernels`), and
``tests/test_sensing.py`` holds the two paths together.
"""

from __future__ import annotations

import numpy as np
from scipy import special

from pour_gym.sensing.liquid_kernels import wall_hit
from pour_gym.sensing.raycast import (
    ANGLE_CAP_DEG,
    AXIAL_BASE,
    AXIAL_GRAZING,
    AXIAL_GRAZING_FROM_DEG,
    AXIAL_QUADRATIC,
    AXIAL_Z0,
    BLOCK_WEIGHT,
    LATERAL_BASE,
    LATERAL_SLOPE,
    WHITE_WEIGHT,
)


def sigma_axial(z: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Axial depth noise of a Kinect v1, m (Nguyen, Izadi & Lovell 2012), z in m, theta in rad."""
    th = np.minimum(theta, np.radians(ANGLE_CAP_DEG))
    s = AXIAL_BASE + AXIAL_QUADRATIC * (z - AXIAL_Z0) ** 2
    grazing = AXIAL_GRAZING * th**2 / (np.sqrt(z) * (np.pi / 2 - th) ** 2)
    return s + np.where(th > np.radians(AXIAL_GRAZING_FROM_DEG), grazing, 0.0)


def sigma_lateral(theta: np.ndarray) -> np.ndarray:
    """Lateral noise, px (Nguyen, Izadi & Lovell 2012)."""
    th = np.minimum(theta, np.radians(ANGLE_CAP_DEG))
    return LATERAL_BASE + LATERAL_SLOPE * th / (np.pi / 2 - th)


class NumpyReference:
    """The numpy half of :class:`~pour_gym.sensing.camera.RGBDSensor` (a mixin: it reads the
    sensor's ``config``, ``C``, ``R``, ``projector``, ``scene``, ``cup`` and ``liquid``)."""

    def _surface(self, zs, win, rays, z, normal, rgb, disp_extra) -> None:
        """Composite the liquid surface at world height ``zs`` (m) into the frame, in place
        (the numpy reference of :meth:`_surface_compiled`)."""
        t = (zs - self.C[2]) / rays[..., 2]  # camera depth of the surface along each ray
        hit = self.C + t[..., None] * rays
        local = self.scene.cup_pose.inverse_apply(hit.reshape(-1, 3)).reshape(hit.shape)
        rho = np.hypot(local[..., 0], local[..., 1])
        r_in = self.cup.inner_radius(zs - self.scene.cup_pose.position[2] - self.cup.floor_z)
        on = (t > 0) & (t < z - 1e-4) & (rho < r_in)
        if self.liquid.transparent:
            # The trace depends only on the surface height and the pixels: reuse it while
            # the surface rests.
            key = (round(zs, 7), win, on.tobytes())
            if key in self._trace_cache:
                disp, nz = self._trace_cache[key]
            else:
                disp, nz = self._trace_transparent(rays[on], zs)
                self._trace_cache[key] = (disp, nz)
            disp_extra[on] = disp
            normal[on] = nz
            rgb[on] = (0.7 * rgb[on] + 0.3 * 255 * np.asarray(self.liquid.color)).astype(np.uint8)
        else:
            z[on] = t[on]
            normal[on] = (0.0, 0.0, 1.0)
            rgb[on] = (255 * np.asarray(self.liquid.color)).astype(np.uint8)

    def _normals(self, z: np.ndarray, rays: np.ndarray) -> np.ndarray:
        pts = self.C + np.where(np.isfinite(z), z, 0.0)[..., None] * rays
        du = np.zeros_like(pts)
        dv = np.zeros_like(pts)
        du[:, 1:-1] = pts[:, 2:] - pts[:, :-2]
        dv[1:-1] = pts[2:] - pts[:-2]
        nrm = np.cross(du, dv)
        ln = np.linalg.norm(nrm, axis=-1, keepdims=True)
        nrm = np.where(ln > 0, nrm / np.maximum(ln, 1e-12), np.array([0.0, 0.0, 1.0]))
        # Face the camera.
        flip = np.sum(nrm * rays, axis=-1) > 0
        nrm[flip] *= -1
        return nrm

    def _trace_transparent(self, rays: np.ndarray, zs: float) -> tuple[np.ndarray, np.ndarray]:
        """Disparity (px) the device measures for camera rays entering a transparent liquid.

        Returns the disparities and the normals of the surfaces the refracted rays reach.
        """
        cfg = self.config
        n_l = self.liquid.refractive_index
        d = rays / np.linalg.norm(rays, axis=-1, keepdims=True)
        t = (zs - self.C[2]) / d[:, 2]
        S = self.C + t[:, None] * d
        # Snell at the horizontal surface, normal +z.
        eta = 1.0 / n_l
        cos_i = -d[:, 2]
        sin2_t = eta**2 * (1.0 - cos_i**2)
        dt = eta * d + (eta * cos_i - np.sqrt(1.0 - sin2_t))[:, None] * np.array([0.0, 0.0, 1.0])
        # Meet the floor, or the wall if it comes first.
        cp = self.scene.cup_pose.position
        floor = cp[2] + self.cup.floor_z
        s_floor = (floor - S[:, 2]) / dt[:, 2]
        P = S + s_floor[:, None] * dt
        nrm = np.tile([0.0, 0.0, 1.0], (len(P), 1))
        rho_f = np.hypot(P[:, 0] - cp[0], P[:, 1] - cp[1])
        wall = rho_f > self.cup.bottom_radius
        if np.any(wall):
            Sw, dw = S[wall], dt[wall]
            # The exact cone crossing per ray (the kernel's formula, run by Python).
            pz, pr = np.asarray(self.cup.profile_z, float), np.asarray(self.cup.profile_r, float)
            hi = np.array(
                [
                    wall_hit.py_func(q[0] - cp[0], q[1] - cp[1], q[2] - floor, *v, sf, pz, pr)
                    for q, v, sf in zip(Sw, dw, s_floor[wall], strict=True)
                ]
            )
            P[wall] = Sw + hi[:, None] * dw
            radial = P[wall, :2] - cp[:2]
            nrm[wall, :2] = -radial / np.linalg.norm(radial, axis=1, keepdims=True)
            nrm[wall, 2] = 0.0
        # Projector ray to P through the surface (Fermat): in the vertical plane through the
        # projector and P, find the crossing x with x / |(x, H1)| = n (D - x) / |(D - x, H2)|.
        proj = self.projector
        H1 = proj[2] - zs
        H2 = np.maximum(zs - P[:, 2], 0.0)
        hvec = P[:, :2] - proj[:2]
        D = np.linalg.norm(hvec, axis=1)
        # g(x) = sin(a) - n sin(b) rises monotonically in x: Newton from the straight-line
        # crossing, kept inside [0, D] (converges to ~1e-9 m in a few steps).
        H2s = np.maximum(H2, 1e-9)
        x = D * H1 / (H1 + H2s)
        for _ in range(6):
            r1 = np.hypot(x, H1)
            r2 = np.hypot(D - x, H2s)
            g = x / r1 - n_l * (D - x) / r2
            dg = H1**2 / r1**3 + n_l * H2s**2 / r2**3
            x = np.clip(x - g / dg, 0.0, D)
        Sp = np.empty_like(P)
        Sp[:, :2] = proj[:2] + (x / np.maximum(D, 1e-12))[:, None] * hvec
        Sp[:, 2] = zs
        dp = Sp - proj
        r, fwd = self.R[:, 0], self.R[:, 2]
        xc = (d @ r) / (d @ fwd)
        xp = (dp @ r) / (dp @ fwd)
        return cfg.focal_px * (xc - xp), nrm

    def _device_numpy(
        self, z, rays, normal, disp_extra, invalid, rng, w_out, win=None
    ) -> np.ndarray:
        """The device model in numpy (see ``RGBDSensor._device``), on the whole frame every
        time (``win`` is the compiled path's key to what it keeps)."""
        cfg = self.config
        fb = cfg.focal_px * cfg.baseline
        finite = np.isfinite(z) & (z > 0)
        zf = np.where(finite, z, 1.0)
        disp = np.where(disp_extra > 0, disp_extra, fb / zf)
        d_unit = rays / np.linalg.norm(rays, axis=-1, keepdims=True)
        theta = np.arccos(np.clip(-np.sum(normal * d_unit, axis=-1), -1.0, 1.0))
        z_app = fb / np.maximum(disp, 1e-6)
        # Shadows are geometry: computed on the noise-free disparity.
        shadow = self._shadow(disp, finite)
        h, w = z.shape
        if cfg.noise:
            sig_d = sigma_axial(z_app, theta) * fb / z_app**2
            b = cfg.noise_block
            block = rng.standard_normal(((h + b - 1) // b, (w + b - 1) // b))
            block = np.repeat(np.repeat(block, b, 0), b, 1)[:h, :w]
            white = rng.standard_normal((h, w))
            disp = disp + sig_d * (BLOCK_WEIGHT * block + WHITE_WEIGHT * white)
            # Lateral noise: each pixel reports a neighbour's measurement.
            # The sample position jitters by round(N(0, (sigma_L / 2)^2)) px, clipped to +-1:
            # one pixel to a side with probability P(N(0, 1) > 1 / sigma_L), drawn from 32
            # random bits per axis.
            p = 0.5 * special.erfc(1.0 / (sigma_lateral(theta) * np.sqrt(2.0)))
            bits = rng.bit_generator.random_raw((h, w))
            u_ = (bits & np.uint64(0xFFFFFFFF)) * 2.0**-32
            v_ = (bits >> np.uint64(32)) * 2.0**-32
            du = np.where(u_ < p, -1, np.where(u_ >= 1.0 - p, 1, 0))
            dv = np.where(v_ < p, -1, np.where(v_ >= 1.0 - p, 1, 0))
            vv = np.clip(np.arange(h)[:, None] + dv, 0, h - 1)
            uu = np.clip(np.arange(w)[None, :] + du, 0, w - 1)
            disp = disp[vv, uu]
            theta = theta[vv, uu]
            finite = finite[vv, uu]
            invalid = invalid[vv, uu]
            shadow = shadow[vv, uu]
        disp_q = np.round(disp / cfg.subpixel) * cfg.subpixel
        depth = fb / np.maximum(disp_q, 1e-6)
        bad = invalid | ~finite | (theta > np.radians(cfg.grazing_deg))
        bad |= (depth < cfg.z_min) | (depth > cfg.z_max)
        bad |= shadow
        bad |= self._edges(np.where(finite, fb / np.maximum(disp_q, 1e-6), np.inf))
        return np.where(bad, 0.0, depth)[:, :w_out]

    @staticmethod
    def _shadow(disp: np.ndarray, finite: np.ndarray) -> np.ndarray:
        # The projector sits to the camera's right: a point's projector column is u - disparity.
        # Scanning right to left, a point whose projector column lies beyond the smallest one
        # seen to its right is hidden from the projector by that nearer surface.
        h, w = disp.shape
        up = np.arange(w)[None, :] - np.where(finite, disp, -1e9)
        run = np.minimum.accumulate(up[:, ::-1], axis=1)[:, ::-1]
        prev = np.concatenate([run[:, 1:], np.full((h, 1), np.inf)], axis=1)
        return up > prev + 1.0

    def _edges(self, depth: np.ndarray) -> np.ndarray:
        jump = self.config.edge_jump
        d = np.where(np.isfinite(depth), depth, 1e3)
        e = np.zeros(d.shape, bool)
        dh = np.abs(np.diff(d, axis=1)) > jump
        dv = np.abs(np.diff(d, axis=0)) > jump
        e[:, 1:] |= dh
        e[:, :-1] |= dh
        e[1:] |= dv
        e[:-1] |= dv
        return e
