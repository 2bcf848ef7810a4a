"""The free surface of the liquid in the cup as the camera sees it: a height field.

Both liquid models describe their surface the same way (:class:`HeightField`): world heights on
a square grid of nodes over the cup's floor, bilinear between nodes, below the floor where the
cup is dry. The particle liquid reconstructs it every frame from its particles
(:class:`ParticleSurface`); the reduced-order liquid draws a crater and its rebound under the
stream on its flat level (:class:`CraterModel`, fitted to the particles by ``pour-gym
fit-flow``). Nothing here reads the cup's volume: the surface is the liquid's own.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from pour_gym.liquid import flow_kernels
from pour_gym.world.geometry import Container

#: How far below the floor a dry node lies, m: a camera ray meets the floor before it.
DRY_DEPTH = 0.001


@dataclass(frozen=True)
class HeightField:
    """Heights of the liquid surface over a square grid of nodes (the cup stands upright).

    Attributes:
        x0, y0: World position of node (0, 0), m.
        cell: Node spacing, m (node (i, j) lies at x0 + j cell, y0 + i cell).
        z: (ny, nx) world height of the surface at each node, m; a dry node lies
            :data:`DRY_DEPTH` below the cup's floor.
        floor_z: World height of the cup's inner floor, m.
    """

    x0: float
    y0: float
    cell: float
    z: np.ndarray
    floor_z: float

    def at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear height at world points (x, y), m (clamped to the grid)."""
        ny, nx = self.z.shape
        fx = np.clip((np.asarray(x) - self.x0) / self.cell, 0.0, nx - 1.000001)
        fy = np.clip((np.asarray(y) - self.y0) / self.cell, 0.0, ny - 1.000001)
        j, i = fx.astype(int), fy.astype(int)
        a, b = fx - j, fy - i
        z = self.z
        return (
            (1 - a) * (1 - b) * z[i, j]
            + a * (1 - b) * z[i, j + 1]
            + (1 - a) * b * z[i + 1, j]
            + a * b * z[i + 1, j + 1]
        )

    def wet(self) -> np.ndarray:
        """(ny, nx) bool: the nodes where liquid stands."""
        return self.z > self.floor_z


def _grid(cup: Container, cup_xy: np.ndarray, cell: float) -> tuple[float, float, int]:
    """Node (0, 0) and the node count per side of a grid covering the cup's widest opening."""
    r = float(max(cup.profile_r)) + cell
    n = int(np.ceil(2 * r / cell)) + 1
    return float(cup_xy[0] - r), float(cup_xy[1] - r), n


def wall_floor_z(cup: Container, rho: np.ndarray) -> np.ndarray:
    """Height above the inner floor at which the flared wall reaches radius ``rho``, m (0 over
    the floor itself)."""
    pr, pz = np.asarray(cup.profile_r, float), np.asarray(cup.profile_z, float)
    return np.where(rho <= pr[0], 0.0, np.interp(rho, pr, pz))


