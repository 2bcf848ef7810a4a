"""Agents for Pour-v1: the paper's P-controller baseline and our variants of it."""

from agents.p_controller import LeadController, PController, RateController

__all__ = ["LeadController", "PController", "RateController"]
