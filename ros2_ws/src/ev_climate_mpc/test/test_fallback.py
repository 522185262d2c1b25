"""Forced solver failures: shifted plan, then safe rule, then recovery; bad observations."""
from __future__ import annotations

import dataclasses

import numpy as np

from ev_climate_mpc.controllers import UpperLayer
from ev_climate_mpc.solver import SolverOptions
from ev_climate_mpc.upper_ocp import UpperOcp, UpperParams
from ev_climate_plant.simulator import PlantSimulator

PARAMS = UpperParams(horizon=4)
FAIL = SolverOptions(max_iter=1, accept_max_iter=False)  # one SQP iteration counts as failure


def _obs_at(sim: PlantSimulator, t_s: float):
    return dataclasses.replace(sim.observation(), t_s=t_s)


def test_forced_failure_falls_back_then_recovers(vehicle, scenario):
    sim = PlantSimulator(vehicle, scenario)
    layer = UpperLayer(vehicle, scenario, PARAMS)
    good = layer.core._solve
    failing = UpperOcp(vehicle, scenario, PARAMS, FAIL).solve_obs
    period = PARAMS.period_s
    u, st = layer.step(_obs_at(sim, 0.0))
    assert st["fallback"] == "none" and st["solve_count"] == 1
    plan = layer.core.plan.copy()

    layer.core._solve = failing
    seen = []
    for k in range(1, PARAMS.horizon + 2):
        u, st = layer.step(_obs_at(sim, k * period))
        seen.append(st["fallback"])
        assert np.all(np.isfinite(u)) and st["solver_status"] != "Solve_Succeeded"
        if k < PARAMS.horizon:
            np.testing.assert_allclose(layer.core.plan[layer.core.plan_idx], plan[k])
    assert seen == ["shifted_plan"] * (PARAMS.horizon - 1) + ["safe_rule"] * 2
    assert st["fallback_count"] == PARAMS.horizon + 1

    layer.core._solve = good
    u, st = layer.step(_obs_at(sim, (PARAMS.horizon + 2) * period))
    assert st["fallback"] == "none" and st["fallback_count"] == PARAMS.horizon + 1


def test_infeasible_hard_bounds_fail_without_exception(vehicle, scenario):
    """Hard state bounds that the plant cannot meet: every solve fails, safe rule is used."""
    params = dataclasses.replace(PARAMS, cabin_min_c=60.0)
    layer = UpperLayer(vehicle, scenario, params, SolverOptions(hard_state_bounds=True))
    sim = PlantSimulator(vehicle, scenario)
    for k in range(3):
        u, st = layer.step(_obs_at(sim, k * params.period_s))
        assert np.all(np.isfinite(u)) and st["fallback"] == "safe_rule"
        assert np.all(u >= 0) and np.all(u <= vehicle.branch_flow_max_kg_s)


def test_non_finite_observation_is_rejected(vehicle, scenario):
    sim = PlantSimulator(vehicle, scenario)
    layer = UpperLayer(vehicle, scenario, PARAMS)
    u0, _ = layer.step(_obs_at(sim, 0.0))
    x = sim.observation().x.copy()
    x[5] = np.nan
    bad = dataclasses.replace(sim.observation(), t_s=PARAMS.period_s, x=x)
    u1, st = layer.step(bad)
    np.testing.assert_array_equal(u0, u1)
    assert st["rejected_inputs"] == 1 and st["solve_count"] == 1
