"""pour_gym: a Gymnasium environment for learning robot pouring from RGB-D perception."""

from pour_gym.containers import BOTTLES, CUPS, get_bottle, get_cup
from pour_gym.geometry import Container
from pour_gym.liquids import LIQUIDS, Liquid, get_liquid

__version__ = "0.1.0"

__all__ = [
    "BOTTLES",
    "CUPS",
    "LIQUIDS",
    "Container",
    "Liquid",
    "get_bottle",
    "get_cup",
    "get_liquid",
]
