"""Model error in the pure closed loop: the plant runs the scenario's ``plant`` overrides, the
controllers predict with the nominal vehicle."""
from __future__ import annotations

import numpy as np
import pytest

from ev_climate_mpc.closed_loop import run_closed_loop
from ev_climate_plant.scenario import Scenario
from ev_climate_plant.simulator import PlantSimulator
from ev_climate_plant.vehicle_params import plant_vehicle
from ev_climate_testing.scenarios import FAST, short_scenario

#: Overrides that change the upper predictor's very first prediction (interior coupling) and the door.
OVERRIDES = {"door_flow_factor": 0.25, "interior_ua_w_k": 200.0}


def _with_plant(scenario: Scenario, overrides: dict) -> Scenario:
    return Scenario.model_validate({**scenario.model_dump(), "plant": overrides})


@pytest.mark.slow  # a closed loop
def test_plant_runs_the_overrides_while_the_predictors_keep_the_nominal_vehicle(vehicle):
    nominal_scenario = short_scenario(duration_s=100.0)
    first = dict(until_s=2.0, **FAST)  # the first two steps say it
    model_error = run_closed_loop("hierarchical", vehicle, _with_plant(nominal_scenario, OVERRIDES), **first)
    nominal = run_closed_loop("hierarchical", vehicle, nominal_scenario, **first)
    # The controllers know the overridden vehicle: a different first command (so the first command
    # does depend on the predictor's vehicle, and the equality below means something).
    known = run_closed_loop("hierarchical", plant_vehicle(vehicle, OVERRIDES), nominal_scenario, **first)
    assert not np.allclose(known["u"][0], nominal["u"][0], rtol=0, atol=1e-9)
    # Same first observation, same (nominal) predictors: the same first command under model error.
    np.testing.assert_array_equal(model_error["u"][0], nominal["u"][0])
    # ... applied to the overridden plant: its first step is that of a simulator of the overridden vehicle.
    sim = PlantSimulator(plant_vehicle(vehicle, OVERRIDES), nominal_scenario)
    sim.step(model_error["u"][0])
    np.testing.assert_array_equal(model_error["x"][1], sim.x)
    assert not np.array_equal(model_error["x"][1], nominal["x"][1])
