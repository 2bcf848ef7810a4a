"""A reduced-order liquid: the bottle as a tank draining over its lip, the stream as parcels.

:class:`FlowLiquid` implements the same :class:`~pour_gym.liquid.base.LiquidModel` interface as the
particle liquid at ~130 times its speed (~30 times for the whole env step, where the sensing
then dominates), for training and for quick evaluation runs:

* **Bottle.** The liquid in the bottle is at rest with a flat surface normal to gravity. Its
  level follows from the volume and the tilt through a table computed once per bottle from the
  radius profile (:func:`tank_table`): slice volumes of the cavity below a tilted plane. The head
  ``H`` is the level's height above the lowest point of the opening's lip.
* **Outflow.** Torricelli over the wetted part of the opening,
  ``Q = Cd * phi(nu) * integral sqrt(2 g depth) dA``, with the discharge coefficient ``Cd``, the
  viscous factor ``phi(nu) = 1 / (1 + k_nu (nu / nu_water - 1))`` and a first-order lag
  ``lag_s`` of the head behind its quasi-static value (the liquid needs time to run into the
  neck, and keeps draining from it a moment after the bottle turns back). The three constants
  are fitted against the particle liquid by ``pour-gym fit-flow`` and stored in
  ``pour_gym/data/flow.yml`` (the fitted lag is ~0.2 ms: the particles need none).
* **Stream.** One parcel per substep leaves the wetted part of the opening with the mean outflow
  speed plus the lip's own velocity and falls ballistically. A parcel that passes the cup's rim
  plane inside the rim goes to the cup when it reaches the surface (running down the wall if it
  meets it); outside, it is spilled when it reaches the table. Liquid above the cup's capacity
  overflows (spilled). The camera sees each parcel as a piece of the stream as thick as its
  flow (continuity: cross-section Q / v), down to the surface in the cup.
* **Cup.** A volume; its level is that of the cup's height function. Under the stream the
  camera sees a crater whose depth follows the stream's momentum flux where it lands as a
  damped oscillator (:class:`~pour_gym.liquid.surface.CraterModel`), its constants fitted by
  ``pour-gym fit-flow`` to the particles' reconstructed surfaces; flat at rest.

Not modelled: sloshing, splashing out of the cup, glugging (the particle liquid has no air
either).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import yaml

from pour_gym.liquid import flow_kernels as K
from pour_gym.liquid.base import LiquidModel, LiquidView, RegionVolumes
from pour_gym.liquid.surface import CraterConfig, CraterModel
from pour_gym.world.catalog import Liquid
from pour_gym.world.geometry import Container
from pour_gym.world.transforms import Pose, pose_arrays

FLOW_FILE = "flow.yml"
G = 9.81
NU_WATER = 1.0e-3 / 998.0  # m^2/s
#: Clearance of the stream at the cup wall, and the radius of a parcel drawn at rest, m (the
#: particle liquid's radius).
STREAM_RADIUS = 0.0025
#: Below this speed, m/s, a parcel's thickness is taken at this speed (a parcel leaving the lip
#: at rest would otherwise be drawn as wide as the opening).
MIN_STREAM_SPEED = 0.05


@dataclass(frozen=True)
class FlowConfig:
    """Constants of the reduced-order liquid.

    Attributes:
        discharge: Discharge coefficient Cd of the opening (water), dimensionless.
        viscous_drag: k_nu of the viscous factor phi = 1 / (1 + k_nu (nu / nu_water - 1)).
        lag_s: Time constant of the head behind its quasi-static value, s.
        table_angles: Tilt samples of the tank table over [0, pi] rad.
        table_levels: Level samples per tilt.
        slices: Axial slices of the bottle cavity in the table.
        quadrature: Points across the opening in the outflow integral.
        compiled: Advance with the compiled kernel (:mod:`pour_gym.liquid.flow_kernels`);
            False runs the numpy reference of the same model.
        crater: The surface's crater under the stream (what the camera sees).
    """

    discharge: float = 0.6
    viscous_drag: float = 0.0
    lag_s: float = 0.1
    table_angles: int = 181
    table_levels: int = 300
    slices: int = 400
    quadrature: int = 24
    compiled: bool = True
    crater: CraterConfig = field(default_factory=CraterConfig)

    def __post_init__(self) -> None:
        if not 0 < self.discharge <= 2:
            raise ValueError(f"discharge must be in (0, 2], got {self.discharge}")
        if self.viscous_drag < 0:
            raise ValueError(f"viscous_drag must be >= 0, got {self.viscous_drag}")
        if self.lag_s < 0:
            raise ValueError(f"lag_s must be >= 0 s, got {self.lag_s}")
        if min(self.table_angles, self.table_levels, self.slices, self.quadrature) < 8:
            raise ValueError("table_angles, table_levels, slices and quadrature must be >= 8")

    @classmethod
    def fitted(cls, **overrides) -> FlowConfig:
        """The constants fitted by ``pour-gym fit-flow`` (``pour_gym/data/flow.yml``).

        Raises:
            FileNotFoundError: if the fitted constants' file is missing (an install without
                the package data): the liquid is never silently left unfitted.
        """
        try:
            text = resources.files("pour_gym.data").joinpath(FLOW_FILE).read_text()
        except FileNotFoundError:
            raise FileNotFoundError(
                f"the flow liquid's fitted constants (pour_gym/data/{FLOW_FILE}) are missing: "
                "reinstall pour_gym, or refit them with pour-gym fit-flow"
            ) from None
        data = yaml.safe_load(text) or {}
        kw = {k: float(data[k]) for k in ("discharge", "viscous_drag", "lag_s") if k in data}
        if "crater" in data:
            names = ("gain", "frequency_hz", "damping", "width")
            kw["crater"] = CraterConfig(**{k: float(data["crater"][k]) for k in names})
        kw.update(overrides)
        return cls(**kw)


def _segment_below(r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Area of the part {y <= s} of discs of radius ``r``, m^2."""
    u = np.clip(s / r, -1.0, 1.0)
    return r**2 * (np.pi - np.arccos(u) + u * np.sqrt(1.0 - u**2))


