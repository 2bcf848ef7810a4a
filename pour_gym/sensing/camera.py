"""A structured-light RGB-D camera (Xtion Pro / Kinect v1) that sees liquids as the device does.

PyBullet's TinyRenderer draws the rigid scene; this module turns its depth buffer into what the
device reports, and composites the liquid:

* every depth goes through the device's triangulation: disparity = f b / z, Gaussian disparity
  noise (axial sigma_z(z, theta) of Nguyen, Izadi & Lovell 2012, spatially correlated over 4x4
  px blocks as the device's correlation window makes it), quantisation to 1/8 px, and lateral
  noise (the sample position jitters by sigma_L(theta) px);
* pixels at grazing angles (> 80 deg), in the projector's shadow, at depth edges or out of
  range are invalid, reported as depth 0 (as the OpenNI driver reports them);
* an opaque liquid (milk, orange juice) returns its surface;
* a transparent liquid (water, carbonated water, olive oil) is ray traced: the camera ray is
  refracted at the surface (Snell) and meets the cup bottom or wall at P; the projector ray that
  lights P through the surface is found by Fermat's principle (Newton's method on
  sin a = n sin b); the device triangulates the two straight rays it believes in, so the
  bottom appears far higher than it is and the liquid far lower. Eq. 1 of Do & Burgard is
  *not* used here;
* the falling stream is drawn as capsules as thick as its flow and seen through the device's
  9x9 px correlation window: where it fills at least half a pixel's window an opaque stream
  returns its depth (a transparent one scatters the pattern: invalid), where it fills under a
  quarter the window matches what lies behind it, in between the pixel is invalid. Carbonated
  water is treated as water: bubbles are not modelled.

Camera frame: x right, y down, z forward (optical axis). The projector sits ``baseline`` metres
along the camera's +x. The world frame is the table frame of :mod:`pour_gym.world.scene`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pour_gym.cache import BoundedCache, KeepEqual
from pour_gym.liquid.base import LiquidView
from pour_gym.sensing import liquid_kernels, perception_kernels, raycast
from pour_gym.sensing.camera_numpy import NumpyReference
from pour_gym.world.catalog import Liquid
from pour_gym.world.geometry import Container
from pour_gym.world.scene import (
    CAMERA_POSITION,
    LIGHT_DIRECTION,
    TABLE_HALF_EXTENTS,
    TABLE_RGBA,
    TABLE_TOP_CENTER,
    Scene,
)

RENDERERS = ("raycast", "tinyrenderer")


@dataclass(frozen=True)
class CameraConfig:
    """The depth camera and its placement.

    Attributes:
        width, height: Full image size, px.
        focal_px: Focal length, px (Xtion Pro / Kinect v1 depth camera: ~570).
        baseline: Projector-camera baseline, m.
        subpixel: Disparity resolution, px (the device refines to 1/8 px).
        z_min, z_max: Valid depth range, m.
        position: Camera centre in the world frame, m (25 cm from the cup bottom horizontally,
            75 cm above it, as in the paper).
        target: Point the optical axis goes through, m (the cup bottom centre).
        grazing_deg: Surfaces seen at more than this angle from their normal are invalid, deg.
        edge_jump: Depth jump between neighbours that marks an edge (both invalid), m.
        noise_block: Side of the blocks over which disparity noise is correlated, px.
        crop_margin: Margin around the cup's projected outline in the per-step crop, px.
        noise: False turns off all noise (ideal triangulation with quantisation only).
        correlation_px: Side of the window over which the device matches its pattern, px
            (9 on the Kinect v1 and the Xtion Pro).
        match_spread_px: On a liquid surface that is not flat, a pixel's disparity is the
            median of its correlation window's sub-ray disparities; where they spread by more
            than this, px (a robust standard deviation), the pattern does not match (the pixel
            is invalid): a crater under a stream that lenses the pattern, splashes, the edge
            of a puddle.
        stream_seen_frac: A pixel returns the stream's depth where the stream covers at least
            this fraction of its correlation window (the window's matching peak is the
            stream's); a transparent stream there scatters the pattern (invalid).
        stream_lost_frac: Where the stream covers less than this fraction, the window matches
            what lies behind it; in between the match is ambiguous and the pixel invalid.
        renderer: How the per-step crop is drawn: ``"raycast"`` (analytic ray caster of the
            cup, bottle and table, :mod:`pour_gym.sensing.raycast`) or ``"tinyrenderer"``
            (PyBullet's). Full frames (reset, ``render()``) always use TinyRenderer.
    """

    width: int = 640
    height: int = 480
    focal_px: float = 570.3
    baseline: float = 0.075
    subpixel: float = 0.125
    z_min: float = 0.45
    z_max: float = 3.5
    position: tuple[float, float, float] = CAMERA_POSITION
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    grazing_deg: float = 80.0
    edge_jump: float = 0.04
    noise_block: int = 4
    crop_margin: int = 6
    noise: bool = True
    correlation_px: int = 9
    match_spread_px: float = 1.0
    stream_seen_frac: float = 0.5
    stream_lost_frac: float = 0.25
    renderer: str = "raycast"

    def __post_init__(self) -> None:
        if self.renderer not in RENDERERS:
            raise ValueError(f"unknown renderer {self.renderer!r}; valid: {', '.join(RENDERERS)}")

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    def rotation(self) -> np.ndarray:
        """Camera-to-world rotation, columns (right, down, forward)."""
        f = np.asarray(self.target, float) - np.asarray(self.position, float)
        f /= np.linalg.norm(f)
        r = np.cross(f, [0.0, 0.0, 1.0])
        r /= np.linalg.norm(r)
        d = np.cross(f, r)
        return np.stack([r, d, f], axis=1)


@dataclass(frozen=True)
class DeviceError:
    """The device's systematic depth error and noise level (one per episode under
    ``Pour-v1(randomize=...)``; the default is none).

    Attributes:
        depth_bias: Added to every valid depth, m.
        depth_scale: Multiplies every valid depth (before the bias).
        noise_scale: Multiplies the axial disparity noise (the correlated and the white part).
    """

    depth_bias: float = 0.0
    depth_scale: float = 1.0
    noise_scale: float = 1.0

    def apply(self, depth: np.ndarray) -> np.ndarray:
        """``depth`` (m, 0 = invalid) with the systematic error, in place."""
        if self.depth_bias or self.depth_scale != 1.0:
            raycast.systematic_error(depth, self.depth_scale, self.depth_bias)
        return depth


@dataclass(frozen=True)
class Window:
    """A pixel window of the full image: columns u0..u0+width-1, rows v0..v0+height-1."""

    u0: int
    v0: int
    width: int
    height: int


@dataclass
class DepthFrame:
    """One capture.

    Attributes:
        rgb: (H, W, 3) uint8 colour image.
        depth: (H, W) float32 metric depth along the optical axis, m; 0 where invalid.
        window: Where the image lies in the full 640x480 frame.
        focal_px, cx, cy: Intrinsics of the full frame, px.
        rotation: (3, 3) camera-to-world rotation. position: (3,) camera centre, m.
    """

    rgb: np.ndarray
    depth: np.ndarray
    window: Window
    focal_px: float
    cx: float
    cy: float
    rotation: np.ndarray
    position: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        return self.depth > 0

    def window_of(self, win: Window) -> DepthFrame:
        """The part of this frame inside ``win`` (a window of the full image, within this one)."""
        du, dv = win.u0 - self.window.u0, win.v0 - self.window.v0
        sl = (slice(dv, dv + win.height), slice(du, du + win.width))
        return DepthFrame(
            self.rgb[sl],
            self.depth[sl],
            win,
            self.focal_px,
            self.cx,
            self.cy,
            self.rotation,
            self.position,
        )

    def points_camera(self) -> np.ndarray:
        """(M, 3) valid points in the camera frame, m (raster order)."""
        return perception_kernels.valid_points(
            self.depth, self.window.u0, self.window.v0, self.cx, self.cy, self.focal_px
        )

    def points_world(self) -> np.ndarray:
        """(M, 3) valid points in the world (table) frame, m."""
        return self.points_camera() @ self.rotation.T + self.position


#: The table top (the plane z = 0) as the scene builds it: x, y bounds, m.
_TABLE_LO = np.array(TABLE_TOP_CENTER) - np.array(TABLE_HALF_EXTENTS[:2])
_TABLE_HI = np.array(TABLE_TOP_CENTER) + np.array(TABLE_HALF_EXTENTS[:2])
#: Where TinyRenderer samples pixel (u, v) of our frustum: at (u - 0.5, v + 0.5) px (it
#: rasterises at integer pixel corners and flips the rows). The ray caster casts the same rays,
#: so that both renderers give the device model the same depths.
_TINY_SAMPLE = (-0.5, 0.5)
#: Pixel rays by (camera, window, sample offset): they depend on nothing else (the full frame's
#: and the crop's of each camera placement).
_RAYS = BoundedCache(32)
_RENDERS_MAX = 8  # ~11 MB each: every bottle and cup of the catalogs
#: Full-frame renders of the scene with the bottle upright, by (bottle, cup, camera, clip planes,
#: window, wrist angle).
_RENDERS = BoundedCache(_RENDERS_MAX)
#: The noise-free part of the device model on those renders (``RGBDSensor._capture_at_rest``).
_GEOMETRY = BoundedCache(_RENDERS_MAX)


def _geometry_arrays(h: int, w: int) -> tuple[np.ndarray, ...]:
    """Room for the noise-free part of the device model on an (h, w) frame: disparity, axial
    and lateral noise scales (float), invalid flag, surface, projector shadow (bool), in the
    order of :func:`~pour_gym.sensing.raycast.device_report`'s first arguments."""
    return (*(np.empty((h, w)) for _ in range(3)), *(np.empty((h, w), np.bool_) for _ in range(3)))


class RGBDSensor(NumpyReference):
    """Simulated structured-light RGB-D camera over a :class:`~pour_gym.world.scene.Scene`.

    Args:
        scene: The rigid scene (rendered with TinyRenderer).
        liquid: The liquid's optical properties.
        config: Camera parameters and placement.
        near, far: Render clip planes, m.
    """

    def __init__(
        self,
        scene: Scene,
        liquid: Liquid,
        config: CameraConfig | None = None,
        near: float = 0.3,
        far: float = 2.0,
    ) -> None:
        self.scene = scene
        self.cup: Container = scene.cup
        self.liquid = liquid
        self.config = config or CameraConfig()
        self.near, self.far = near, far
        #: The device's systematic error and noise level (none by default).
        self.error = DeviceError()
        #: Full frames by the ray caster too (a sensor placed once per episode, whose full
        #: frames no render of another episode can serve: ``Pour-v1(randomize=...)``).
        self.cast_full_frames = False
        cfg = self.config
        self.R = cfg.rotation()
        self.C = np.asarray(cfg.position, float)
        self.projector = self.C + cfg.baseline * self.R[:, 0]
        up = -self.R[:, 1]
        self._view = scene.view_matrix(self.C, self.C + self.R[:, 2], up)
        self.crop = self._cup_window()
        # The revolved bodies of the ray caster: the cup, then the bottle.
        bodies = (self.cup, scene.bottle)
        secs = [c.wall_segments()[0] for c in bodies]
        self._segs = np.zeros((2, max(len(x) for x in secs), 4))
        for k, x in enumerate(secs):
            self._segs[k, : len(x)] = x
        self._nseg = np.array([len(x) for x in secs], np.int64)
        self._bound = np.array([[c.max_outer_radius, 0.0, c.rim_z] for c in bodies])
        colors = [(0, 0, 0), TABLE_RGBA[:3], self.cup.color[:3], scene.bottle.color[:3]]
        self._colors = 255.0 * np.array(colors)  # by body id + 1 (none, table, cup, bottle)
        self._light = np.array(LIGHT_DIRECTION) / np.linalg.norm(LIGHT_DIRECTION)
        crop = self.crop
        # The refraction trace while the surface rests (its height and pixels the key).
        self._trace_cache = BoundedCache(1)
        # The ray caster's table and cup by window: the crop's, and the last few windows'.
        self._static = BoundedCache(5, keep=KeepEqual(crop))
        # Pixel rays by (window, sample offset): the full frame's, the crop's, the last windows'.
        self._rays = BoundedCache(12, keep=KeepEqual(crop, first=True))
        # The device model's noise-free part by window, the most recently used few.
        self._device_geo = BoundedCache(4, refresh=True)
        # Each stage's backend, chosen once: the compiled kernels (the crop ray cast), or the
        # numpy reference with the crop drawn by TinyRenderer (renderer="tinyrenderer", the
        # path the tests hold the kernels to). Full frames are TinyRenderer's either way.
        compiled = self.config.renderer == "raycast"
        self._draw_crop = self._cast_window if compiled else self._render
        self._draw_surface = self._surface_compiled if compiled else self._surface
        self._device_backend = self._device_compiled if compiled else self._device_numpy

    # ------------------------------------------------------------------ geometry
    def project(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World points to full-frame pixel coordinates (u, v) and depth z, m."""
        cam = (pts - self.C) @ self.R
        z = cam[:, 2]
        f = self.config.focal_px
        return cam[:, 0] * f / z + self.config.cx, cam[:, 1] * f / z + self.config.cy, z

    def _cup_window(self) -> Window:
        cup = self.cup
        ang = np.linspace(0, 2 * np.pi, 64, endpoint=False)
        r = cup.max_outer_radius
        pts = [
            np.stack([r * np.cos(ang), r * np.sin(ang), np.full_like(ang, z)], 1)
            for z in (0.0, cup.rim_z)
        ]
        u, v, _ = self.project(self.scene.cup_pose.apply(np.concatenate(pts)))
        m = self.config.crop_margin
        u0 = max(0, int(np.floor(u.min())) - m)
        v0 = max(0, int(np.floor(v.min())) - m)
        u1 = min(self.config.width, int(np.ceil(u.max())) + m + 1)
        v1 = min(self.config.height, int(np.ceil(v.max())) + m + 1)
        return Window(u0, v0, u1 - u0, v1 - v0)

    def _rays_of(self, win: Window, du: float = 0.0, dv: float = 0.0) -> np.ndarray:
        """The pixel rays of a window: the full frame's and the crop's computed once per camera
        placement (all sensors), those of windows inside the crop sliced from the crop's (per
        sensor, the last few)."""
        key = (win, du, dv)
        rays = self._rays.get(key)
        if rays is not None:
            return rays
        if win != self.crop and win.width < self.config.width:
            c = self._rays_of(self.crop, du, dv)
            v, u = win.v0 - self.crop.v0, win.u0 - self.crop.u0
            rays = np.ascontiguousarray(c[v : v + win.height, u : u + win.width])
        else:
            shared = (self.config, win, du, dv)
            if shared not in _RAYS:
                _RAYS[shared] = self._pixel_rays(win, du, dv)
            rays = _RAYS[shared]
        self._rays[key] = rays
        return rays

    def _pixel_rays(self, win: Window, du: float = 0.0, dv: float = 0.0) -> np.ndarray:
        """(H, W, 3) world directions (unnormalised, unit forward component) of the pixels,
        through their centres shifted by (du, dv) px."""
        cfg = self.config
        uu, vv = np.meshgrid(
            np.arange(win.u0, win.u0 + win.width) + du, np.arange(win.v0, win.v0 + win.height) + dv
        )
        d = np.stack(
            [(uu - cfg.cx) / cfg.focal_px, (vv - cfg.cy) / cfg.focal_px, np.ones_like(uu, float)],
            -1,
        )
        return d @ self.R.T

    # ------------------------------------------------------------------ capture
    def capture(
        self,
        view: LiquidView,
        rng: np.random.Generator,
        full: bool = False,
        window: Window | None = None,
    ) -> DepthFrame:
        """Capture one RGB-D frame.

        Args:
            view: The liquid's surface and stream.
            rng: Random generator for the noise (hand down the env's ``np_random``).
            full: The full 640x480 frame instead of the crop around the cup.
            window: A window inside the crop to capture instead of the whole crop (the device
                model then sees only it: its first and last rows and columns lack neighbours).
        """
        cfg = self.config
        if full:
            win = Window(0, 0, cfg.width, cfg.height)
        else:
            win = self.crop if window is None else window
            c = self.crop
            if not (
                c.u0 <= win.u0
                and c.v0 <= win.v0
                and win.u0 + win.width <= c.u0 + c.width
                and win.v0 + win.height <= c.v0 + c.height
            ):
                raise ValueError(f"window {win} is not inside the crop {c}")
        # The frame is drawn to the crop's right edge: the surfaces there can shadow the window
        # from the projector (to the camera's right). The device reports the window alone.
        asked = win
        if not full:
            win = Window(win.u0, win.v0, self.crop.u0 + self.crop.width - win.u0, win.height)
        rays = self._rays_of(win)  # forward component 1: point = C + z * ray
        # 1. The rigid scene: the crop ray cast (or rendered), full frames rendered.
        if full and self.cast_full_frames:
            rgb, z, normal = self._cast_window(win, rays)
        elif full:
            # The rigid scene moves only with the wrist: at rest (every reset: the bottle
            # upright) the full frame's render and normals are reused; the noise is drawn afresh.
            key = self._render_key(win)
            if key in _RENDERS and cfg.renderer == "raycast" and not len(view.stream):
                return self._capture_at_rest(key, view, rng)
            rgb, z, normal = self._render(win, rays, keep=True)
        else:
            rgb, z, normal = self._draw_crop(win, rays)
        # 2. The liquid composited: its surface (refracted when transparent) and its stream.
        disp_extra = np.zeros_like(z)  # disparity override for refracted pixels (px), 0 = none
        invalid = ~np.isfinite(z)
        if view.field is not None:
            self._draw_field(view.field, win, rays, z, normal, rgb, disp_extra, invalid)
        elif view.surface_z is not None:
            self._draw_surface(view.surface_z, win, rays, z, normal, rgb, disp_extra)
        if len(view.stream):
            self._draw_stream(view, win, z, normal, rgb, invalid, disp_extra)
        # 3. The device model: triangulation, noise, quantisation, invalid pixels.
        depth = self._device(
            z, rays, normal, disp_extra, invalid, rng, asked.width, None if full else win
        )
        return DepthFrame(
            np.ascontiguousarray(rgb[:, : asked.width]),
            self.error.apply(depth.astype(np.float32)),
            asked,
            cfg.focal_px,
            cfg.cx,
            cfg.cy,
            self.R,
            self.C,
        )

    def _render_key(self, win: Window) -> tuple:
        """The key of a render of ``win``: the scene's bodies, the camera and the wrist angle."""
        cfg, n, f = self.config, self.near, self.far
        return (self.scene.bottle, self.cup, cfg, n, f, win, round(self.scene.wrist_angle(), 9))

    def _render(self, win: Window, rays: np.ndarray, keep: bool = False):
        """The rigid scene by TinyRenderer: colour, depth along the optical axis and normals.

        With ``keep`` (full frames) a render with the bottle upright is kept
        (``_RENDERS``) and reused while the scene rests.
        """
        key = self._render_key(win)
        if key in _RENDERS:
            return tuple(a.copy() for a in _RENDERS[key])
        cfg, n, f = self.config, self.near, self.far
        fx = cfg.focal_px
        left = (win.u0 - 0.5 - cfg.cx) / fx * n
        right = (win.u0 + win.width - 0.5 - cfg.cx) / fx * n
        top = (cfg.cy - (win.v0 - 0.5)) / fx * n
        bottom = (cfg.cy - (win.v0 + win.height - 0.5)) / fx * n
        proj = self.scene.projection_matrix(left, right, bottom, top, n, f)
        rgb, buf, seg = self.scene.render(win.width, win.height, self._view, proj)
        z = (f * n / (f - (f - n) * buf.astype(np.float64))).astype(np.float64)
        z[seg < 0] = np.inf
        normal = self._normals(z, rays)
        if keep and key[-1] == 0.0:
            _RENDERS[key] = (rgb.copy(), z.copy(), normal.copy())
        return rgb, z, normal

    def _cast_window(self, win: Window, rays: np.ndarray):
        """:meth:`_cast` of ``win``, on the rays TinyRenderer samples."""
        return self._cast(win, self._rays_of(win, *_TINY_SAMPLE), rays)

    def _draw_stream(self, view, win, z, normal, rgb, invalid, disp_extra) -> None:
        """Composite the stream into the frame, in place, as the device's correlation window
        sees it (:func:`~pour_gym.sensing.liquid_kernels.stream_window`): each piece a capsule
        as thick as its flow (:class:`~pour_gym.liquid.base.LiquidView`), returned where it
        fills enough of a pixel's window, else what lies behind it, or nothing. Both renderers
        use the compiled kernels here (``tests/test_sensing.py`` holds them to the rule on
        streams of known width)."""
        cfg = self.config
        axis = view.axes()
        ua, va, za = self.project(view.stream - axis)
        ub, vb, zb = self.project(view.stream + axis)
        rad = view.radii()
        zc = 0.5 * (za + zb)
        cov, zst = np.empty(z.shape), np.empty(z.shape)
        liquid_kernels.stream_coverage(
            ua, va, za, ub, vb, zb, rad * cfg.focal_px / zc, rad, win.u0, win.v0, z, cov, zst
        )
        liquid_kernels.stream_window(
            cov, zst, cfg.correlation_px, cfg.stream_seen_frac, cfg.stream_lost_frac,
            self.liquid.transparent, (255 * np.asarray(self.liquid.color)).astype(np.uint8),
            -self.R[:, 2], z, normal, rgb, invalid, disp_extra,
        )  # fmt: skip

    def _surface_compiled(self, zs, win, rays, z, normal, rgb, disp_extra) -> None:
        """:meth:`_surface` by the compiled kernels of :mod:`pour_gym.sensing.liquid_kernels`."""
        c = self.crop
        if win.width > c.width:  # the full frame: the cup and its liquid lie in the crop
            sl = (slice(c.v0, c.v0 + c.height), slice(c.u0, c.u0 + c.width))
            self._surface_compiled(zs, c, rays[sl], z[sl], normal[sl], rgb[sl], disp_extra[sl])
            return
        cp = self.scene.cup_pose
        r_in = float(self.cup.inner_radius(zs - cp.position[2] - self.cup.floor_z))
        on = np.empty(z.shape, np.bool_)
        opaque = not self.liquid.transparent
        color = 255 * np.asarray(self.liquid.color)
        n_on = liquid_kernels.surface_pixels(
            self.C,
            rays,
            z,
            zs,
            cp.rotation,
            cp.position,
            r_in,
            on,
            opaque,
            color.astype(np.uint8),
            normal,
            rgb,
        )
        if opaque or not n_on:
            return
        # The trace depends only on the surface height and the pixels: reuse it while the
        # surface rests.
        key = (round(zs, 7), win, on.tobytes())
        if key in self._trace_cache:
            disp, nz = self._trace_cache[key]
        else:
            disp, nz = liquid_kernels.refraction_trace(
                self.C,
                rays,
                on,
                n_on,
                zs,
                self.liquid.refractive_index,
                cp.position,
                cp.position[2] + self.cup.floor_z,
                self.cup.bottom_radius,
                np.asarray(self.cup.profile_z, float),
                np.asarray(self.cup.profile_r, float),
                self.projector,
                self.R,
                self.config.focal_px,
            )
            self._trace_cache[key] = (disp, nz)
        liquid_kernels.draw_refracted(
            on, disp, nz, np.asarray(self.liquid.color), disp_extra, normal, rgb
        )

    def _draw_field(self, field, win, rays, z, normal, rgb, disp_extra, invalid) -> None:
        """Composite a surface that is not flat (a height field) into the frame, in place: each
        pixel's own disparity (:meth:`_trace_field`), then the disparity the device matches
        over its correlation window (:func:`~pour_gym.sensing.liquid_kernels.match_window`):
        the window's median, invalid where its sub-rays spread by more than
        ``match_spread_px``.
        """
        c = self.crop
        if win.width > c.width:  # the full frame: the cup and its liquid lie in the crop
            sl = (slice(c.v0, c.v0 + c.height), slice(c.u0, c.u0 + c.width))
            self._draw_field(
                field, c, rays[sl], z[sl], normal[sl], rgb[sl], disp_extra[sl], invalid[sl]
            )
            return
        before = invalid.copy()
        on = self._trace_field(field, win, rays, z, normal, rgb, disp_extra, invalid)
        if on is None:
            return
        cfg = self.config
        surf = on > 0
        if self.liquid.transparent:
            own, ok = disp_extra, surf & ~invalid
        else:
            own = cfg.focal_px * cfg.baseline / np.where(surf, z, 1.0)
            ok = surf & ~before
        matched = np.zeros_like(disp_extra)
        bad = np.empty(on.shape, np.bool_)
        liquid_kernels.match_window(
            on, own, ok, cfg.correlation_px, cfg.match_spread_px, matched, bad
        )
        disp_extra[surf] = matched[surf]
        invalid[surf] = before[surf] | bad[surf]

    def _trace_field(self, field, win, rays, z, normal, rgb, disp_extra, invalid):
        """Each pixel's own view of a height-field surface, in place: an opaque one returns its
        surface, a transparent one is traced through its local normals
        (:func:`~pour_gym.sensing.liquid_kernels.field_refraction`; ``disp_extra`` then holds
        each pixel's disparity); both renderers use the compiled kernels here
        (``tests/test_surface.py`` holds them to Snell's law on tilted planes and to the flat
        path on a flat field). Returns the (H, W) int8 pixels that meet it, or None."""
        cp = self.scene.cup_pose.position
        h, w = z.shape
        on = np.empty((h, w), np.int8)
        hit = np.empty((h, w))
        nrm = np.empty((h, w, 3))
        pz, pr = np.asarray(self.cup.profile_z, float), np.asarray(self.cup.profile_r, float)
        floor = float(cp[2] + self.cup.floor_z)
        n_on = liquid_kernels.field_pixels(
            self.C, rays, z, field.z, field.x0, field.y0, field.cell, float(field.z.max()),
            float(field.z.min()), floor, cp, pz, pr, float(pr.max()), on, hit, nrm,
        )  # fmt: skip
        if not n_on:
            return None
        if not self.liquid.transparent:
            color = (255 * np.asarray(self.liquid.color)).astype(np.uint8)
            liquid_kernels.draw_field_opaque(on, hit, nrm, color, z, normal, rgb)
            return on
        liquid_kernels.field_refraction(
            self.C, rays, on, hit, nrm, self.liquid.refractive_index, cp, floor,
            self.cup.bottom_radius, pz, pr, self.projector, self.R, self.config.focal_px,
            np.asarray(self.liquid.color, float), disp_extra, normal, rgb, invalid,
        )  # fmt: skip
        return on

    def _cast(self, win: Window, cast_rays: np.ndarray, rays: np.ndarray):
        """The rigid scene by the analytic ray caster (:mod:`pour_gym.sensing.raycast`):
        colour (flat, Lambert-shaded), depth along the optical axis and normals.

        ``cast_rays`` are the rays TinyRenderer samples (see ``_TINY_SAMPLE``), ``rays`` the
        pixel-centre rays the rest of the capture uses with either renderer's depths.
        """
        static = self._static.get(win)
        c = self.crop
        inside = (
            c.u0 <= win.u0
            and c.v0 <= win.v0
            and win.u0 + win.width <= c.u0 + c.width
            and win.v0 + win.height <= c.v0 + c.height
        )
        if static is None and win != c and inside:
            # A window inside the crop: the crop's table and cup, sliced.
            self._cast(c, self._rays_of(c, *_TINY_SAMPLE), self._rays_of(c))
            v, u = win.v0 - c.v0, win.u0 - c.u0
            sl = (slice(v, v + win.height), slice(u, u + win.width))
            static = tuple(a[sl].copy() for a in self._static[c])
            self._static[win] = static
        if static is None:
            # The table and the cup never move: cast them once per window.
            cp = self.scene.cup_pose
            z0 = np.empty((win.height, win.width))
            body0 = np.empty((win.height, win.width), np.int64)
            raycast.cast_table(self.C, cast_rays, _TABLE_LO, _TABLE_HI, z0, body0)
            raycast.cast_bodies(
                self.C,
                cast_rays,
                self._segs[:1],
                self._nseg[:1],
                cp.rotation[None],
                cp.position[None],
                self._bound[:1],
                1,
                z0,
                body0,
                (0, win.height),
                (0, win.width),
            )
            normal0, rgb0 = self._shaded(z0, body0, rays)
            static = (z0, body0, normal0, rgb0)
            self._static[win] = static
        z0, body0, normal0, rgb0 = static
        bp = self.scene.bottle_pose()
        cfg = self.config
        rows, cols = raycast.box_pixels(
            self.C,
            self.R,
            cfg.focal_px,
            cfg.cx,
            cfg.cy,
            *_TINY_SAMPLE,
            bp.rotation,
            bp.position,
            self._bound[1],
            (win.u0, win.v0, win.width, win.height),
        )
        if rows[0] == rows[1] or cols[0] == cols[1]:  # the bottle is not in the window
            return rgb0.copy(), z0.copy(), normal0.copy()
        z, body = z0.copy(), body0.copy()
        raycast.cast_bodies(
            self.C,
            cast_rays,
            self._segs[1:],
            self._nseg[1:],
            bp.rotation[None],
            bp.position[None],
            self._bound[1:],
            2,
            z,
            body,
            rows,
            cols,
        )
        if np.array_equal(body, body0):  # nor the bottle itself
            return rgb0.copy(), z, normal0.copy()
        normal, rgb = self._shaded(z, body, rays)
        return rgb, z, normal

    def _shaded(self, z: np.ndarray, body: np.ndarray, rays: np.ndarray):
        """Normals (H, W, 3) from the depth map and the Lambert-shaded colour (H, W, 3) uint8."""
        normal = np.empty((*z.shape, 3))
        raycast.normals(self.C, z, rays, normal)
        rgb = np.empty((*z.shape, 3), np.uint8)
        raycast.shade(normal, body, self._colors, self._light, rgb)
        return normal, rgb

    def _device(
        self, z, rays, normal, disp_extra, invalid, rng, w_out=None, win=None
    ) -> np.ndarray:
        """Triangulate as the device: disparity, noise, quantisation, invalid pixels.

        Reports the first ``w_out`` columns (default all); the others only shadow them. With
        ``win`` (the frame's window) the compiled path keeps the noise-free part from the
        window's previous frame and redoes it where the scene changed.

        The compiled kernels (:mod:`pour_gym.sensing.raycast`) by default; the numpy
        reference (:meth:`_device_numpy`) with ``CameraConfig(renderer="tinyrenderer")``, the
        one the tests hold the kernels to.
        """
        w_out = z.shape[1] if w_out is None else w_out
        return self._device_backend(z, rays, normal, disp_extra, invalid, rng, w_out, win)

    def _device_compiled(self, z, rays, normal, disp_extra, invalid, rng, w_out, win):
        """:meth:`_device` by the compiled kernels."""
        cfg = self.config
        fb, grazing = cfg.focal_px * cfg.baseline, float(np.radians(cfg.grazing_deg))
        args = (z, rays, normal, disp_extra, invalid, fb, grazing)
        if win is None:
            geo = _geometry_arrays(*z.shape)
            raycast.device_geometry(*args, *geo[:5])
        else:
            # Kept per window from the previous frame and redone where the scene changed
            # (the same values: it is a function of the pixel's inputs).
            kept = self._device_geo.get(win)
            if kept is None:
                kept = (np.full((*z.shape, 6), np.nan), _geometry_arrays(*z.shape))
                self._device_geo[win] = kept
            last, geo = kept
            raycast.device_geometry_changed(*args, last, *geo[:5])
        raycast.device_shadow(geo[0], geo[4], geo[5])
        return self._report(geo, self._noise(z.shape[0], w_out, rng), w_out)

    def _report(self, geo, noise, w_out: int) -> np.ndarray:
        """:func:`~pour_gym.sensing.raycast.device_report` of the noise-free part ``geo`` (see
        :func:`_geometry_arrays`) with the draws ``noise`` of :meth:`_noise`."""
        cfg, (block, white, bits) = self.config, noise
        fb = cfg.focal_px * cfg.baseline
        return raycast.device_report(
            *geo,
            fb,
            cfg.subpixel,
            cfg.z_min,
            cfg.z_max,
            cfg.edge_jump,
            cfg.noise,
            block,
            cfg.noise_block,
            white,
            bits,
            w_out,
        )

    def _noise(self, h: int, w: int, rng: np.random.Generator):
        """The device's random numbers for an (h, w) frame, in the order both paths draw them:
        correlated blocks and white disparity noise (standard normals), and 64 random bits per
        pixel for the lateral jitter (32 for u, 32 for v)."""
        b = self.config.noise_block
        if not self.config.noise:
            return np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1), np.uint64)
        block = rng.standard_normal(((h + b - 1) // b, (w + b - 1) // b))
        white = rng.standard_normal((h, w))
        k = self.error.noise_scale
        if k != 1.0:
            block *= k
            white *= k
        bits = rng.bit_generator.random_raw((h, w))
        return block, white, bits

    def _capture_at_rest(self, key, view: LiquidView, rng: np.random.Generator) -> DepthFrame:
        """:meth:`capture` of a full frame of the scene at rest (the bottle upright, no stream),
        its render cached under ``key``: the noise-free part of the device model is kept per
        scene, and only the crop (where the liquid is) and the shadows along the crop's rows
        are redone; the noise is drawn afresh, as on every frame."""
        cfg = self.config
        fb, grazing = cfg.focal_px * cfg.baseline, float(np.radians(cfg.grazing_deg))
        rgb0, z0, normal0 = _RENDERS[key]
        h, w = z0.shape
        full = Window(0, 0, w, h)
        if key not in _GEOMETRY:
            geo = _geometry_arrays(h, w)
            disp, sig, jump, flag, finite, shadow = geo
            raycast.device_geometry(
                z0,
                self._rays_of(full),
                normal0,
                np.zeros((h, w)),
                ~np.isfinite(z0),
                fb,
                grazing,
                disp,
                sig,
                jump,
                flag,
                finite,
            )
            raycast.device_shadow(disp, finite, shadow)
            _GEOMETRY[key] = geo
        # The liquid in the crop, drawn on copies of the crop's part of the render.
        c = self.crop
        rows, cols = slice(c.v0, c.v0 + c.height), slice(c.u0, c.u0 + c.width)
        rgb = rgb0.copy()
        z, normal = z0[rows, cols].copy(), normal0[rows, cols].copy()
        disp_extra, invalid = np.zeros_like(z), ~np.isfinite(z)
        rays = self._rays_of(c)
        if view.field is not None:
            self._draw_field(view.field, c, rays, z, normal, rgb[rows, cols], disp_extra, invalid)
        elif view.surface_z is not None:
            self._surface_compiled(view.surface_z, c, rays, z, normal, rgb[rows, cols], disp_extra)
        # The kept arrays, with the crop's pixels and rows redone (restored after: they are
        # shared by every sensor of this scene).
        geo = _GEOMETRY[key]
        saved = [a[rows].copy() for a in geo]
        try:
            disp, sig, jump, flag, finite, shadow = geo
            raycast.device_geometry(
                z,
                rays,
                normal,
                disp_extra,
                invalid,
                fb,
                grazing,
                disp[rows, cols],
                sig[rows, cols],
                jump[rows, cols],
                flag[rows, cols],
                finite[rows, cols],
            )
            raycast.device_shadow(disp[rows], finite[rows], shadow[rows])
            depth = self._report(geo, self._noise(h, w, rng), w)
        finally:
            for a, b in zip(geo, saved, strict=True):
                a[rows] = b
        return DepthFrame(
            rgb,
            self.error.apply(depth.astype(np.float32)),
            full,
            cfg.focal_px,
            cfg.cx,
            cfg.cy,
            self.R,
            self.C,
        )
