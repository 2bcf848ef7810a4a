"""A side view of the world for people (``render()``, ``pour-gym record``): the rigid scene by
TinyRenderer with the liquid drawn into it.

The camera looks along the wrist axis (+x), so the bottle tilts in the image plane. The particle
liquid is drawn as discs of its particles' radius, the flow liquid as its parcels in flight and
the cup's contents as a filled profile up to the level; both are depth-tested against the scene.
"""

from __future__ import annotations

import numpy as np

from pour_gym.sim.world import PourWorld

#: Side camera, world frame, m: eye, target; vertical field of view, deg.
SIDE_EYE = (-0.75, 0.06, 0.16)
SIDE_TARGET = (0.0, 0.06, 0.12)
SIDE_FOV_DEG = 30.0


class SideView:
    """Renders :class:`~pour_gym.sim.world.PourWorld` from the side.

    Args:
        world: The world to draw.
        width, height: Image size, px.
    """

    def __init__(self, world: PourWorld, width: int = 320, height: int = 320) -> None:
        self.world = world
        self.width, self.height = int(width), int(height)
        eye, target = np.array(SIDE_EYE), np.array(SIDE_TARGET)
        f = target - eye
        f /= np.linalg.norm(f)
        r = np.cross(f, [0.0, 0.0, 1.0])
        r /= np.linalg.norm(r)
        d = np.cross(f, r)
        self._basis = np.stack([r, d, f], axis=1)  # camera axes (right, down, forward)
        self._eye = eye
        self.near, self.far = 0.1, 3.0
        t = self.near * np.tan(np.radians(SIDE_FOV_DEG) / 2)
        aspect = self.width / self.height
        scene = world.scene
        self._view = scene.view_matrix(eye, target, (0.0, 0.0, 1.0))
        self._proj = scene.projection_matrix(-t * aspect, t * aspect, -t, t, self.near, self.far)
        self._focal = (self.height / 2) / np.tan(np.radians(SIDE_FOV_DEG) / 2)

    def _project(self, pts: np.ndarray):
        cam = (pts - self._eye) @ self._basis
        z = cam[:, 2]
        u = (self.width - 1) / 2 + self._focal * cam[:, 0] / z
        v = (self.height - 1) / 2 + self._focal * cam[:, 1] / z
        return u, v, z

    def render(self) -> np.ndarray:
        """(H, W, 3) uint8 image of the scene and the liquid."""
        w = self.world
        rgb, buf, seg = w.scene.render(self.width, self.height, self._view, self._proj)
        rgb = rgb.copy()
        n, f = self.near, self.far
        zbuf = f * n / (f - (f - n) * buf.astype(np.float64))
        zbuf[seg < 0] = np.inf
        # The camera axis points almost along +x, so depth ~ distance along it.
        color = (255 * np.asarray(w.liquid_props.color)).astype(np.uint8)
        liquid = w.liquid
        self._splat(rgb, zbuf, liquid.positions(), liquid.particle_radius, color, through=0.35)
        self._fill_cup(rgb, zbuf, color)
        return rgb

    def _splat(self, rgb, zbuf, pts, radius, color, through) -> None:
        if not len(pts):
            return
        u, v, z = self._project(pts)
        rad = np.maximum(1, np.round(radius * self._focal / z)).astype(int)
        ui, vi = np.round(u).astype(int), np.round(v).astype(int)
        r = int(rad.max())
        for du in range(-r, r + 1):
            for dv in range(-r, r + 1):
                uu, vv = ui + du, vi + dv
                ok = (du * du + dv * dv <= rad * rad) & (uu >= 0) & (uu < self.width)
                ok &= (vv >= 0) & (vv < self.height)
                uu, vv, zz = uu[ok], vv[ok], z[ok]
                # Liquid behind a wall of the (partly transparent) containers still shows.
                front = zz < zbuf[vv, uu] + through
                rgb[vv[front], uu[front]] = color

    def _fill_cup(self, rgb, zbuf, color) -> None:
        """The cup's contents up to the level, for liquids without particles in the cup."""
        w = self.world
        if np.any(w.liquid.regions() == 2) or w.volumes().cup_ml <= 0:
            return
        cup, cp = w.cup, w.scene.cup_pose.position
        h = float(cup.height_mm(w.volumes().cup_ml)) * 1e-3
        zs = np.linspace(0.0, h, 12)
        ys = np.linspace(-1.0, 1.0, 40)
        zz, yy = np.meshgrid(zs, ys)
        rr = cup.inner_radius(zz) * yy
        pts = np.stack([np.zeros(zz.size), rr.ravel(), (zz + cup.floor_z).ravel()], 1) + cp
        self._splat(rgb, zbuf, pts, 0.004, color, through=0.2)
