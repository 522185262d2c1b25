"""OCP unit tests on fixed problems: constraints, warm start, fast path vs plain IPOPT."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ev_climate_mpc.lower_ocp import LOWER_SOLVER, LowerOcp, LowerParams, lower_disturbance
from ev_climate_mpc.ocp.spec import CONVERGED as CONVERGED_STATUS, RTI_STEP, SolverOptions
from ev_climate_mpc.upper_ocp import UpperOcp, UpperParams, upper_disturbance
from ev_climate_plant.layouts import INPUT, SECTION_INPUT, SECTION_STATE
from ev_climate_plant.simulator import PlantSimulator
from ev_climate_plant.physics.models import lumped_state, section_state

LOWER = LowerParams(horizon=10)
UPPER = UpperParams(horizon=8)
#: SQP run to convergence with HPIPM's tight default tolerances (the RTI default is looser).
CONVERGED = SolverOptions(max_iter=50, qp_tol=None)


@pytest.fixture(scope="module")
def door_obs(vehicle, scenario):
    sim = PlantSimulator(vehicle, scenario)
    return dataclasses.replace(sim.observation(), door_open=(False, False, False, True))


def _lower_problem(vehicle, scenario, obs, options=None):
    ocp = LowerOcp(vehicle, scenario, LOWER, options)
    return ocp, section_state(obs.x), obs.u_applied[INPUT.slice("airflow")], lower_disturbance(obs, vehicle, scenario)


def test_lower_solution_honours_constraints(vehicle, scenario, door_obs):
    ocp, x0, u_prev, d = _lower_problem(vehicle, scenario, door_obs, CONVERGED)
    r = ocp.solve(x0, u_prev, d)
    assert r.ok and r.constraint_violation < 1e-6
    u = r.u_plan
    assert np.all(u >= ocp.u_lb - 1e-7) and np.all(u <= ocp.u_ub + 1e-7)
    np.testing.assert_allclose(u.sum(axis=1), scenario.blower_flow_kg_s, atol=1e-7)
    du = np.diff(np.vstack([u_prev, u]), axis=0)
    assert np.all(np.abs(du) <= ocp.du_max + 1e-7)   # the hardware rate limit per period
    assert r.slack.shape == (LOWER.horizon, 4)
    # The slack is the violation of T_s,i >= t_min_c by the plan: none here, so none reported.
    sections = r.x_plan[:, SECTION_STATE.slice("sections")]
    np.testing.assert_allclose(r.slack, np.maximum(0.0, LOWER.t_min_c - sections), atol=1e-9)
    assert r.max_slack == pytest.approx(float(np.max(r.slack)), abs=1e-12)
    # The open door is section 4: the optimiser sends it more than its nominal share.
    door = SECTION_INPUT.index("m_a4")
    assert u[0, door] > u_prev[door]


@pytest.mark.slow  # solves the upper OCP to convergence
def test_upper_solution_honours_constraints(vehicle, scenario, door_obs):
    ocp = UpperOcp(vehicle, scenario, UPPER, CONVERGED)
    x0 = lumped_state(door_obs.x, vehicle)
    r = ocp.solve(x0, door_obs.u_applied[INPUT.slice("coolant")], upper_disturbance(door_obs, vehicle, scenario))
    assert r.ok and r.constraint_violation < 1e-6
    u = r.u_plan
    assert np.all(u >= -1e-7) and np.all(u <= vehicle.branch_flow_max_kg_s + 1e-7)
    assert np.all(u.sum(axis=1) <= vehicle.pump_flow_max_kg_s + 1e-7)
    du = np.diff(np.vstack([door_obs.u_applied[INPUT.slice("coolant")], u]), axis=0)
    assert np.all(np.abs(du) <= UPPER.du_max_frac * vehicle.branch_flow_max_kg_s + 1e-7)


@pytest.mark.slow  # solves the upper OCP cold and warm
def test_warm_start_reduces_iterations(vehicle, scenario, door_obs):
    ocp, x0, u_prev, d = _lower_problem(vehicle, scenario, door_obs,
                                        SolverOptions(plain=True))
    cold = ocp.solve(x0, u_prev, d)
    x1 = cold.x_plan[0]
    warm = ocp.solve(x1, cold.u_plan[0], d)       # shifted previous solution
    ocp.ocp.reset()
    cold1 = ocp.solve(x1, cold.u_plan[0], d)      # same problem from the cold guess
    assert cold.ok and warm.ok and cold1.ok
    assert warm.iterations < cold1.iterations


def test_fast_path_matches_plain_ipopt(vehicle, scenario, door_obs):
    fast, x0, u_prev, d = _lower_problem(vehicle, scenario, door_obs, CONVERGED)
    plain, *_ = _lower_problem(vehicle, scenario, door_obs, SolverOptions(plain=True))
    rf, rp = fast.solve(x0, u_prev, d), plain.solve(x0, u_prev, d)
    assert rf.ok and rp.ok
    np.testing.assert_allclose(rf.u_plan, rp.u_plan, atol=2e-5)
    assert abs(rf.cost - rp.cost) <= 1e-4 * abs(rp.cost)


def test_reported_slack_is_the_soft_bound_violation(vehicle, scenario, door_obs):
    """A minimum above every section forces the soft bound: the slack is exactly its violation.

    Solved with the lower layer's own QP setting (robust, 1e-6) and 50 SQP iterations: HPIPM's
    preset 1e-8 tolerance fails on this ~14 K soft violation for some cabin parameter sets
    (qp_failed after 2-12 iterations for the packaged cabin and for single terms of it),
    the layer's setting solves every one of them. The SQP itself does not converge here: with
    the bound ~14 K away its full Gauss-Newton steps alternate between two plans (steps of
    ~0.3 K to the end), so the plan checked is the iterate accepted at max_iter."""
    params = LOWER.updated({"t_min_c": 30.0})
    ocp = LowerOcp(vehicle, scenario, params, dataclasses.replace(LOWER_SOLVER, max_iter=50))
    r = ocp.solve(section_state(door_obs.x), door_obs.u_applied[INPUT.slice("airflow")],
                  lower_disturbance(door_obs, vehicle, scenario))
    violation = params.t_min_c - r.x_plan[:, SECTION_STATE.slice("sections")]
    assert r.ok and r.max_slack > 1.0
    np.testing.assert_allclose(r.slack, np.maximum(violation, 0.0), atol=1e-5)
    assert r.max_slack == pytest.approx(float(np.max(violation)), abs=1e-5)


def test_fast_path_is_compiled_and_sx_fallback_agrees(vehicle, scenario, door_obs):
    """The default path runs compiled stage functions; without them the result is the same."""
    compiled, x0, u_prev, d = _lower_problem(vehicle, scenario, door_obs, CONVERGED)
    sx, *_ = _lower_problem(vehicle, scenario, door_obs,
                            dataclasses.replace(CONVERGED, codegen=False))
    assert compiled.ocp.backend.startswith("compiled C"), compiled.ocp.backend
    assert sx.ocp.backend == "SX virtual machine"
    rc, rs = compiled.solve(x0, u_prev, d), sx.solve(x0, u_prev, d)
    assert rc.ok and rs.ok
    np.testing.assert_allclose(rc.u_plan, rs.u_plan, atol=1e-9)


def test_compile_failure_falls_back_to_sx(monkeypatch, tmp_path):
    """A broken compiler keeps the functions (SX path) and says why."""
    import casadi as ca
    from ev_climate_mpc.ocp import codegen

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("CC", "/nonexistent/cc")
    x = ca.SX.sym("x")
    f = ca.Function("f_test", [x], [x ** 2])
    (g,), backend = codegen.compile_functions([f], "ev_mpc_test")
    assert g is f and backend.startswith("SX virtual machine (compile failed")


def test_real_time_iteration_warm_start_stays_feasible(vehicle, scenario, door_obs):
    """Default RTI settings along a predicted path: every iterate accepted, bounds honoured."""
    ocp, x, u, d = _lower_problem(vehicle, scenario, door_obs)
    for _ in range(5):
        r = ocp.solve(x, u, d)
        assert r.ok and r.iterations <= SolverOptions().max_iter
        assert np.all(r.u_plan >= ocp.u_lb - 1e-7) and np.all(r.u_plan <= ocp.u_ub + 1e-7)
        np.testing.assert_allclose(r.u_plan.sum(axis=1), scenario.blower_flow_kg_s, atol=1e-7)
        x, u = r.x_plan[0], r.u_plan[0]


@pytest.mark.slow  # builds and solves both upper formulations
def test_plain_upper_formulation_matches_fast_path(vehicle, scenario, door_obs):
    """The natural NLP (states, inputs, slacks per stage; IPOPT) and the staged fast path
    converged by SQP describe the same problem: same plan and cost."""
    x0 = lumped_state(door_obs.x, vehicle)
    u0, d = door_obs.u_applied[INPUT.slice("coolant")], upper_disturbance(door_obs, vehicle, scenario)
    # The formulation is the same for every rho; with the default valve penalty (rho = 100)
    # the cost is so flat in m_b that IPOPT stops 0.1 % above the SQP's cost on another
    # plan (measured), so the point-wise comparison uses a well-curved rho.
    upper = UPPER.updated({"rho": 1e-2})
    fast = UpperOcp(vehicle, scenario, upper, CONVERGED).solve(x0, u0, d)
    plain = UpperOcp(vehicle, scenario, upper, SolverOptions(plain=True)).solve(x0, u0, d)
    assert fast.ok and plain.ok and plain.constraint_violation < 1e-6
    np.testing.assert_allclose(fast.u_plan, plain.u_plan, atol=1e-4)
    np.testing.assert_allclose(fast.x_plan, plain.x_plan, atol=1e-3)
    assert abs(fast.cost - plain.cost) <= 1e-4 * abs(plain.cost)


def test_default_is_one_real_time_iteration(vehicle, scenario, door_obs):
    """Default: one QP per solve, accepted (a step already below tol_step reports converged);
    along a predicted path it tracks the converged plan."""
    rti, x, u, d = _lower_problem(vehicle, scenario, door_obs)
    ref, *_ = _lower_problem(vehicle, scenario, door_obs, CONVERGED)
    for _ in range(5):
        r, c = rti.solve(x, u, d), ref.solve(x, u, d)
        assert r.ok and r.iterations == 1 and r.status in (RTI_STEP, CONVERGED_STATUS)
        x, u = c.x_plan[0], c.u_plan[0]
    np.testing.assert_allclose(r.u_plan[0], c.u_plan[0], atol=1e-4)
