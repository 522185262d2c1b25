"""What a controller sees of the plant at one step: the contract between plant and controllers.

The plant node builds it from its published messages, the pure closed-loop harness builds it
straight from the simulator; controllers take nothing else, so both paths behave the same.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .layouts import STATE


@dataclass(frozen=True)
class Observation:
    """Plant measurements at simulated time ``t_s``.

    Attributes:
        t_s: simulated time [s].
        x: full plant state in ``layouts.STATE`` order (temperatures [degC], SOC [-]).
        ambient_c: outside air temperature [degC].
        speed_m_s: vehicle speed [m/s].
        traction_power_w: traction electric power at the battery [W], negative = regeneration.
        door_open: per section 1..4, whether its door is open now.
        occupants: persons seated per section 1..4.
        u_applied: last input applied by the plant, ``layouts.INPUT`` order [kg/s].
    """

    t_s: float
    x: np.ndarray
    ambient_c: float
    speed_m_s: float
    traction_power_w: float
    door_open: tuple[bool, bool, bool, bool]
    occupants: tuple[int, int, int, int]
    u_applied: np.ndarray

    def state(self, name: str) -> float:
        """One state by name from ``layouts.STATE``."""
        return float(self.x[STATE.index(name)])
