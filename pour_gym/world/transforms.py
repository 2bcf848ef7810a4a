"""Rigid poses in the world (table) frame: x toward the bottle's far side, z up, origin at the
centre of the cup's outer bottom on the table top."""

from __future__ import annotations

import math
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


def rot_x(angle: float) -> np.ndarray:
    """Rotation about the world x axis by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
