"""Worlds: where actions go and measurements come from (the PyBullet sim or the real hand)."""

from proxexp.world.base import Action, Observation, World, WorldFault

__all__ = ["Action", "Observation", "World", "WorldFault"]
