"""Closed-loop behaviour of the three controllers on a short door-event scenario."""
from __future__ import annotations

import numpy as np
import pytest

from mpc_scenarios import DOOR_OPEN_S, FAST, short_scenario
from ev_climate_mpc.closed_loop import run_closed_loop
from ev_climate_mpc.registry import CONTROLLER_LAYERS
from ev_climate_mpc.lower_ocp import LowerParams
from ev_climate_mpc.rule_based import RuleParams
from ev_climate_mpc.upper_ocp import UpperParams
from ev_climate_plant.layouts import INPUT, STATE

TOL = 1e-9
COOLANT, AIRFLOW = INPUT.slice("coolant"), INPUT.slice("airflow")


def _rate_limits(vehicle, scenario, name):
    """Largest allowed change of u between two plant steps [kg/s]."""
    if name == "rule_based":
        r = RuleParams()
        return np.array([r.coolant_slew_kg_s2] * 2 + [r.air_slew_kg_s2] * 4) * scenario.step_s
    up, lo = UpperParams(), LowerParams()
    du_c = up.du_max_frac * vehicle.branch_flow_max_kg_s
    return np.array([du_c] * 2 + [lo.du_max_share * scenario.blower_flow_kg_s] * 4)


@pytest.mark.parametrize("name", list(CONTROLLER_LAYERS))
def test_inputs_within_bounds_and_rate_limits(runs, vehicle, scenario, name):
    r = runs[name]
    u = r["u"]
    assert np.all(np.isfinite(u))
    assert np.all(u[:, COOLANT] >= -TOL) and np.all(u[:, COOLANT] <= vehicle.branch_flow_max_kg_s + TOL)
    assert np.all(u[:, COOLANT].sum(axis=1) <= vehicle.pump_flow_max_kg_s + TOL)
    assert np.all(u[:, AIRFLOW] >= -TOL) and np.all(u[:, AIRFLOW] <= vehicle.section_air_flow_max_kg_s + TOL)
    np.testing.assert_allclose(u[:, AIRFLOW].sum(axis=1), scenario.blower_flow_kg_s, atol=1e-9)
    du = np.abs(np.diff(np.vstack([r["u"][:1], u]), axis=0))
    assert np.all(du <= _rate_limits(vehicle, scenario, name) + 1e-9)
    if name != "rule_based":
        # Warm start: T_cab and T_bat stay inside their soft bounds, so the reported slack
        # is solver round-off (~1e-7 K), far below a real violation.
        assert np.all(np.isfinite(r["upper_max_slack"])) and np.max(r["upper_max_slack"]) < 1e-5
        assert r["upper_fallback_count"][-1] == 0
        assert r["upper_solve_count"][-1] > 0


def test_lower_layer_reports_slack_and_returns_to_nominal(runs, scenario):
    r = runs["hierarchical"]
    assert r["lower_active"][r["t"] >= DOOR_OPEN_S][0]
    assert np.all(np.isfinite(r["lower_max_slack"]))
    assert r["lower_fallback_count"][-1] == 0
    share = r["u"][:, AIRFLOW] / scenario.blower_flow_kg_s
    active = r["lower_active"]
    lo, hi = LowerParams().share_min, LowerParams().share_max
    assert np.all(share[active] >= lo - 1e-9) and np.all(share[active] <= hi + 1e-9)
    # Hand-back after recovery: nominal split again by the end of the run.
    assert not active[-1]
    np.testing.assert_allclose(share[-1], scenario.nominal_split, atol=1e-12)


def test_lower_layer_never_solves_without_door_events(vehicle):
    s = short_scenario(duration_s=80.0, door=False)
    r = run_closed_loop("hierarchical", vehicle, s, **FAST)
    assert r["lower_solve_count"][-1] == 0
    assert not r["lower_active"].any()
    nominal = s.blower_flow_kg_s * np.asarray(s.nominal_split)
    np.testing.assert_array_equal(r["u"][:, AIRFLOW], np.tile(nominal, (len(r["t"]), 1)))


def test_hierarchical_equals_single_layer_until_the_door_opens(runs):
    h, s = runs["hierarchical"], runs["single_layer"]
    before = h["t"] < DOOR_OPEN_S
    np.testing.assert_array_equal(h["u"][before], s["u"][before])
    np.testing.assert_array_equal(h["x"][:before.sum() + 1], s["x"][:before.sum() + 1])
    after = ~before
    assert np.max(np.abs(h["u"][after, AIRFLOW] - s["u"][after, AIRFLOW])) > 1e-4
    assert np.max(np.abs(h["x"][-1] - s["x"][-1])) > 1e-3


def test_hierarchical_limits_the_section_gap(runs):
    """Sanity of the lower layer's purpose: a smaller max section gap than single layer."""
    def gap(r):
        ts = r["x"][1:, STATE.slice("sections")][r["t"] >= DOOR_OPEN_S]
        return np.max(ts.max(axis=1) - ts.min(axis=1))
    assert gap(runs["hierarchical"]) < gap(runs["single_layer"])
