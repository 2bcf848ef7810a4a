"""The liquid interface: what the world, the sensing and the tests may call on a liquid.

A liquid model knows the bottle and the cup (their geometry and the cup's fixed pose), is reset
with a volume in the upright bottle and optionally a pre-fill in the cup, and is advanced with
the bottle's pose at the end of each substep. It reports volumes per region (bottle, in flight,
cup, spilled) whose sum is the initial total at every step, the ground-truth height in the cup
and what the depth camera sees of it (:class:`LiquidView`).

:class:`LiquidModel` holds the outer code both models share (the fill check, the reset/advance
guards, ground truth, payload mass, the camera's view); a model implements the ``_reset``,
``_advance``, ``_volumes``, ``positions``, ``regions``, ``cup_surface_mm`` and ``_view``
methods. The camera's view is the model's own surface and drops, never read from the scored
height (``true_cup_height_mm``; the flow liquid's level is its own volume's height, which at
rest equals it): ``tests/test_layout.py`` holds :meth:`LiquidModel.view` and the sensing
package off the scoring functions.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pour_gym.liquid.surface import HeightField
from pour_gym.world.catalog import Liquid
from pour_gym.world.geometry import Container
from pour_gym.world.transforms import Pose


@dataclass(frozen=True)
class RegionVolumes:
    """Liquid volume per region, ml. The four always add up to :attr:`total_ml`."""

    bottle_ml: float
    flight_ml: float
    cup_ml: float
    spilled_ml: float
    total_ml: float


@dataclass(frozen=True)
class LiquidView:
    """What the depth camera needs to know of the liquid at capture time.

    Attributes:
        surface_z: World height of a flat liquid surface in the cup, m, or None (an empty cup,
            or a surface that is not flat: ``field``).
        stream: (K, 3) world positions of the liquid the camera sees outside the cup's body:
            the falling stream down to where it joins the cup's liquid, splashes, spilled
            liquid, m. Each is the centre of a capsule (:attr:`stream_axis`,
            :attr:`stream_radius`).
        particle_radius: Radius of a drop at rest (a stream piece without its own radius), m.
        field: The surface in the cup as a height field when it is not flat, else None.
        stream_radius: (K,) radius of each piece, m, or None (all ``particle_radius``). A piece
            of a falling stream is as thick as its flow: by continuity its cross-section is
            A = Q / v (volume flow over speed), r = sqrt(A / pi).
        stream_axis: (K, 3) half of each piece's length along its path, m (the capsule runs
            from ``stream - axis`` to ``stream + axis``), or None (spheres).
    """

    surface_z: float | None
    stream: np.ndarray
    particle_radius: float
    field: HeightField | None = None
    stream_radius: np.ndarray | None = None
    stream_axis: np.ndarray | None = None

    def radii(self) -> np.ndarray:
        """(K,) radius of each stream piece, m."""
        if self.stream_radius is None:
            return np.full(len(self.stream), float(self.particle_radius))
        return self.stream_radius

    def axes(self) -> np.ndarray:
        """(K, 3) half-length vector of each stream piece, m (zero: a sphere)."""
        if self.stream_axis is None:
            return np.zeros((len(self.stream), 3))
        return self.stream_axis


class LiquidModel(ABC):
    """A liquid poured from a bottle into a cup (the interface both models implement).

    Args:
        liquid: The liquid's properties.
        bottle: Bottle geometry (moves with the wrist).
        cup: Cup geometry.
        cup_pose: The cup's fixed pose in the world frame.
    """

    def __init__(self, liquid: Liquid, bottle: Container, cup: Container, cup_pose: Pose) -> None:
        self.liquid = liquid
        self.bottle = bottle
        self.cup = cup
        self.cup_pose = cup_pose
        self._bottle_pose: Pose | None = None
        # The volumes and the cup's height, kept until the state changes: a control step reads
        # them ~6 and ~3 times (world, sensing, reward, info), and each costs ~5-10 us.
        self._volumes_now: RegionVolumes | None = None
        self._view_now: LiquidView | None = None
        self._height_of: tuple[float, float] = (-1.0, 0.0)  # (cup ml, its height mm)

    # ------------------------------------------------------------------ lifecycle
    def reset(
        self, bottle_pose: Pose, initial_volume_ml: float, initial_cup_height_mm: float = 0.0
    ) -> None:
        """Fill the upright bottle with ``initial_volume_ml`` and the cup to
        ``initial_cup_height_mm``: a fill within the containers' limits, as
        :func:`pour_gym.task.check_fill` returns it (:class:`~pour_gym.sim.world.PourWorld`
        checks it before it resets the liquid).
        """
        vol, pre = float(initial_volume_ml), float(initial_cup_height_mm)
        self._bottle_pose = bottle_pose
        try:
            self._reset(bottle_pose, vol, pre)
        finally:
            self._changed()

    def advance(self, bottle_poses: Sequence[Pose], dt: float) -> None:
        """Advance one substep of ``dt`` s per pose, each the bottle pose at its substep's end."""
        if not bottle_poses:
            return
        if self._bottle_pose is None:
            raise RuntimeError("reset() the liquid before stepping it")
        try:
            self._advance(bottle_poses, dt)
        finally:
            self._changed()
        self._bottle_pose = bottle_poses[-1]

    def _changed(self) -> None:
        """Forget what was kept of the state (it changed)."""
        self._volumes_now = None
        self._view_now = None

    @abstractmethod
    def _reset(self, bottle_pose: Pose, volume_ml: float, cup_height_mm: float) -> None:
        """Set the initial state (arguments already checked)."""

    @abstractmethod
    def _advance(self, bottle_poses: Sequence[Pose], dt: float) -> None:
        """Advance the state through the poses."""

    # ------------------------------------------------------------------ queries
    def volumes(self) -> RegionVolumes:
        """Volumes per region, ml; they sum to the initial total (computed once per state)."""
        if self._volumes_now is None:
            self._volumes_now = self._volumes()
        return self._volumes_now

    @abstractmethod
    def _volumes(self) -> RegionVolumes:
        """Volumes per region of the current state, ml."""

    @abstractmethod
    def positions(self) -> np.ndarray:
        """(N, 3) world positions of the model's particles or parcels, m (a copy)."""

    @abstractmethod
    def regions(self) -> np.ndarray:
        """(N,) region per entry of :meth:`positions`: 0 bottle, 1 in flight, 2 cup, 3 spilled."""

    @abstractmethod
    def cup_surface_mm(self) -> float | None:
        """Height of the model's own liquid surface in the cup above its floor, mm (None: dry)."""

    @property
    @abstractmethod
    def particle_radius(self) -> float:
        """Radius of one entry of :meth:`positions` as drawn, m."""

    @abstractmethod
    def _view(self) -> LiquidView:
        """What the camera sees of the current state (the model's own surface and drops)."""

    def true_cup_height_mm(self) -> float:
        """Ground-truth liquid height in the cup: its volume through the cup's height function."""
        return self._cup_height_mm(self.volumes().cup_ml)

    def _cup_height_mm(self, cup_ml: float) -> float:
        """``cup.height_mm(cup_ml)`` (mm), kept for the last volume asked."""
        if cup_ml != self._height_of[0]:
            self._height_of = (cup_ml, float(self.cup.height_mm(cup_ml)))
        return self._height_of[1]

    def bottle_liquid_mass(self) -> float:
        """Mass of the liquid inside the bottle, kg."""
        return self.volumes().bottle_ml * 1e-6 * self.liquid.density

    def view(self) -> LiquidView:
        """What the depth camera sees of this liquid: the surface in the cup (flat, or a height
        field) and the drops (stream, splashes, spill), computed once per state."""
        if self._view_now is None:
            self._view_now = self._view()
        return self._view_now
