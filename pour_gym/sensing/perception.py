"""The paper's liquid-height pipeline (Do & Burgard, Sec. 3.1), on a simulated point cloud.

1. Table plane by RANSAC on the point cloud (camera frame).
2. Points above the table.
3. The cup: the object standing on the table; its rim (the highest ring of its points)
   projected onto the table plane, a circle by RANSAC refined by least squares, whose inner
   edge is the cup's inner radius. Found once per episode and reused.
4. A reduced-diameter region inside the cup; h_r is the mean height of its points above the
   cup's inner floor.
5. For a transparent liquid, Eq. 1: h = s / (s - cos a) h_r, s = sqrt(n^2 - 1 + cos^2 a), with a
   the incidence angle of the viewing ray on the surface normal, from the point cloud.

The one prior the pipeline takes is the cup's bottom thickness (the inner floor's height above
the table), which a robot cannot see under an opaque pre-fill.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from pour_gym.sensing import perception_kernels
from pour_gym.sensing.camera import DepthFrame


class CupNotFound(RuntimeError):
    """The pipeline found no cup in the frame (too few points, no object, no rim)."""


@dataclass(frozen=True)
class PerceptionConfig:
    """Parameters of the pipeline.

    Attributes:
        plane_iters: RANSAC iterations for the table plane.
        plane_tol: Inlier distance for the plane, m.
        above_table: Points higher than this above the table belong to objects, m (well above
            the table's depth noise, ~2.5 mm at 1 m).
        rim_band: Points within this of the highest cup point form the rim, m.
        circle_iters: RANSAC iterations for the rim circle.
        circle_tol: Inlier distance for the circle, m.
        reduced_diameter: Fraction of the cup radius searched for the liquid.
        min_points: Fewer valid points than this in the region -> no detection.
        detect_sigmas: Liquid is present when the region's mean height above the floor exceeds
            this many standard errors of an empty cup's reading (a one-sided test against the
            empty floor; 5: no false detection in an empty cup over thousands of frames). The
            standard error is the device's: ``noise_correlation`` x ``static_spread`` /
            sqrt(points in the region), so a narrow cup, whose floor shows fewer points, needs
            more. For a transparent liquid Eq. 1 multiplies the height and its error alike, so
            the test says the same of the corrected height.
        static_spread: Scatter of the region's point heights over an empty cup at rest, m
            (the device's noise at the cup's distance; ``pour-gym static --empty``:
            1.42-1.49 mm over the three cups).
        noise_correlation: The standard error of the region's mean is this times the points'
            scatter over sqrt(points): the device's noise is correlated over neighbouring
            pixels, so the points are not independent (``pour-gym static --empty``: 2.7-3.1
            over the three cups).
    """

    plane_iters: int = 60
    plane_tol: float = 0.004
    above_table: float = 0.01
    rim_band: float = 0.004
    circle_iters: int = 80
    circle_tol: float = 0.002
    reduced_diameter: float = 0.6
    min_points: int = 30
    detect_sigmas: float = 5.0
    static_spread: float = 0.0015
    noise_correlation: float = 2.9

    def empty_se(self, n_points) -> float:
        """The standard error of an empty cup's region mean over ``n_points`` points, m (the
        unit the "liquid present" test counts in)."""
        return self.noise_correlation * self.static_spread / np.sqrt(n_points)


@dataclass(frozen=True)
class CupModel:
    """The cup as found: table plane (n . p = d, n up; camera frame), rim centre, inner radius."""

    normal: np.ndarray
    offset: float
    center: np.ndarray
    radius: float
    rim_height: float

    def height(self, pts: np.ndarray) -> np.ndarray:
        """Height of camera-frame points above the table, m."""
        return pts @ self.normal - self.offset


@dataclass(frozen=True)
class Measurement:
    """One frame's liquid height.

    Attributes:
        raw_mm: Mean height of the region's points above the inner floor (h_r), mm, or None.
        height_mm: After Eq. 1 for a transparent liquid (= raw for opaque), mm, or None.
        alpha_rad: Incidence angle used by Eq. 1, rad.
        n_points: Valid points in the region.
        spread_mm: Standard deviation of the region's point heights, mm.
    """

    raw_mm: float | None
    height_mm: float | None
    alpha_rad: float
    n_points: int
    spread_mm: float = 0.0

    @property
    def detected(self) -> bool:
        return self.height_mm is not None


def eq1_factor(n: float, alpha: float) -> float:
    """The magnification s / (s - cos a) of Eq. 1 for refractive index n and incidence a (rad)."""
    c = np.cos(alpha)
    s = np.sqrt(n * n - 1.0 + c * c)
    return float(s / (s - c))


def _plane_ransac(pts, rng, iters, tol, sample=4000):
    # Hypotheses are scored on a random subsample (the table fills most of the frame, so a few
    # thousand points rank them as well as all of them), then refined on all inliers.
    m = len(pts)
    sub = pts[rng.choice(m, min(sample, m), replace=False)] if m > sample else pts
    # Triples drawn with replacement: a repeated point makes a degenerate triple, skipped.
    nrm, off, n_in = perception_kernels.ransac_plane(pts, sub, rng.integers(0, m, (iters, 3)), tol)
    if n_in < 0:
        raise CupNotFound("no plane in the frame")
    # Least-squares refinement on the inliers (every k-th of them: tens of thousands are plenty):
    # the normal is the least principal axis of their scatter.
    used, cen, scatter = perception_kernels.plane_inlier_moments(pts, nrm, off, tol, 20000)
    nrm = np.linalg.eigh(scatter)[1][:, 0]
    return nrm, float(cen @ nrm)


def _circle_fit(xy: np.ndarray) -> tuple[np.ndarray, float]:
    # Algebraic (Kasa) fit, then Gauss-Newton on the geometric distances.
    A = np.column_stack([2 * xy, np.ones(len(xy))])
    bb = np.sum(xy**2, axis=1)
    sol, *_ = np.linalg.lstsq(A, bb, rcond=None)
    c = sol[:2]
    r = np.sqrt(sol[2] + c @ c)
    for _ in range(10):
        d = xy - c
        dist = np.linalg.norm(d, axis=1)
        dist = np.maximum(dist, 1e-12)
        res = dist - r
        J = np.column_stack([-d / dist[:, None], -np.ones(len(xy))])
        step, *_ = np.linalg.lstsq(J, -res, rcond=None)
        c = c + step[:2]
        r = r + step[2]
    return c, float(r)


def _circle_ransac(xy, rng, iters, tol):
    # Radii 1-10 cm: the cups of the catalog with room to spare, no splinter of an edge.
    idx = rng.integers(0, len(xy), (iters, 3))
    cx, cy, r, n_in = perception_kernels.ransac_circle(xy, idx, tol, 0.01, 0.1)
    if n_in < 0:
        raise CupNotFound("no cup rim found")
    c = np.array([cx, cy])
    inl = np.abs(np.linalg.norm(xy - c, axis=1) - r) < tol
    return _circle_fit(xy[inl])


class LiquidHeightEstimator:
    """The paper's pipeline: find the cup once, then measure every frame.

    Args:
        refractive_index: The liquid's n (used for transparent liquids).
        transparent: Whether Eq. 1 applies.
        floor_height: Height of the cup's inner floor above the table, m (prior).
        config: Pipeline parameters.
    """

    def __init__(
        self,
        refractive_index: float,
        transparent: bool,
        floor_height: float,
        config: PerceptionConfig | None = None,
    ) -> None:
        self.n = refractive_index
        self.transparent = transparent
        self.floor_height = floor_height
        self.config = config or PerceptionConfig()
        self.cup: CupModel | None = None

    def find_cup(self, frame: DepthFrame, rng: np.random.Generator) -> CupModel:
        """Table plane and rim circle from a frame.

        Raises:
            CupNotFound: if the frame shows no table, no object on it or no rim.
        """
        cfg = self.config
        pts = frame.points_camera()
        if len(pts) < 100:
            raise CupNotFound("too few valid points to find the table")
        nrm, off = _plane_ransac(pts, rng, cfg.plane_iters, cfg.plane_tol)
        if nrm @ np.array([0.0, -1.0, 0.0]) < 0:  # the table normal points up (camera -y)
            nrm, off = -nrm, -off
        h = pts @ nrm - off
        obj = pts[h > cfg.above_table]
        if len(obj) < 20:
            raise CupNotFound("no object above the table")
        ho = obj @ nrm - off
        # 2-D coordinates in the table plane.
        e1 = np.cross(nrm, [0.0, 0.0, 1.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(nrm, e1)
        xy_all = np.column_stack([obj @ e1, obj @ e2])
        # The cup is the object the camera is aimed at: of the connected groups of 5 mm cells
        # of points above the table that rise at least 3 cm, the one nearest the optical axis
        # (the paper places the cup so that the camera looks into it); 200 points at least, so
        # that a few splinters of an edge cannot pass for it.
        cell = 0.005
        ij = np.floor((xy_all - xy_all.min(0)) / cell).astype(int)
        grid = np.zeros(ij.max(0) + 1, bool)
        grid[ij[:, 0], ij[:, 1]] = True
        # Closed by one cell first: invalid pixels along the rim's depth edges can cut a narrow
        # cup's visible wall off its far side, and the far side alone (nearest the axis) has no
        # full rim ring; pieces up to 1 cm apart are one object, the bottle stays apart.
        grid = ndimage.binary_dilation(grid, structure=np.ones((3, 3)))
        labels, n_lab = ndimage.label(grid, structure=np.ones((3, 3)))
        lab = labels[ij[:, 0], ij[:, 1]]
        tall = [
            k for k in range(1, n_lab + 1) if np.sum(lab == k) >= 200 and ho[lab == k].max() > 0.03
        ]
        if not tall:
            raise CupNotFound("no object on the table")
        off_axis = []
        for k in tall:
            c = obj[lab == k].mean(0)
            off_axis.append(np.hypot(c[0], c[1]) / c[2])
        mine = lab == tall[int(np.argmin(off_axis))]
        obj, ho, xy_all = obj[mine], ho[mine], xy_all[mine]
        # The rim: the highest 1 mm height bin that holds a real ring of points (noise at the
        # rim's edges scatters a few points millimetres above it).
        bins = np.arange(ho.min(), ho.max() + 0.001, 0.001)
        counts, edges = np.histogram(ho, bins=bins)
        need = 25
        full = np.nonzero(counts >= need)[0]
        top = float(edges[full[-1] + 1]) if len(full) else float(np.percentile(ho, 99))
        xy = xy_all[(ho > top - cfg.rim_band) & (ho <= top + 0.001)]
        if len(xy) < 10:
            raise CupNotFound("no cup rim found")
        c2, r_mid = _circle_ransac(xy, rng, cfg.circle_iters, cfg.circle_tol)
        # The rim is an annulus, wall-thick: its inner edge lies sqrt(3) standard deviations of
        # the radial spread inside the fitted mid-circle (uniform annulus).
        d = np.linalg.norm(xy - c2, axis=1)
        inl = np.abs(d - r_mid) < 2 * cfg.circle_tol
        r = float(r_mid - np.sqrt(3.0) * np.std(d[inl]))
        center = c2[0] * e1 + c2[1] * e2 + off * nrm
        self._basis = (e1, e2)
        self.cup = CupModel(nrm, off, center, r, float(top))
        return self.cup

    def region_bounds(
        self, focal: float, cx: float, cy: float
    ) -> tuple[float, float, float, float]:
        """Where the liquid region of the cup found by :meth:`find_cup` lies in the image: the
        full-frame pixel bounds (u_min, v_min, u_max, v_max) of the cylinder :meth:`measure`
        selects points in (reduced diameter, from 1 cm below the table plane to the rim).

        A cylinder's outline is made of its end circles and the lines between them, so the
        bounds of 128 points on the end circles are its bounds to within 0.1 % of its radius.
        """
        cup = self.cup
        if cup is None:
            raise CupNotFound("no cup found yet")
        e1, e2 = self._basis
        phi = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
        ring = (
            self.config.reduced_diameter
            * cup.radius
            * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
        )
        pts = np.concatenate([cup.center + h * cup.normal + ring for h in (-0.01, cup.rim_height)])
        u = focal * pts[:, 0] / pts[:, 2] + cx
        v = focal * pts[:, 1] / pts[:, 2] + cy
        return float(u.min()), float(v.min()), float(u.max()), float(v.max())

    def measure(self, frame: DepthFrame, bare: bool = False) -> Measurement:
        """This frame's liquid height in the cup found by :meth:`find_cup` (no detection when
        no cup was found). ``bare`` skips the "liquid present" test (``detect_sigmas``): what the
        pipeline reads of an empty cup, from which the test is set."""
        if self.cup is None:
            return Measurement(None, None, 0.0, 0)
        cfg = self.config
        cup = self.cup
        e1, e2 = self._basis
        win = frame.window
        k, mean_h, spread, ray = perception_kernels.liquid_region(
            frame.depth,
            win.u0,
            win.v0,
            frame.cx,
            frame.cy,
            frame.focal_px,
            cup.normal,
            cup.offset,
            cup.center,
            e1,
            e2,
            cfg.reduced_diameter * cup.radius,
            cup.rim_height,
        )
        if k < cfg.min_points:
            return Measurement(None, None, 0.0, k)
        h_r = mean_h - self.floor_height
        # Incidence angle of the viewing ray on the surface normal (the table normal).
        alpha = float(np.arccos(abs(ray @ cup.normal) / np.linalg.norm(ray)))
        raw = h_r * 1e3
        height = raw * eq1_factor(self.n, alpha) if self.transparent else raw
        if h_r < cfg.detect_sigmas * cfg.empty_se(k) and not bare:
            return Measurement(None, None, alpha, k, spread * 1e3)
        return Measurement(raw, height, alpha, k, spread * 1e3)
