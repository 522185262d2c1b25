"""Actuator limits shared by the plant, both MPCs and the rule baseline."""
from __future__ import annotations

import numpy as np

from ev_climate_plant.layouts import INPUT
from ev_climate_plant.limits import clamp_input, nominal_airflow, project_inputs, rate_limited
from ev_climate_plant.loading import load_scenario, load_vehicle_params


def test_project_inputs_keeps_sum_and_bounds():
    lb, ub = np.full(4, 0.01), np.full(4, 0.055)
    u = project_inputs(np.array([0.0, 0.2, 0.03, 0.02]), lb, ub, 0.1)
    assert np.all(u >= lb) and np.all(u <= ub)
    assert abs(u.sum() - 0.1) < 1e-12


def test_rate_limit_moves_at_most_the_step_and_keeps_the_sum():
    prev = np.array([0.03, 0.03, 0.02, 0.02])
    u = rate_limited(np.array([0.0, 0.0, 0.05, 0.05]), prev, np.full(4, 0.005),
                     np.zeros(4), np.full(4, 0.06), 0.1)
    assert np.all(np.abs(u - prev) <= 0.005 + 1e-12) and abs(u.sum() - 0.1) < 1e-12
    np.testing.assert_allclose(u, [0.025, 0.025, 0.025, 0.025], atol=1e-12)


def test_rate_limit_falls_back_to_the_bounds_when_previous_is_off_bounds():
    u = rate_limited(np.array([0.2, 0.2]), np.array([1.0, 1.0]), np.full(2, 0.01),
                     np.zeros(2), np.full(2, 0.3))
    np.testing.assert_allclose(u, [0.2, 0.2])


def test_plant_clamp_scales_coolant_to_the_pump_and_air_to_the_blower():
    vehicle, scenario = load_vehicle_params(), load_scenario()
    big = 10.0 * np.ones(6)
    c = clamp_input(big, vehicle, scenario)
    assert abs(c[INPUT.slice("coolant")].sum() - vehicle.pump_flow_max_kg_s) < 1e-12
    assert abs(c[INPUT.slice("airflow")].sum() - scenario.blower_flow_kg_s) < 1e-12
    np.testing.assert_allclose(nominal_airflow(scenario).sum(), scenario.blower_flow_kg_s)