class ParticleSurface:
    """The particles' free surface in a cup: which particles are the liquid's body, and the
    height field over them.

    Particles are binned into vertical columns one spacing wide; in each column the body is
    the particles stacked from the column's bottom (the floor, or the flared wall) with no gap
    wider than ``gap`` spacings; a particle above a gap is falling or splashing (the camera
    sees it as the stream), as is a particle still falling fast. A column's height is its top
    body particle plus ``offset`` spacings; the nodes (half a spacing apart) take the
    Gaussian-weighted mean (standard deviation ``sigma`` spacings, over about two spacings) of
    the columns' heights after a 3 x 3 median (a perched particle is not the surface),
    weighted by whether a column holds liquid, and are dry where less than ``wet_weight`` of
    the kernel's weight holds liquid.

    Args:
        cup: The cup's geometry. cup_pos: (3,) world position of its frame (upright), m.
        spacing: Particle spacing, m.
        offset: Height of the surface above the top particles' centres, in spacings.
        gap: Widest vertical gap inside the body, in spacings.
        sigma: The smoothing kernel's standard deviation, in spacings.
        wet_weight: Least share of the kernel's weight on wet columns for a wet node.
        falling: Downward speed above which a particle is the stream, not the body, m/s
            (the liquid at rest jitters at ~3 mm/s; a stream lands at ~1-2 m/s).
    """

    def __init__(
        self,
        cup: Container,
        cup_pos: np.ndarray,
        spacing: float,
        offset: float = 0.5,
        gap: float = 1.8,
        sigma: float = 1.0,
        wet_weight: float = 0.35,
        falling: float = 0.5,
    ) -> None:
        self.cup = cup
        self.cup_pos = np.asarray(cup_pos, float)
        self.spacing = float(spacing)
        self.gap = gap * spacing
        self.offset = offset * spacing
        self.wet_weight = wet_weight
        self.falling = falling
        self.floor = float(self.cup_pos[2] + cup.floor_z)
        # Columns one spacing wide, nodes half a spacing apart, over the same square.
        self.col_x0, self.col_y0, self.n_col = _grid(cup, self.cup_pos, spacing)
        self.x0, self.y0, self.n_node = _grid(cup, self.cup_pos, 0.5 * spacing)
        cc = np.arange(self.n_col) * spacing
        cx, cy = np.meshgrid(self.col_x0 + cc + 0.5 * spacing, self.col_y0 + cc + 0.5 * spacing)
        nc = np.arange(self.n_node) * 0.5 * spacing
        nx, ny = np.meshgrid(self.x0 + nc, self.y0 + nc)
        d2 = (nx.ravel()[:, None] - cx.ravel()[None]) ** 2
        d2 = d2 + (ny.ravel()[:, None] - cy.ravel()[None]) ** 2
        s2 = (sigma * spacing) ** 2
        w = np.exp(-0.5 * d2 / s2)
        w[d2 > 9.0 * s2] = 0.0
        # Columns outside the cup's widest circle never hold liquid: left out of the weights.
        inside = np.hypot(cx - self.cup_pos[0], cy - self.cup_pos[1]).ravel() < max(cup.profile_r)
        self._cols = np.flatnonzero(inside)
        w = w[:, self._cols]
        self._w = w
        self._w_sum = np.maximum(w.sum(1), 1e-12)
        rho = np.hypot(cx.ravel() - self.cup_pos[0], cy.ravel() - self.cup_pos[1])
        # The column's bottom: the floor, or the wall where it flares past the floor's radius.
        self._col_bottom = self.floor + wall_floor_z(cup, np.maximum(rho - 0.5 * spacing, 0.0))

    def _median3(self, top: np.ndarray) -> np.ndarray:
        """Each wet column's height replaced by the median over the wet columns of its 3 x 3
        neighbourhood: a particle perched a spacing above its neighbours moves no node."""
        n = self.n_col
        grid = np.where(np.isfinite(top), top, np.nan).reshape(n, n)
        pad = np.pad(grid, 1, constant_values=np.nan)
        stack = np.stack([pad[i : i + n, j : j + n] for i in range(3) for j in range(3)])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN neighbourhoods: dry
            med = np.nanmedian(stack, axis=0)
        return np.where(np.isfinite(grid), med, -np.inf).ravel()

    def split(self, x: np.ndarray, v: np.ndarray) -> tuple[HeightField, np.ndarray]:
        """The height field of particles ``x`` (the cup region's, world, m; velocities ``v``,
        m/s) and the mask of those that are not its body (falling or splashing)."""
        sp = self.spacing
        if not len(x):
            dry = np.full((self.n_node, self.n_node), self.floor - DRY_DEPTH)
            return HeightField(self.x0, self.y0, 0.5 * sp, dry, self.floor), np.zeros(0, bool)
        # The stream still falling into the liquid is not its surface: a particle going down
        # faster than ``falling`` m/s is left out of the body whatever lies below it.
        loose = v[:, 2] < -self.falling
        if loose.any():
            field, rest = self.split(x[~loose], v[~loose])
            out = np.ones(len(x), bool)
            out[~loose] = rest
            return field, out
        n_col = self.n_col
        ix = np.clip(((x[:, 0] - self.col_x0) / sp).astype(np.int64), 1, n_col - 2)
        iy = np.clip(((x[:, 1] - self.col_y0) / sp).astype(np.int64), 1, n_col - 2)
        col = iy * n_col + ix
        z = x[:, 2]
        # The body is found per neighbourhood of 3 x 3 columns (one column holds too few
        # particles of a settled, unordered liquid for its gaps to tell): each particle is
        # counted in the nine neighbourhoods around it.
        off = (np.arange(-1, 2)[:, None] * n_col + np.arange(-1, 2)[None]).ravel()
        hood = (col[None] + off[:, None]).ravel()
        zh = np.tile(z, 9)
        order = np.lexsort((zh, hood))
        cs, zs = hood[order], zh[order]
        start = np.r_[True, cs[1:] != cs[:-1]]
        broken = np.r_[np.inf, np.diff(zs)] > self.gap
        # The lowest particle must rest on the bottom (its centre within two spacings of
        # it): liquid falling over a dry spot is not the body.
        broken[start] = zs[start] - self._col_bottom[cs[start]] > 2.0 * sp
        first = np.maximum.accumulate(np.where(start, np.arange(len(cs)), 0))
        cb = np.cumsum(broken)
        in_body = cb - (cb[first] - broken[first]) == 0
        body_top = np.full(n_col * n_col, -np.inf)
        np.maximum.at(body_top, cs[in_body], zs[in_body])
        body = z <= body_top[col] + 1e-12
        top = np.full(n_col * n_col, -np.inf)
        np.maximum.at(top, col[body], z[body] + self.offset)
        top = self._median3(top)[self._cols]
        wet = np.isfinite(top)
        wsum = self._w @ wet.astype(float)
        h = self._w @ np.where(wet, top, 0.0)
        share = wsum / self._w_sum
        zn = np.where(share >= self.wet_weight, h / np.maximum(wsum, 1e-12), self.floor - DRY_DEPTH)
        field = HeightField(
            self.x0, self.y0, 0.5 * sp, zn.reshape(self.n_node, self.n_node), self.floor
        )
        return field, ~body


