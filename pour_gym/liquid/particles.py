"""The particle liquid.

:class:`ParticleLiquid` is Position Based Fluids (Macklin & Mueller 2013) with analytic container
walls; the kernels live in :mod:`pour_gym.liquid.pbf_kernels`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from pour_gym.cache import BoundedCache
from pour_gym.liquid import pbf_kernels as K
from pour_gym.liquid import replay
from pour_gym.liquid.base import LiquidModel, LiquidView, RegionVolumes
from pour_gym.liquid.surface import ParticleSurface
from pour_gym.world.catalog import CUPS, Liquid
from pour_gym.world.geometry import Container
from pour_gym.world.transforms import Pose, pose_arrays


def default_threads() -> int:
    """``POUR_GYM_THREADS`` (the solver's threads, see :class:`PBFConfig`), 1 when unset."""
    text = os.environ.get("POUR_GYM_THREADS", "1")
    if not text.isdigit() or int(text) < 1:
        raise ValueError(f"POUR_GYM_THREADS must be a whole number >= 1, got {text!r}")
    return int(text)


@dataclass(frozen=True)
class PBFConfig:
    """Numerical parameters of the particle liquid.

    Attributes:
        spacing: Rest particle spacing, m. 5 mm puts 5 particles across the 2.5 cm neck (its
            free bore after the 2.5 mm particle radius is 20 mm wide), the coarsest resolution
            at which water still streams through it; 400 ml is then 3200 particles.
        kernel_scale: Kernel radius over spacing (about 20 neighbours at 1.8).
        substep: Physics substep, s. At 1/120 s a 70 mm column is not held up by the solver
            (it compresses and sprays); 1/240 s is stable.
        iterations: Density-constraint iterations per substep.
        relaxation: Constraint regularisation, relative to an interior particle's gradient norm.
        omega: Under-relaxation of the Jacobi position corrections. 1.0 leaves the liquid
            jittering at ~5 cm/s at rest; 0.7 brings that to ~3 mm/s.
        artificial_viscosity: XSPH smoothing per substep added to the physical viscosity.
        max_speed: Speed limit for stability, m/s (a 20 cm fall reaches 2 m/s).
        cohesion: Lowest constraint value (<= 0); 0 is the unilateral constraint (no pull at
            the free surface), negative values let the surface pull its neighbours.
        artificial_pressure: Macklin & Mueller's s_corr strength k (0 disables).
        wall_weight: Weight of the walls' density and viscosity contribution (1 = a wall acts
            as a half-space of liquid at rest density).
        wall_shear_scale: Factor k on the resolved wall shear tau = k mu u / (spacing / 2). At
            k = 1 olive oil pours only ~1.2x slower than water (measured); the under-resolved
            layer (4 particles across the neck) misses the viscous head loss that a
            Bernoulli + Poiseuille estimate for the 2.5 cm neck puts at ~1.3x and more, so k is
            calibrated to 3, which gives olive oil 1.4-1.6x the water pour time (water's wall
            shear stays negligible).
        settle_time: Simulated time the initial lattice settles at reset, s.
        rest_volume: The volume a particle holds at rest under gravity, over spacing^3. PBF
            packs a settled liquid slightly denser than its lattice (its constraint is
            unilateral and the solver stops after ``iterations``), so a particle holds less
            than spacing^3 and a fill counted in lattice cells stands lower than its volume.
            Calibrated by :func:`calibrate_rest_volume` on a cylinder (no cup of the
            catalog): the settled surface then stands at the volume's height.
        surface_offset: Height of the liquid's surface above its top particles' centres, in
            spacings (:class:`~pour_gym.liquid.surface.ParticleSurface`); calibrated with
            ``rest_volume``.
        threads: Threads of a step's solver (its pair sums in this many chunks of the
            particles, one per thread); default ``POUR_GYM_THREADS``, else 1. 1 is the same to
            the bit as ever; 2 or more sum the same terms in another order (the same physics,
            other bits) and need numba started with that many threads (``POUR_GYM_THREADS``
            set before pour_gym is imported sets ``NUMBA_NUM_THREADS`` too).
        wall_skip_margin: A particle found farther than its wall reach plus this margin (in
            particle radii, spacing / 2) from both containers skips the solver iterations' wall
            tests while it moves less than the margin: their outcome is then known, so the
            pour is the same to the bit, only faster. 0 runs every test.
    """

    spacing: float = 0.005
    kernel_scale: float = 1.8
    substep: float = 1.0 / 240.0
    iterations: int = 4
    relaxation: float = 0.01
    omega: float = 0.7
    artificial_viscosity: float = 0.01
    max_speed: float = 3.0
    cohesion: float = 0.0
    artificial_pressure: float = 0.0
    wall_weight: float = 1.0
    wall_shear_scale: float = 3.0
    settle_time: float = 0.4
    wall_skip_margin: float = 1.0
    threads: int = field(default_factory=default_threads)
    rest_volume: float = 0.9628
    surface_offset: float = 0.4911

    def __post_init__(self) -> None:
        if not 0.8 <= self.rest_volume <= 1.2:
            raise ValueError(f"rest_volume must be in [0.8, 1.2], got {self.rest_volume}")
        if not 0.0 <= self.surface_offset <= 1.5:
            raise ValueError(f"surface_offset must be in [0, 1.5], got {self.surface_offset}")
        if not 0.002 <= self.spacing <= 0.02:
            raise ValueError(f"spacing must be in [0.002, 0.02] m, got {self.spacing}")
        if not 1.2 <= self.kernel_scale <= 3.0:
            raise ValueError(f"kernel_scale must be in [1.2, 3.0], got {self.kernel_scale}")
        if not 0 < self.substep <= 0.02:
            raise ValueError(f"substep must be in (0, 0.02] s, got {self.substep}")
        if self.iterations < 1:
            raise ValueError(f"iterations must be >= 1, got {self.iterations}")
        if not 0 < self.omega <= 1.5:
            raise ValueError(f"omega must be in (0, 1.5], got {self.omega}")
        if self.cohesion > 0:
            raise ValueError(f"cohesion must be <= 0, got {self.cohesion}")
        if self.threads < 1:
            raise ValueError(f"threads must be >= 1, got {self.threads}")
        if self.wall_skip_margin < 0:
            raise ValueError(f"wall_skip_margin must be >= 0, got {self.wall_skip_margin}")


def _pack_containers(bottle: Container, cup: Container) -> np.ndarray:
    """The kernels' ``geo`` array of the bottle (row 0) and the cup (row 1), m."""
    conts = (bottle, cup)
    kmax = max(len(c.profile_z) for c in conts)
    seg_data = [c.wall_segments() for c in conts]
    smax = max(len(s[0]) for s in seg_data)
    prof_z = np.zeros((2, kmax))
    prof_r = np.zeros((2, kmax))
    nprof = np.zeros(2, np.int64)
    segs = np.zeros((2, smax, 4))
    segn = np.zeros((2, smax, 2))
    segk = np.zeros((2, smax), np.int64)
    nseg = np.zeros(2, np.int64)
    scal = np.zeros((2, 5))
    for c, (cont, (s, nrm, kind)) in enumerate(zip(conts, seg_data, strict=True)):
        k = len(cont.profile_z)
        prof_z[c, :k] = np.asarray(cont.profile_z) + cont.bottom_thickness
        prof_r[c, :k] = cont.profile_r
        nprof[c] = k
        segs[c, : len(s)] = s
        segn[c, : len(s)] = nrm
        segk[c, : len(s)] = kind
        nseg[c] = len(s)
        inner = s[kind == 0]
        drho, dz = inner[:, 2] - inner[:, 0], inner[:, 3] - inner[:, 1]
        walls = np.abs(dz) > 1e-12
        # cos of the steepest wall slope: normal distance >= radial clearance * this.
        cos_min = float(np.min(np.abs(dz[walls]) / np.hypot(drho[walls], dz[walls])))
        scal[c] = (cont.wall_thickness, cont.floor_z, cont.rim_z, cont.max_outer_radius, cos_min)
    return K.pack_geometry(prof_z, prof_r, nprof, scal, segs, segn, segk, nseg)


def lattice_in(container: Container, n: int, spacing: float) -> np.ndarray:
    """The ``n`` lowest points of a cubic lattice filling a container's cavity (container frame).

    Each layer holds as many points as its cross-section holds cells of spacing^2, so the layers
    stack to the height the volume function gives; the outer ring is pulled in to keep half a
    spacing from the wall (it relaxes while settling).

    Raises:
        ValueError: if the cavity holds fewer than ``n`` points below the rim.
    """
    if n == 0:
        return np.zeros((0, 3))
    rmax = max(container.profile_r)
    m = int(np.ceil(rmax / spacing)) + 1
    g = np.arange(-m, m + 1) * spacing
    gx, gy = np.meshgrid(g, g, indexing="ij")
    gx, gy = gx.ravel(), gy.ravel()
    rho = np.hypot(gx, gy)
    order = np.argsort(rho, kind="stable")
    gx, gy, rho = gx[order], gy[order], rho[order]
    pts = []
    count = 0
    h = 0.5 * spacing
    while count < n and h <= container.inner_height - 0.5 * spacing + 1e-12:
        r_wall = float(container.inner_radius(h))
        take = min(int(round(np.pi * r_wall**2 / spacing**2)), len(rho), n - count)
        r_max = float(
            min(
                container.inner_radius(max(h - 0.5 * spacing, 0.0)),
                container.inner_radius(min(h + 0.5 * spacing, container.inner_height)),
            )
            - 0.5 * spacing
        )
        if take > 0 and r_max > 0:
            lx, ly, lr = gx[:take], gy[:take], rho[:take]
            scale = np.where(lr > r_max, r_max / np.maximum(lr, 1e-12), 1.0)
            layer = np.stack([lx * scale, ly * scale, np.full(take, h + container.floor_z)], 1)
            pts.append(layer)
            count += take
        h += spacing
    if count < n:
        raise ValueError(
            f"{container.name}: {n} particles of {spacing * 1e3:.1f} mm do not fit below the "
            f"rim (capacity {container.capacity_ml:.0f} ml)"
        )
    return np.concatenate(pts)


def cup_envelope(cup: Container, reach: float) -> np.ndarray:
    """The kernels' cup probe (:mod:`pour_gym.liquid.pbf_kernels`): a cylinder in the cup's frame
    holding the body of every catalog cup and of ``cup``, grown by ``reach`` (m).

    One cylinder for all the catalog's cups (their frames have the same origin, the floor's
    centre), so that a step whose every query of the cup lies outside it is the same step in
    any of them (:mod:`pour_gym.liquid.replay`).
    """
    cups = (*CUPS.values(), cup)
    radius = max(c.max_outer_radius for c in cups) + reach
    top = max(c.rim_z for c in cups) + reach
    return np.array([radius, -reach, top, 0.0])


_NO_PROBE = np.array([0.0, 1.0, 0.0, 0.0])  # an empty cylinder: counts nothing

_SETTLED_MAX = 32
_SETTLED = BoundedCache(_SETTLED_MAX, refresh=True)


def clear_settle_cache() -> None:
    """Forget the settled initial states (the next reset of each fill settles anew)."""
    _SETTLED.clear()


class ParticleLiquid(LiquidModel):
    """Position Based Fluids liquid poured from a bottle into a cup.

    Args:
        liquid: The liquid's properties (viscosity sets the viscous coupling).
        bottle: Bottle geometry (moves with the wrist).
        cup: Cup geometry.
        cup_pose: The cup's fixed pose in the world frame.
        config: Numerical parameters.
    """

    def __init__(
        self,
        liquid: Liquid,
        bottle: Container,
        cup: Container,
        cup_pose: Pose,
        config: PBFConfig | None = None,
    ) -> None:
        super().__init__(liquid, bottle, cup, cup_pose)
        self.config = config or PBFConfig()
        if self.config.threads > 1:
            import numba

            if numba.config.NUMBA_NUM_THREADS < self.config.threads:
                raise ValueError(
                    f"PBFConfig.threads={self.config.threads} needs numba started with as many "
                    f"threads: set NUMBA_NUM_THREADS={self.config.threads} before importing "
                    f"pour_gym (it has {numba.config.NUMBA_NUM_THREADS})"
                )
        self._geo = _pack_containers(bottle, cup)
        self._gravity = np.array([0.0, 0.0, -9.81])
        self._domain = 1.0
        self._numerics(self.config.spacing)
        self.particle_volume_ml = self.config.rest_volume * self.config.spacing**3 * 1e6
        self._surface_model = _surface_model(cup, cup_pose, self.config.spacing, self.config)
        self._set_state(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, bool), np.zeros(0, np.int8))
        self.initial_total_ml = 0.0

    # ------------------------------------------------------------------ setup
    def _numerics(self, spacing: float) -> None:
        cfg = self.config
        self._spacing = spacing
        # The cup's probe: the reach of its wall tests (the far test's, the larger) past its body.
        self._probe = cup_envelope(self.cup, (2.5 + cfg.wall_skip_margin) * 0.5 * spacing)
        self.h = cfg.kernel_scale * spacing
        self._rho0 = float(K.lattice_density(spacing, self.h))
        # Constraint-gradient norm of an interior lattice particle: the scale of lambda.
        m = int(np.ceil(cfg.kernel_scale)) + 1
        g = np.arange(-m, m + 1) * spacing
        d = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
        r = np.linalg.norm(d, axis=1)
        sel = (r > 0) & (r < self.h)
        grad = 45.0 / (np.pi * self.h**6) * (self.h - r[sel]) ** 2 / self._rho0
        self._g0 = float(np.sum(grad**2))
        self._eps = cfg.relaxation * self._g0
        # Physical viscosity through the kernel Laplacian: dv = nu lap(v) dt, with
        # sum_j W_ij / rho0 (v_j - v_i) ~ (sigma^2 / 2) lap(v), sigma^2 the kernel's per-axis
        # second moment over the lattice neighbours.
        w = 315.0 / (64.0 * np.pi * self.h**9) * (self.h**2 - r[sel] ** 2) ** 3 / self._rho0
        sigma2 = float(np.sum(w * d[sel, 0] ** 2))
        nu = self.liquid.viscosity / self.liquid.density
        self._visc = float(min(0.5, cfg.artificial_viscosity + 2.0 * nu * cfg.substep / sigma2))
        # Wall shear on the first layer, half a spacing from the wall: tau = k mu u / rp acting
        # on a spacing^2 face of a spacing^3 particle, so du = k nu dt u / (rp spacing).
        self._wall_visc = float(
            min(
                0.5,
                cfg.artificial_viscosity
                + cfg.wall_shear_scale * nu * cfg.substep / (0.5 * spacing * spacing),
            )
        )

    def _reset(self, bottle_pose: Pose, vol: float, pre: float) -> None:
        # The initial lattice settles for settle_time; settled states are cached per fill.
        cfg = self.config
        k = cfg.rest_volume
        n_b = int(round(vol * 1e-6 / (k * cfg.spacing**3)))
        # The particle volume is chosen so that the bottle holds exactly the requested volume.
        spacing = (vol * 1e-6 / (k * n_b)) ** (1 / 3) if n_b else cfg.spacing
        self._numerics(spacing)
        self.particle_volume_ml = k * spacing**3 * 1e6
        self._surface_model = _surface_model(self.cup, self.cup_pose, spacing, cfg)
        n_c = int(round(float(self.cup.volume_ml(pre)) / self.particle_volume_ml))
        key = (
            self.liquid,
            self.bottle,
            self.cup,
            cfg,
            round(vol, 9),
            n_c,
            tuple(np.round(bottle_pose.position, 9)),
            tuple(np.round(bottle_pose.rotation, 9).ravel()),
            tuple(np.round(self.cup_pose.position, 9)),
        )
        self._bottle_pose = bottle_pose
        if key in _SETTLED:
            x, v, active, region = _SETTLED[key]
            self._set_state(x.copy(), v.copy(), active.copy(), region.copy())
        else:
            xb = bottle_pose.apply(lattice_in(self.bottle, n_b, spacing))
            xc = self.cup_pose.apply(lattice_in(self.cup, n_c, spacing))
            x = np.concatenate([xb, xc])
            n = len(x)
            self._set_state(x, np.zeros((n, 3)), np.ones(n, bool), np.zeros(n, np.int8))
            steps = int(round(cfg.settle_time / cfg.substep))
            if steps and n:
                self.advance([bottle_pose] * steps, cfg.substep)
            state = (self._x.copy(), self._v.copy(), self._active.copy(), self._region.copy())
            _SETTLED[key] = state
        self.initial_total_ml = self.n * self.particle_volume_ml
        # The roots of the replay's keys (see pour_gym.liquid.replay): the settled state and
        # everything the kernels read besides the poses, the cup's geometry aside while no step
        # has queried it inside the probe's cylinder (the cup's history joins at the first
        # step that did).
        self._history = None
        self._free = replay.digest(
            "cup aside",
            self._x,
            self._v,
            self._active,
            self._region,
            _pack_containers(self.bottle, self.bottle)[0],
            self._probe[:3],
            self._gravity,
            self._domain,
            spacing,
            cfg,
            self.liquid,
        )

    def _set_state(self, x, v, active, region) -> None:
        self.n = len(x)
        # A state set from outside has no known history: the replay's keys, with the cup's
        # geometry and without (see _advance).
        self._history: bytes | None = None
        self._free: bytes | None = None
        self._x = np.ascontiguousarray(x, float)
        self._v = np.ascontiguousarray(v, float)
        self._active = active
        self._region = region
        n = max(self.n, 1)
        self._scratch = (
            np.zeros((n, 3)),
            np.zeros((n, K.MAX_NEIGHBOURS), np.int64),
            np.zeros(n, np.int64),
            np.zeros((n, 2), np.int64),
            np.zeros(n),
            np.zeros((n, 3)),
        )
        if self._bottle_pose is not None and self.n:
            poses = self._poses([self._bottle_pose])
            K._classify(
                self._x,
                self._active,
                self._region,
                poses[0],
                self._geo,
                0.5 * self._spacing,
                self._domain,
                _NO_PROBE,
                0,
                self.n,
            )

    def _poses(self, bottle_poses: Sequence[Pose]) -> np.ndarray:
        k = len(bottle_poses)
        Rs = np.empty((k, 2, 3, 3))
        ts = np.empty((k, 2, 3))
        Rs[:, 0], ts[:, 0] = pose_arrays(bottle_poses)
        Rs[:, 1] = self.cup_pose.rotation
        ts[:, 1] = self.cup_pose.position
        return K.pack_poses(Rs, ts)

    # ------------------------------------------------------------------ stepping
    def _advance(self, bottle_poses: Sequence[Pose], dt: float) -> None:
        # A step is keyed by its history and its poses. While no step has queried the cup's
        # geometry inside the probe's cylinder the history leaves the cup out (``_free``), so
        # the pours of a fill into different empty cups share the steps before the liquid
        # comes near the cup; a stored step under such a key was solved with its every query
        # of the cup outside the cylinder, hence the same in any cup it holds.
        if not self.n:
            return
        poses = self._poses([self._bottle_pose, *bottle_poses])
        free = key = None
        if replay.CACHE.enabled and (self._free is not None or self._history is not None):
            if self._free is not None:
                free = replay.digest(self._free, poses, float(dt))
                self._history = replay.digest(self._free, self._geo)
            key = replay.digest(self._history, poses, float(dt))
            found, stored = replay.CACHE.find(free, key)
            if stored is not None:
                for live, kept in zip(self._state_arrays(), stored, strict=True):
                    np.copyto(live, kept)
                if found == free:
                    self._free, self._history = free, None
                else:
                    self._free, self._history = None, found
                return
        self._probe[3] = 0.0
        self._solve(poses, dt)
        if free is not None and self._probe[3] == 0.0:
            replay.CACHE.put(free, self._state_arrays())
            self._free, self._history = free, None
        else:
            if key is not None:
                replay.CACHE.put(key, self._state_arrays())
            self._free, self._history = None, key

    def _state_arrays(self) -> tuple[np.ndarray, ...]:
        # All the kernels carry from one call to the next (the rest is scratch).
        return (self._x, self._v, self._active, self._region)

    def _solve(self, poses: np.ndarray, dt: float) -> None:
        cfg = self.config
        K.advance(
            self._x,
            self._v,
            self._active,
            self._region,
            poses,
            float(dt),
            self._gravity,
            self.h,
            self._spacing,
            self._rho0,
            self._eps,
            cfg.iterations,
            self._visc,
            cfg.max_speed,
            self._domain,
            cfg.cohesion,
            cfg.artificial_pressure / self._g0,
            cfg.omega,
            cfg.wall_weight,
            self._wall_visc,
            cfg.wall_skip_margin,
            self._geo,
            self._probe,
            cfg.threads,
            *self._scratch,
        )

    # ------------------------------------------------------------------ queries
    def positions(self) -> np.ndarray:
        """(N, 3) particle positions in the world frame, m (a copy)."""
        return self._x.copy()

    def regions(self) -> np.ndarray:
        """(N,) region per particle: 0 bottle, 1 in flight, 2 cup, 3 spilled (a copy)."""
        return self._region.copy()

    def _volumes(self) -> RegionVolumes:
        """Volumes per region, ml; they sum to the initial total exactly (counts of equal parts)."""
        counts = np.bincount(self._region, minlength=4)
        v = self.particle_volume_ml
        return RegionVolumes(
            bottle_ml=float(counts[0] * v),
            flight_ml=float(counts[1] * v),
            cup_ml=float(counts[2] * v),
            spilled_ml=float(counts[3] * v),
            total_ml=float(self.n * v),
        )

    def cup_surface_mm(self) -> float | None:
        """Height of the particle surface in the cup above its floor, mm, or None when dry.

        The surface is the median, over lattice columns away from the wall (inside 70 % of the
        bottom radius), of each column's highest particle top (centre + half a spacing).
        """
        sel = self._region == K.REGION_CUP
        if not np.any(sel):
            return None
        local = self.cup_pose.inverse_apply(self._x[sel])
        core = np.hypot(local[:, 0], local[:, 1]) < 0.7 * self.cup.bottom_radius
        if core.sum() < 3:
            return None
        h = local[core, 2] - self.cup.floor_z
        ij = np.floor(local[core, :2] / (1.5 * self._spacing)).astype(np.int64)
        keys = ij[:, 0] * 100003 + ij[:, 1]
        order = np.lexsort((h, keys))
        keys, h = keys[order], h[order]
        last = np.r_[keys[1:] != keys[:-1], True]
        return float((np.median(h[last]) + 0.5 * self._spacing) * 1e3)

    @property
    def particle_radius(self) -> float:
        return 0.5 * self._spacing

    def _view(self) -> LiquidView:
        """The surface reconstructed from the cup's particles (:class:`ParticleSurface`); the
        particles in flight and those in the cup but not yet its body (the stream plunging in,
        a splash) as pieces of the stream (:func:`stream_pieces`); the spilled ones as drops of
        the particle radius."""
        in_cup = self._region == K.REGION_CUP
        cup = self._x[in_cup]
        moving = [self._x[self._region == K.REGION_FLIGHT]]
        speeds = [self._v[self._region == K.REGION_FLIGHT]]
        field = None
        if len(cup):
            field, loose = self._surface_model.split(cup, self._v[in_cup])
            moving.append(cup[loose])
            speeds.append(self._v[in_cup][loose])
            if not field.wet().any():
                field = None
        x, v = np.concatenate(moving), np.concatenate(speeds)
        radius, axis = stream_pieces(x, v, self.particle_volume_ml * 1e-6, 2 * self._spacing)
        rest = self._x[self._region == K.REGION_SPILLED]
        r0 = 0.5 * self._spacing
        return LiquidView(
            None,
            np.concatenate([x, rest]),
            r0,
            field,
            np.concatenate([radius, np.full(len(rest), r0)]),
            np.concatenate([axis, np.zeros((len(rest), 3))]),
        )


