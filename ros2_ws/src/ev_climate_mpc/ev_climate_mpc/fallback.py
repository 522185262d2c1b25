"""The one fallback chain of the MPC layers (no ROS imports).

When a solve fails, returns non-finite inputs or does not finish within the node's budget,
the period is served by the next entry of the last accepted (shifted) plan; once no entry is
left, by the layer's safe rule (eq. 6 coolant rule for the upper layer, the nominal air split
for the lower one). The node's solve-budget worker serves late periods from a ``snapshot``
of the same chain, so both paths pick the same entries with the same rule parameters.
"""
from __future__ import annotations

import copy
from typing import Optional, Protocol

import numpy as np

from ev_climate_plant.observation import Observation

SHIFTED_PLAN = "shifted_plan"
SAFE_RULE = "safe_rule"


class SafeRule(Protocol):
    """A target that needs no solver: ``target_for(obs)`` [command units, kg/s]."""

    def target_for(self, obs: Observation) -> np.ndarray: ...


class ConstantTarget:
    """A fixed safe target (the nominal air split) [kg/s]."""

    def __init__(self, target: np.ndarray) -> None:
        self.target = np.asarray(target, float)

    def target_for(self, obs: Observation) -> np.ndarray:
        """The fixed target, whatever the observation."""
        return self.target


class FallbackChain:
    """Held plan (rows = periods) with its current entry, and the safe rule behind it."""

    def __init__(self, safe: SafeRule) -> None:
        self.safe = safe
        self.plan: Optional[np.ndarray] = None
        self.plan_idx = 0

    def hold(self, plan: np.ndarray) -> None:
        """Keep an accepted plan; its entry 0 serves the current period."""
        self.plan, self.plan_idx = plan, 0

    def drop(self) -> None:
        """Forget the plan (e.g. a new door event starts from scratch)."""
        self.plan = None

    def next_target(self, obs: Observation) -> tuple[np.ndarray, str]:
        """Target of a period no solve served, and which fallback gave it."""
        if self.plan is not None and self.plan_idx + 1 < len(self.plan):
            self.plan_idx += 1
            return self.plan[self.plan_idx], SHIFTED_PLAN
        self.plan = None
        return self.safe.target_for(obs), SAFE_RULE

    def snapshot(self) -> "FallbackChain":
        """An independent copy (plan position and the safe rule's state, e.g. its hysteresis)."""
        twin = FallbackChain(copy.copy(self.safe))
        twin.plan, twin.plan_idx = self.plan, self.plan_idx
        return twin
