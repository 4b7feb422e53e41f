"""The scripted controller: a fixed sequence of (brakes, motor targets, duration) steps.

It lets a person drive the world and inspect it before the MPPI controller exists, and it
gives the tests a controller whose actions are known in advance.
"""

from __future__ import annotations

import numpy as np

from proxexp.config import ContactMode, ScriptedConfig
from proxexp.hand import N_JOINTS
from proxexp.world import Action


def mode_action(mode: ContactMode) -> Action:
    """The action that holds ``mode``'s brakes and motor targets."""
    return Action(
        motor_targets=np.asarray(mode.motor_targets_rad, dtype=float),
        brakes=np.asarray(mode.brakes, dtype=bool),
    )


class ScriptedController:
    """Plays ``cfg.steps`` in order from the hand-over, then holds the last step.

    Args:
        cfg: the scripted controller's config; an empty ``steps`` list holds all brakes and
            keeps the motors where they were at hand-over.
    """

    def __init__(self, cfg: ScriptedConfig):
        self.rate_hz = cfg.rate_hz
        self._steps = [mode_action(step) for step in cfg.steps]
        self._ends = np.cumsum([step.duration_s for step in cfg.steps])
        self._hold: Action | None = None

    def reset(self, handover: Action) -> None:
        """Start the script; ``handover`` is the approach's last action."""
        self._hold = Action(
            np.asarray(handover.motor_targets, float), np.ones(N_JOINTS, dtype=bool)
        )

    def command(self, t_since_handover: float) -> Action:
        """The action for a time since the hand-over [s]."""
        if not self._steps:
            if self._hold is None:
                raise RuntimeError("reset() the controller before asking for a command")
            return self._hold
        index = int(np.searchsorted(self._ends, t_since_handover, side="right"))
        return self._steps[min(index, len(self._steps) - 1)]
