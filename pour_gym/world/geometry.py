"""Container geometry, defined once.

Every cup and bottle is a thin-walled surface of revolution about its local +z axis, given by its
inner radius profile r(z). The frame of a container has its origin at the centre of the outer
bottom, +z along the axis; the inner floor lies at ``z = bottom_thickness``.

Everything else derives from the profile:

* :meth:`Container.mesh` -- the triangle mesh PyBullet loads (visual shape, camera images);
* :meth:`Container.wall_segments` -- the wall cross-section the particle liquid collides with;
* :meth:`Container.volume_ml` / :meth:`Container.height_mm` -- inner volume <-> fill height;
* :attr:`Container.rim_z`, :meth:`Container.inner_radius` -- the rim and bottom perception finds.

A user defines a new container by giving a profile::

    Container("mug", profile_z=(0.0, 0.09), profile_r=(0.04, 0.04))
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

#: Segment kinds in :meth:`Container.wall_segments`.
SEG_INNER, SEG_RIM, SEG_OUTER = 0, 1, 2


@dataclass(frozen=True)
class Container:
    """A cup or a bottle: a thin-walled surface of revolution.

    Attributes:
        name: Catalog name.
        profile_z: Heights of the profile nodes above the inner floor, m, strictly increasing,
            starting at 0. The last node is the rim (cup) or mouth (bottle).
        profile_r: Inner radius at each node, m. Linear between nodes.
        wall_thickness: Radial wall thickness, m.
        bottom_thickness: Thickness of the bottom, m; the inner floor is at this height.
        empty_mass: Mass of the empty container, kg.
        color: RGBA colour of the rendered container, each in [0, 1].
    """

    name: str
    profile_z: tuple[float, ...]
    profile_r: tuple[float, ...]
    wall_thickness: float = 0.003
    bottom_thickness: float = 0.006
    empty_mass: float = 0.2
    color: tuple[float, float, float, float] = (0.2, 0.3, 0.8, 1.0)
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        z = np.asarray(self.profile_z, float)
        r = np.asarray(self.profile_r, float)
        if z.ndim != 1 or z.shape != r.shape or len(z) < 2:
            raise ValueError(
                f"container {self.name!r}: profile_z and profile_r must be 1-D of equal length >= 2"
            )
        if z[0] != 0.0 or np.any(np.diff(z) <= 0):
            raise ValueError(
                f"container {self.name!r}: profile_z must start at 0 and increase strictly"
            )
        if np.any(r <= 0):
            raise ValueError(f"container {self.name!r}: profile_r must be positive")
        if self.wall_thickness <= 0 or self.bottom_thickness <= 0:
            raise ValueError(f"container {self.name!r}: wall and bottom thickness must be > 0")

    # ------------------------------------------------------------------ basic shape
    @property
    def floor_z(self) -> float:
        """Height of the inner floor in the container frame, m."""
        return self.bottom_thickness

    @property
    def inner_height(self) -> float:
        """Inner height from floor to rim, m."""
        return float(self.profile_z[-1])

    @property
    def rim_z(self) -> float:
        """Height of the rim (or mouth) in the container frame, m."""
        return self.bottom_thickness + self.inner_height

    @property
    def opening_radius(self) -> float:
        """Inner radius at the rim or mouth, m."""
        return float(self.profile_r[-1])

    @property
    def bottom_radius(self) -> float:
        """Inner radius at the floor, m."""
        return float(self.profile_r[0])

    @property
    def max_outer_radius(self) -> float:
        """Largest outer radius, m (bounding cylinder)."""
        return float(max(self.profile_r)) + self.wall_thickness

    def inner_radius(self, h: np.ndarray | float) -> np.ndarray | float:
        """Inner radius at height ``h`` above the inner floor, m (clamped to the profile)."""
        return np.interp(h, self.profile_z, self.profile_r)

    # ------------------------------------------------------------------ volume <-> height
    @cached_property
    def _volume_table(self) -> tuple[np.ndarray, np.ndarray]:
        # Exact frustum volumes between nodes, then fine linear tables for fast inversion.
        z = np.asarray(self.profile_z, float)
        r = np.asarray(self.profile_r, float)
        hs = np.linspace(0.0, z[-1], 2001)
        rs = np.interp(hs, z, r)
        dh = np.diff(hs)
        seg = np.pi * dh * (rs[:-1] ** 2 + rs[:-1] * rs[1:] + rs[1:] ** 2) / 3.0
        vols = np.concatenate([[0.0], np.cumsum(seg)])
        return hs, vols

    @property
    def capacity_ml(self) -> float:
        """Inner volume up to the rim or mouth, ml."""
        return float(self._volume_table[1][-1] * 1e6)

    def volume_ml(self, height_mm: np.ndarray | float) -> np.ndarray | float:
        """Inner volume below a fill height, ml.

        Args:
            height_mm: Fill height above the inner floor, mm (clamped to [0, inner height]).
        """
        hs, vols = self._volume_table
        return np.interp(np.asarray(height_mm) * 1e-3, hs, vols) * 1e6

    def height_mm(self, volume_ml: np.ndarray | float) -> np.ndarray | float:
        """Fill height above the inner floor for a liquid volume, mm (clamped at the rim)."""
        hs, vols = self._volume_table
        return np.interp(np.asarray(volume_ml) * 1e-6, vols, hs) * 1e3

    # ------------------------------------------------------------------ collision geometry
    def outer_radius(self, h: np.ndarray | float) -> np.ndarray | float:
        """Outer radius at height ``h`` above the inner floor, m."""
        return self.inner_radius(h) + self.wall_thickness

    def wall_segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The wall cross-section in the (rho, z) half-plane of the container frame.

        The wall is the closed polygon inner floor -> inner profile -> rim -> outer profile ->
        outer bottom (the segment on the axis is omitted: it is no surface).

        Returns:
            segs: (S, 4) segments ``(rho0, z0, rho1, z1)``, m.
            normals: (S, 2) unit normals pointing out of the wall material.
            kinds: (S,) ``SEG_INNER``, ``SEG_RIM`` or ``SEG_OUTER``.
        """
        z = np.asarray(self.profile_z) + self.bottom_thickness
        r = np.asarray(self.profile_r)
        ro = r + self.wall_thickness
        pts: list[tuple[float, float, int]] = [(0.0, z[0], SEG_INNER)]
        pts += [(r[i], z[i], SEG_INNER) for i in range(len(z))]
        pts += [(ro[-1], z[-1], SEG_RIM)]
        pts += [(ro[i], z[i], SEG_OUTER) for i in range(len(z) - 2, -1, -1)]
        pts += [(ro[0], 0.0, SEG_OUTER), (0.0, 0.0, SEG_OUTER)]
        segs, normals, kinds = [], [], []
        for (a_r, a_z, _), (b_r, b_z, kind) in zip(pts[:-1], pts[1:], strict=True):
            d = np.array([b_r - a_r, b_z - a_z])
            length = np.hypot(*d)
            if length < 1e-12:
                continue
            # The polygon runs clockwise in (rho, z) (floor outward, up the inside, down the
            # outside), so the material lies to the right and the outward normal is the
            # left-hand perpendicular (-dz, drho).
            segs.append((a_r, a_z, b_r, b_z))
            normals.append((-d[1] / length, d[0] / length))
            kinds.append(kind)
        return np.array(segs), np.array(normals), np.array(kinds, dtype=np.int64)

    def in_cavity(self, rho: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Whether points (radial distance, height in the container frame, m) lie in the cavity."""
        h = z - self.bottom_thickness
        return (h >= 0.0) & (h <= self.inner_height) & (rho <= self.inner_radius(h))

    # ------------------------------------------------------------------ mesh
    def mesh(self, segments: int = 48) -> tuple[np.ndarray, np.ndarray]:
        """Closed triangle mesh of the container (inner and outer skin, rim, bottom).

        Args:
            segments: Number of angular subdivisions.

        Returns:
            vertices: (V, 3) in the container frame, m.
            indices: (T*3,) triangle vertex indices, counter-clockwise seen from outside.
        """
        key = ("mesh", segments)
        if key in self._cache:
            return self._cache[key]
        segs, _, _ = self.wall_segments()
        ring = [(s[0], s[1]) for s in segs] + [(segs[-1][2], segs[-1][3])]
        ang = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
        c, s = np.cos(ang), np.sin(ang)
        verts = []
        for rho, z in ring:
            verts.append(np.stack([rho * c, rho * s, np.full_like(c, z)], axis=1))
        vertices = np.concatenate(verts)
        idx = []
        for k in range(len(ring) - 1):
            a0, b0 = k * segments, (k + 1) * segments
            for j in range(segments):
                j1 = (j + 1) % segments
                # The profile runs inside-up then outside-down; this winding puts the front
                # face toward the cavity on the inner skin and outward on the outer skin.
                idx += [a0 + j, b0 + j, a0 + j1, b0 + j, b0 + j1, a0 + j1]
        out = (vertices.astype(np.float64), np.asarray(idx, dtype=np.int32))
        self._cache[key] = out
        return out