@dataclass(frozen=True)
class CraterConfig:
    """The reduced-order liquid's surface under the stream: a Gaussian crater whose depth is a
    damped oscillator forced by the stream's momentum flux where it lands, volume-conserving
    (the level away from the crater rises by what the crater displaces).

    Attributes:
        gain: Steady crater depth per unit momentum flux, m per (m^4 / s^2) (depth = gain *
            Q v, Q the landing volume rate m^3/s and v the landing speed m/s).
        frequency_hz: Natural frequency of the crater's depth, Hz.
        damping: Damping ratio of the crater's depth.
        width: Standard deviation of the crater, m.
        flat: Depth below which the surface is drawn flat, m.
    """

    gain: float = 0.0
    frequency_hz: float = 3.0
    damping: float = 0.5
    width: float = 0.01
    flat: float = 1e-5

    def __post_init__(self) -> None:
        if self.gain < 0 or self.frequency_hz <= 0 or self.damping <= 0 or self.width <= 0:
            raise ValueError(
                "crater gain must be >= 0 and frequency_hz, damping and width > 0, got "
                f"{self.gain}, {self.frequency_hz}, {self.damping}, {self.width}"
            )


class CraterModel:
    """The crater's state and the height field it draws (see :class:`CraterConfig`).

    Args:
        config: The constants. cup: The cup. cup_pos: (3,) world position of its frame, m.
        cell: Node spacing of the drawn field, m.
    """

    def __init__(
        self, config: CraterConfig, cup: Container, cup_pos: np.ndarray, cell: float = 0.0025
    ) -> None:
        self.config = config
        self.cup = cup
        self.cup_pos = np.asarray(cup_pos, float)
        self.cell = cell
        self.x0, self.y0, self.n = _grid(cup, self.cup_pos, cell)
        g = np.arange(self.n) * cell
        self._gx, self._gy = np.meshgrid(self.x0 + g, self.y0 + g)
        self.floor = float(self.cup_pos[2] + cup.floor_z)
        self._transitions: dict[float, np.ndarray] = {}
        self.reset()

    def reset(self) -> None:
        """A flat surface at rest."""
        self.depth = 0.0
        self.rate = 0.0
        self.xy = self.cup_pos[:2].copy()

    def advance(self, flux: float, xy: np.ndarray | None, dt: float) -> None:
        """Advance the crater's depth by ``dt`` s under the momentum flux ``flux`` (m^4/s^2)
        landing at world ``xy`` (None: nothing lands; the crater keeps its place), exactly:
        the oscillator's state about its steady depth goes through its transition matrix."""
        if xy is not None:
            self.xy = np.asarray(xy, float)
        target = self.config.gain * flux
        a = self._transition(dt)
        d, r = self.depth - target, self.rate
        self.depth = target + a[0, 0] * d + a[0, 1] * r
        self.rate = a[1, 0] * d + a[1, 1] * r

    def _transition(self, dt: float) -> np.ndarray:
        """exp(M dt) of the oscillator x'' = -w^2 x - 2 zeta w x' (kept per dt)."""
        if dt not in self._transitions:
            from scipy.linalg import expm

            cfg = self.config
            w = 2 * np.pi * cfg.frequency_hz
            m = np.array([[0.0, 1.0], [-w * w, -2.0 * cfg.damping * w]])
            self._transitions[dt] = expm(m * dt)
        return self._transitions[dt]

    def field(self, level_z: float, surface_mm: float) -> HeightField | None:
        """The surface around the flat ``level_z`` (world, m; ``surface_mm`` above the floor),
        or None while it is flat."""
        cfg = self.config
        if abs(self.depth) < cfg.flat or surface_mm <= 0:
            return None
        # Volume conserving: the crater's displaced volume (its bump's mean over the surface)
        # raises the rest of the surface.
        z = np.empty_like(self._gx)
        flow_kernels.crater_field(
            self._gx, self._gy, float(self.xy[0]), float(self.xy[1]), cfg.width,
            float(self.depth), float(level_z), float(self.cup_pos[0]), float(self.cup_pos[1]),
            float(self.cup.inner_radius(surface_mm * 1e-3)), self.floor - DRY_DEPTH, z,
        )  # fmt: skip
        return HeightField(self.x0, self.y0, self.cell, z, self.floor)
