"""Worlds: where actions go and measurements come from (sim now, the real hand next)."""

from proxexp.world.base import Action, Observation, World

__all__ = ["Action", "Observation", "World"]
