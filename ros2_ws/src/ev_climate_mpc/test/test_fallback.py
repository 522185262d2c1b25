"""Forced solver failures: shifted plan, then safe rule, then recovery; bad observations."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ev_climate_mpc.fallback import SAFE_RULE, SHIFTED_PLAN
from ev_climate_mpc.ocp.spec import QP_FAILED, SolveResult, SolverOptions
from ev_climate_mpc.plan_layer import PlanLayer
from ev_climate_mpc.rule_based import RuleParams
from ev_climate_mpc.upper_layer import UpperLayer
from ev_climate_mpc.upper_ocp import UpperParams
from ev_climate_plant.layouts import STATE
from ev_climate_plant.simulator import PlantSimulator

PARAMS = UpperParams(horizon=4)


def _obs_at(sim: PlantSimulator, t_s: float):
    return dataclasses.replace(sim.observation(), t_s=t_s)


def _failing(solve):
    """``solve`` with every result marked failed (the solver still runs)."""
    return lambda obs, u_prev: dataclasses.replace(solve(obs, u_prev), ok=False, status="forced_failure")


def test_forced_failure_falls_back_then_recovers(vehicle, scenario):
    sim = PlantSimulator(vehicle, scenario)
    layer = UpperLayer(vehicle, scenario, PARAMS)
    good = layer.core.solve
    period = PARAMS.period_s
    u, st = layer.step(_obs_at(sim, 0.0))
    assert st.fallback == "none" and st.solve_count == 1
    plan = layer.core.chain.plan.copy()

    layer.core.solve = _failing(good)
    seen = []
    for k in range(1, PARAMS.horizon + 2):
        u, st = layer.step(_obs_at(sim, k * period))
        seen.append(st.fallback)
        assert np.all(np.isfinite(u)) and st.solver_status == "forced_failure"
        if k < PARAMS.horizon:
            np.testing.assert_allclose(layer.core.chain.plan[layer.core.chain.plan_idx], plan[k])
    assert seen == [SHIFTED_PLAN] * (PARAMS.horizon - 1) + [SAFE_RULE] * 2
    assert st.fallback_count == PARAMS.horizon + 1

    layer.core.solve = good
    u, st = layer.step(_obs_at(sim, (PARAMS.horizon + 2) * period))
    assert st.fallback == "none" and st.fallback_count == PARAMS.horizon + 1


def test_safe_rule_uses_the_tuned_rule_parameters(vehicle, scenario):
    """The upper layer's safe rule is eq. 6 with the tuning's ``rule`` flows, not the defaults."""
    rule = RuleParams(high_flow_kg_s=0.2, low_flow_kg_s=0.05)
    layer = UpperLayer(vehicle, scenario, PARAMS, rule=rule)
    obs = PlantSimulator(vehicle, scenario).observation()
    battery_first = obs.state("t_bat") < rule.t_bound_min_c
    expected = [0.2, 0.05] if battery_first else [0.05, 0.2]
    np.testing.assert_array_equal(layer.core.chain.next_target(obs)[0], expected)
    np.testing.assert_array_equal(layer.core.chain.snapshot().next_target(obs)[0], expected)


@pytest.mark.slow  # solves an infeasible OCP to its iteration limit
def test_infeasible_hard_bounds_fail_without_exception(vehicle, scenario):
    """Hard state bounds that the plant cannot meet: every solve fails, safe rule is used."""
    params = PARAMS.updated({"cabin_min_c": 60.0, "cabin_max_c": 60.0})
    layer = UpperLayer(vehicle, scenario, params, SolverOptions(hard_state_bounds=True))
    sim = PlantSimulator(vehicle, scenario)
    for k in range(3):
        u, st = layer.step(_obs_at(sim, k * params.period_s))
        assert np.all(np.isfinite(u)) and st.fallback == SAFE_RULE
        assert st.solver_status == QP_FAILED and st.max_slack == 0.0  # HPIPM detects it
        assert np.all(u >= 0) and np.all(u <= vehicle.branch_flow_max_kg_s)


def test_non_finite_observation_is_rejected(vehicle, scenario):
    sim = PlantSimulator(vehicle, scenario)
    layer = UpperLayer(vehicle, scenario, PARAMS)
    u0, _ = layer.step(_obs_at(sim, 0.0))
    x = sim.observation().x.copy()
    x[STATE.index("t_s1")] = np.nan
    bad = dataclasses.replace(sim.observation(), t_s=PARAMS.period_s, x=x)
    u1, st = layer.step(bad)
    np.testing.assert_array_equal(u0, u1)
    assert st.rejected_inputs == 1 and st.solve_count == 1


def test_status_publishes_the_solve_it_reports(vehicle, scenario):
    """The record carries the solve's slack and violation, not a fixed stand-in value."""
    res = SolveResult(ok=True, status="rti_step", iterations=1, solve_time_s=0.002, cost=3.5,
                      constraint_violation=0.04, u_plan=np.zeros((2, 1)), x_plan=np.zeros((2, 1)),
                      slack=np.array([[0.0], [0.3]]))
    layer = PlanLayer("hierarchical", "upper", lambda obs, u: res, None, 10.0,
                      np.zeros(1), np.ones(1), np.ones(1), None)
    layer.update(PlantSimulator(vehicle, scenario).observation(), np.zeros(1))
    st = layer.status(True)
    assert (st.solver_status, st.max_slack, st.constraint_violation, st.cost) == ("rti_step", 0.3, 0.04, 3.5)


@pytest.mark.slow  # solves both layers' OCPs
def test_warm_up_solve_leaves_nothing_behind(vehicle, scenario):
    """The throwaway solve at construction keeps no counter, plan or warm start: the layers'
    first real solves equal those of OCPs built without it, to the bit."""
    from ev_climate_mpc.lower_layer import LowerLayer
    from ev_climate_mpc.lower_ocp import LowerOcp
    from ev_climate_mpc.upper_ocp import UpperOcp

    obs = dataclasses.replace(PlantSimulator(vehicle, scenario).observation(), door_open=(False, False, False, True))
    for layer, bare in ((UpperLayer(vehicle, scenario), UpperOcp(vehicle, scenario)),
                        (LowerLayer(vehicle, scenario), LowerOcp(vehicle, scenario))):
        assert layer.core.solve_count == 0 and layer.core.last is None and layer.ocp.ocp._guess is None
        u = layer.applied(obs)
        for _ in range(3):  # the warm starts that follow are the same too
            a, b = layer.ocp.solve_obs(obs, u), bare.solve_obs(obs, u)
            assert a.ok and np.array_equal(a.u_plan, b.u_plan) and np.array_equal(a.x_plan, b.x_plan)