@functools.lru_cache(maxsize=8)
def tank_table(bottle: Container, n_angles: int = 181, n_levels: int = 300, n_slices: int = 400):
    """Volume below a tilted free surface, tabulated (bottle frame).

    The bottle turns about its x axis; at tilt ``theta`` the surface normal in the bottle frame is
    ``n = (0, sin theta, cos theta)`` and the liquid fills ``{p in cavity : n . p <= level}``.

    Returns:
        (thetas (A,), levels (A, L) m, volumes (A, L) ml): for each tilt, levels spanning the
        cavity from empty to full and the volume below each (non-decreasing).
    """
    thetas = np.linspace(0.0, np.pi, n_angles)
    h = (np.arange(n_slices) + 0.5) / n_slices * bottle.inner_height
    dz = bottle.inner_height / n_slices
    z = h + bottle.floor_z
    r = np.asarray(bottle.inner_radius(h), float)
    levels = np.empty((n_angles, n_levels))
    vols = np.empty((n_angles, n_levels))
    for i, th in enumerate(thetas):
        s, c = max(np.sin(th), 1e-9), np.cos(th)
        lo = float(np.min(c * z - s * r)) - 1e-6
        hi = float(np.max(c * z + s * r)) + 1e-6
        lv = np.linspace(lo, hi, n_levels)
        y = (lv[:, None] - c * z[None, :]) / s
        vols[i] = _segment_below(r[None, :], y).sum(1) * dz * 1e6
        levels[i] = lv
    return thetas, levels, np.maximum.accumulate(vols, axis=1)


