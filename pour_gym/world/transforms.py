"""Rigid poses in the world (table) frame: x toward the bottle's far side, z up, origin at the
centre of the cup's outer bottom on the table top."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pose:
    """A rigid transform from a body frame to the world frame.

    Attributes:
        position: (3,) origin of the body frame in the world, m.
        rotation: (3, 3) rotation matrix, body axes as columns.
    """

    position: np.ndarray
    rotation: np.ndarray

    @staticmethod
    def identity(position=(0.0, 0.0, 0.0)) -> Pose:
        return Pose(np.asarray(position, float), np.eye(3))

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Body-frame points (..., 3) to world, m."""
        return points @ self.rotation.T + self.position

    def inverse_apply(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) to the body frame, m."""
        return (points - self.position) @ self.rotation


class Poses(Sequence):
    """Several poses held as two arrays (the bottle's at the end of each substep): a sequence
    of :class:`Pose` whose items are made when indexed, and whose arrays the liquid models read
    whole (:func:`pose_arrays`) instead of restacking a list of poses every control step.

    Attributes:
        positions: (K, 3) origins of the body frames in the world, m.
        rotations: (K, 3, 3) rotation matrices, body axes as columns.
    """

    __slots__ = ("positions", "rotations")

    def __init__(self, positions: np.ndarray, rotations: np.ndarray) -> None:
        self.positions = positions
        self.rotations = rotations

    def __len__(self) -> int:
        return len(self.positions)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return Poses(self.positions[k], self.rotations[k])
        return Pose(self.positions[k], self.rotations[k])


def pose_arrays(poses: Sequence[Pose]) -> tuple[np.ndarray, np.ndarray]:
    """The (K, 3, 3) rotations and (K, 3) positions (m) of a sequence of poses."""
    if isinstance(poses, Poses):
        return poses.rotations, poses.positions
    return np.array([p.rotation for p in poses]), np.array([p.position for p in poses])


def rot_x(angle: float) -> np.ndarray:
    """Rotation about the world x axis by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
