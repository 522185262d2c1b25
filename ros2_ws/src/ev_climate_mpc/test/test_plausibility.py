"""Which state messages the controller refuses before they reach a solver."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ev_climate_msgs.msg import BatteryState
from ev_climate_mpc.plausibility import finite_observation, implausible
from ev_climate_plant.simulator import PlantSimulator


@pytest.mark.parametrize("field, value, problem", [
    ("soc", 1.7, "outside 0..1"),
    ("temperature_c", 500.0, "outside -60..120"),
    ("temperature_c", math.nan, "not finite"),
])
def test_nonsense_is_refused_with_the_reason(field: str, value: float, problem: str) -> None:
    msg = BatteryState(soc=0.5, temperature_c=20.0)
    assert implausible(msg) is None
    setattr(msg, field, value)
    reason = implausible(msg)
    assert reason is not None and reason.startswith(field) and problem in reason


def test_a_non_finite_observation_is_not_finite(vehicle, scenario) -> None:
    obs = PlantSimulator(vehicle, scenario).observation()
    assert finite_observation(obs)
    assert not finite_observation(dataclasses.replace(obs, speed_m_s=np.inf))
