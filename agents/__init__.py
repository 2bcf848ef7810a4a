"""Agents for Pour-v0: the paper's P-controller baseline."""

from agents.p_controller import PController

__all__ = ["PController"]