class FlowLiquid(LiquidModel):
    """Reduced-order liquid poured from a bottle into a cup (see the module docstring).

    Args:
        liquid: The liquid's properties (viscosity sets the viscous factor).
        bottle: Bottle geometry (moves with the wrist).
        cup: Cup geometry.
        cup_pose: The cup's fixed pose in the world frame.
        config: Constants (default: the fitted ones).
    """

    def __init__(
        self,
        liquid: Liquid,
        bottle: Container,
        cup: Container,
        cup_pose: Pose,
        config: FlowConfig | None = None,
    ) -> None:
        super().__init__(liquid, bottle, cup, cup_pose)
        self.config = config or FlowConfig.fitted()
        cfg = self.config
        self._table = tank_table(bottle, cfg.table_angles, cfg.table_levels, cfg.slices)
        nu = liquid.viscosity / liquid.density
        self._phi = 1.0 / (1.0 + cfg.viscous_drag * max(nu / NU_WATER - 1.0, 0.0))
        # Midpoint nodes across the opening, as fractions of the wetted chord range.
        self._u = (np.arange(cfg.quadrature) + 0.5) / cfg.quadrature
        thetas, levels, vols = self._table
        hs, hvols = cup._volume_table
        cp = np.asarray(cup_pose.position, float)
        self._consts = (
            bottle.opening_radius,
            bottle.rim_z,
            cfg.discharge * self._phi,
            cfg.lag_s,
            self._u,
            float(thetas[1] - thetas[0]),
            levels,
            vols,
            cp,
            cup.rim_z,
            cup.opening_radius,
            cup.floor_z,
            np.asarray(cup.profile_z, float),
            np.asarray(cup.profile_r, float),
            hs,
            hvols,
            cup.capacity_ml,
            STREAM_RADIUS,
        )
        self.crater = CraterModel(cfg.crater, cup, cp)
        self._clear(0.0, 0.0)

    def _clear(self, bottle_ml: float, cup_ml: float) -> None:
        self.bottle_ml = bottle_ml
        self.cup_ml = cup_ml
        self.spilled_ml = 0.0
        self.head = 0.0
        self.initial_total_ml = bottle_ml + cup_ml
        self._p = np.zeros((0, 3))
        self._v = np.zeros((0, 3))
        self._vol = np.zeros(0)
        self._fate = np.zeros(0, np.int8)  # 0 undecided, 1 to the cup, 2 spilled
        self._lip_prev: np.ndarray | None = None
        self._dt_sub = 1.0 / 240.0  # the substep, s (set by each advance)
        self._buf = (np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int8))
        self.crater.reset()

    @property
    def n(self) -> int:
        """Parcels in flight."""
        return len(self._vol)

    def _reset(self, bottle_pose: Pose, vol: float, pre: float) -> None:
        self._clear(vol, float(self.cup.volume_ml(pre)))

    # ------------------------------------------------------------------ the tank
    @staticmethod
    def tilt(pose: Pose) -> float:
        """Angle between the bottle's axis and the world's up direction, rad."""
        return float(np.arccos(np.clip(pose.rotation[2, 2], -1.0, 1.0)))

    def level(self, theta: float, volume_ml: float) -> float:
        """Surface level n . p (bottle frame, m) holding ``volume_ml`` at tilt ``theta`` rad."""
        thetas, levels, vols = self._table
        x = float(np.clip(theta, 0.0, np.pi)) / (thetas[1] - thetas[0])
        i = min(int(x), len(thetas) - 2)
        w = x - i
        a = np.interp(volume_ml, vols[i], levels[i])
        b = np.interp(volume_ml, vols[i + 1], levels[i + 1])
        return float((1.0 - w) * a + w * b)

    def static_head(self, theta: float, volume_ml: float) -> float:
        """Quasi-static head over the lowest point of the lip, m (negative: below it)."""
        if volume_ml <= 0:
            return -1.0
        a, zr = self.bottle.opening_radius, self.bottle.rim_z
        lip = -a * np.sin(theta) + zr * np.cos(theta)
        return self.level(theta, volume_ml) - lip

    def outflow(self, theta: float, head: float) -> tuple[float, float, float]:
        """Outflow through the opening at a head, with where and how fast it leaves.

        Returns:
            (Q m^3/s, y of the wetted area's centroid in the bottle frame m, mean speed m/s).
        """
        a = self.bottle.opening_radius
        if head <= 0:
            return 0.0, -a, 0.0
        s = max(np.sin(theta), 1e-6)
        top = min(a, -a + head / s)
        y = -a + (top + a) * self._u
        dy = (top + a) / len(self._u)
        width = 2.0 * np.sqrt(np.maximum(a * a - y * y, 0.0))
        depth = np.maximum(head - s * (y + a), 0.0)
        area = float(np.sum(width) * dy)
        if area <= 0:
            return 0.0, -a, 0.0
        q = self.config.discharge * self._phi * float(np.sum(width * np.sqrt(2 * G * depth)) * dy)
        yc = float(np.sum(width * y) * dy / area)
        return q, yc, q / area

    # ------------------------------------------------------------------ stepping
    def _advance(self, bottle_poses: Sequence[Pose], dt: float) -> None:
        self._dt_sub = float(dt)
        before = self.cup_ml
        self._advance_volumes(bottle_poses, dt)
        self._advance_crater((self.cup_ml - before) * 1e-6, len(bottle_poses) * dt)

    def _advance_crater(self, landed_m3: float, dt: float) -> None:
        """The crater under what landed in the cup over ``dt`` s: the momentum flux Q v, with
        the landing speed and place those of the lowest parcel still falling in the cup."""
        inside = np.flatnonzero(self._fate == 1)
        xy, flux = None, 0.0
        if len(inside) and landed_m3 > 0:
            k = inside[np.argmin(self._p[inside, 2])]
            drop = max(float(self._p[k, 2]) - self.surface_z(), 0.0)
            speed = float(np.sqrt(self._v[k] @ self._v[k] + 2 * G * drop))
            xy, flux = self._p[k, :2], landed_m3 / dt * speed
        self.crater.advance(flux, xy, dt)

    def _advance_volumes(self, bottle_poses: Sequence[Pose], dt: float) -> None:
        if not self.config.compiled:
            for pose in bottle_poses:
                self._substep(pose, dt)
            return
        k, n = len(bottle_poses), len(self._vol)
        if len(self._buf[2]) < n + k:
            cap = 2 * (n + k) + 64
            P, V, VOL, FATE = (
                np.zeros((cap, 3)),
                np.zeros((cap, 3)),
                np.zeros(cap),
                np.zeros(cap, np.int8),
            )
            P[:n], V[:n], VOL[:n], FATE[:n] = self._p, self._v, self._vol, self._fate
            self._buf = (P, V, VOL, FATE)
        P, V, VOL, FATE = self._buf
        Rs, ts = pose_arrays(bottle_poses)
        has_prev = self._lip_prev is not None
        st = np.array([self.bottle_ml, self.cup_ml, self.spilled_ml, self.head, float(has_prev)])
        lip_prev = self._lip_prev.copy() if has_prev else np.zeros(3)
        n = K.advance(Rs, ts, float(dt), st, lip_prev, P, V, VOL, FATE, n, *self._consts)
        self.bottle_ml, self.cup_ml, self.spilled_ml, self.head = (float(x) for x in st[:4])
        self._lip_prev = lip_prev
        self._p, self._v, self._vol, self._fate = P[:n], V[:n], VOL[:n], FATE[:n]

    def _substep(self, pose: Pose, dt: float) -> None:
        cfg = self.config
        theta = self.tilt(pose)
        h_eq = self.static_head(theta, self.bottle_ml)
        # Exact first-order lag over the substep (stable for any dt).
        k = 1.0 if cfg.lag_s <= 0 else 1.0 - np.exp(-dt / cfg.lag_s)
        self.head += k * (h_eq - self.head)
        q, yc, speed = self.outflow(theta, self.head)
        out_ml = min(q * dt * 1e6, self.bottle_ml)
        # The lip's velocity from its lowest point (fixed on the bottle; the centroid moves).
        zr = self.bottle.rim_z
        lip, low = pose.apply(np.array([[0.0, yc, zr], [0.0, -self.bottle.opening_radius, zr]]))
        lip_v = np.zeros(3) if self._lip_prev is None else (low - self._lip_prev) / dt
        self._lip_prev = low
        self._fly(dt)
        if out_ml > 0:
            self.bottle_ml -= out_ml
            axis = pose.rotation[:, 2].copy()
            # Over the lip the liquid leaves sideways or downwards, never upwards.
            axis[2] = min(axis[2], 0.0)
            axis /= max(np.linalg.norm(axis), 1e-12)
            self._p = np.vstack([self._p, lip])
            self._v = np.vstack([self._v, lip_v + speed * axis])
            self._vol = np.append(self._vol, out_ml)
            self._fate = np.append(self._fate, np.int8(0))
            if lip[2] <= self.cup_pose.position[2] + self.cup.rim_z:
                self._decide(len(self._vol) - 1)

    def _decide(self, idx) -> None:
        """Fate of parcels at or below the rim plane: inside the rim, the cup; else spilled."""
        d = self._p[idx] - self.cup_pose.position
        rho = np.hypot(d[..., 0], d[..., 1])
        self._fate[idx] = np.where(rho < self.cup.opening_radius, 1, 2)

    def _fly(self, dt: float) -> None:
        if not len(self._vol):
            return
        self._v[:, 2] -= G * dt
        self._p += self._v * dt
        rim_z = self.cup_pose.position[2] + self.cup.rim_z
        new = (self._fate == 0) & (self._p[:, 2] <= rim_z)
        if np.any(new):
            self._decide(np.flatnonzero(new))
        inside = self._fate == 1
        if np.any(inside):
            # Inside the cup a parcel keeps its course until it meets the wall, then runs down it.
            d = self._p[inside] - self.cup_pose.position
            rho = np.hypot(d[:, 0], d[:, 1])
            r_wall = self.cup.inner_radius(np.maximum(d[:, 2] - self.cup.floor_z, 0.0))
            r_max = np.maximum(r_wall - STREAM_RADIUS, 0.0)
            hit = rho > r_max
            if np.any(hit):
                idx = np.flatnonzero(inside)[hit]
                scale = r_max[hit] / rho[hit]
                self._p[idx, :2] = self.cup_pose.position[:2] + d[hit, :2] * scale[:, None]
                self._v[idx, :2] = 0.0
        surface = self.surface_z()
        landed = inside & (self._p[:, 2] <= surface)
        spilt = (self._fate == 2) & (self._p[:, 2] <= 0.0)
        if np.any(landed) or np.any(spilt):
            self.cup_ml += float(self._vol[landed].sum())
            self.spilled_ml += float(self._vol[spilt].sum())
            over = self.cup_ml - self.cup.capacity_ml
            if over > 0:
                self.cup_ml -= over
                self.spilled_ml += over
            keep = ~(landed | spilt)
            self._p, self._v = self._p[keep], self._v[keep]
            self._vol, self._fate = self._vol[keep], self._fate[keep]

    # ------------------------------------------------------------------ queries
    def surface_z(self) -> float:
        """World height of the cup's liquid surface (its floor when dry), m."""
        s = float(self.cup.height_mm(self.cup_ml)) * 1e-3 if self.cup_ml > 0 else 0.0
        return float(self.cup_pose.position[2] + self.cup.floor_z + s)

    def positions(self) -> np.ndarray:
        """(N, 3) positions of the parcels in flight, world frame, m (a copy).

        The bottle's and the cup's contents are volumes here, not particles.
        """
        return self._p.copy()

    def regions(self) -> np.ndarray:
        """(N,) region per parcel in :meth:`positions`: all 1 (in flight)."""
        return np.ones(len(self._vol), np.int8)

    def _volumes(self) -> RegionVolumes:
        """Volumes per region, ml; they sum to the initial total (to rounding)."""
        flight = float(self._vol.sum())
        return RegionVolumes(
            bottle_ml=float(self.bottle_ml),
            flight_ml=flight,
            cup_ml=float(self.cup_ml),
            spilled_ml=float(self.spilled_ml),
            total_ml=float(self.bottle_ml + flight + self.cup_ml + self.spilled_ml),
        )

    def cup_surface_mm(self) -> float | None:
        """Height of the (flat) surface in the cup above its floor, mm, or None when dry."""
        return float(self.cup.height_mm(self.cup_ml)) if self.cup_ml > 0 else None

    @property
    def particle_radius(self) -> float:
        return STREAM_RADIUS

    def _view(self) -> LiquidView:
        """The cup's level (flat, or with the crater under the stream) and the stream."""
        stream, radius, axis = self._stream()
        surface_mm = self.cup_surface_mm()
        if surface_mm is None:
            return LiquidView(None, stream, STREAM_RADIUS, None, radius, axis)
        z = self.surface_z()
        crater = self.crater.field(z, surface_mm)
        flat = None if crater is not None else z
        return LiquidView(flat, stream, STREAM_RADIUS, crater, radius, axis)

    def _stream(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The stream as the parcels' capsules: centres (K, 3) m, radii (K,) m, half-length
        vectors (K, 3) m.

        Each parcel is the liquid that left the bottle in one substep (``dt`` s): a piece of the
        stream ``v dt`` long along its velocity, and by continuity as thick as its flow,
        A = Q / |v| with Q = its volume / dt (at most the bottle opening's radius). Consecutive
        parcels left one substep apart, so their capsules join into the stream.
        """
        p = self._p
        if not len(p):
            return p.copy(), np.zeros(0), np.zeros((0, 3))
        speed = np.maximum(np.linalg.norm(self._v, axis=1), MIN_STREAM_SPEED)
        q = self._vol * 1e-6 / self._dt_sub
        radius = np.minimum(np.sqrt(q / (np.pi * speed)), self.bottle.opening_radius)
        return p.copy(), radius, 0.5 * self._v * self._dt_sub