_SURFACES = BoundedCache(8)


def _surface_model(
    cup: Container, cup_pose: Pose, spacing: float, config: PBFConfig
) -> ParticleSurface:
    """The surface reconstruction of a cup at a spacing (its weights computed once)."""
    key = (cup, tuple(np.round(cup_pose.position, 9)), round(spacing, 12), config.surface_offset)
    if key not in _SURFACES:
        _SURFACES[key] = ParticleSurface(cup, cup_pose.position, spacing, config.surface_offset)
    return _SURFACES[key]


def stream_pieces(x: np.ndarray, v: np.ndarray, volume_m3: float, reach: float):
    """The falling particles as pieces of a stream as thick as its flow.

    Continuity: a stream's cross-section is its volume per unit length, A = Q / v. Around each
    particle that is the volume of the particles within ``reach`` (m) over the 2 ``reach`` of
    stream they occupy (a stream thinner than ``reach``); the particle is then a capsule of that
    cross-section along its velocity, as long as its own volume fills (``volume_m3`` / A). A
    particle alone within ``reach`` is a drop: a sphere of its volume.

    Args:
        x, v: (K, 3) positions, m, and velocities, m/s. volume_m3: One particle's volume, m^3.
        reach: Radius of the neighbourhood, m.

    Returns:
        radius (K,) m and half-length vectors (K, 3) m.
    """
    k = len(x)
    if not k:
        return np.zeros(0), np.zeros((0, 3))
    n = cKDTree(x).query_ball_point(x, reach, return_length=True)
    area = n * volume_m3 / (2.0 * reach)
    radius = np.sqrt(area / np.pi)
    speed = np.linalg.norm(v, axis=1)
    unit = v / np.maximum(speed, 1e-9)[:, None]
    axis = 0.5 * (volume_m3 / area)[:, None] * unit
    alone = (n <= 1) | (speed < 1e-9)
    radius[alone] = (3.0 * volume_m3 / (4.0 * np.pi)) ** (1.0 / 3.0)
    axis[alone] = 0.0
    return radius, axis
