"""The rule-based baseline regulates: eq. (6)'s priority with a cabin thermostat and the
boarding boost, inside the hardware airflow limits shared by every controller."""
from __future__ import annotations

import numpy as np
import pytest

from ev_climate_mpc.closed_loop import run_closed_loop
from ev_climate_mpc.lower_layer import Activation
from ev_climate_mpc.rule_based import CabinThermostat, RuleParams
from ev_climate_plant.layouts import INPUT, LUMPED_STATE, STATE
from ev_climate_plant.limits import nominal_airflow, section_airflow_limits
from ev_climate_plant.loading import load_scenario
from ev_climate_plant.physics.models import lumped_state
from ev_climate_plant.scenario import Scenario

#: The comfort band the thermostat must hold: the lower layer's recovery band (same for all).
BAND_K = Activation().band_k
M_B, M_C = INPUT.index("m_b"), INPUT.index("m_c")


def _warm_cabin(battery_c: float, duration_s: float = 1500.0) -> Scenario:
    """Cabin 3 K above the 23 degC set point, warm coolant, no door, driver only."""
    data = load_scenario().model_dump()
    data.update(duration_s=duration_s, door_events=[], drive_cycle={"name": "udds", "repetitions": 1},
                initial=dict(section_c=[26.0] * 4, interior_c=[26.0] * 4, body_c=15.0, heated_air_c=45.0,
                             coolant_c=[55.0, 45.0, 40.0, 45.0], battery_c=battery_c, soc=0.8))
    return Scenario.model_validate(data)


def _mean_cabin(run, vehicle) -> np.ndarray:
    return np.array([lumped_state(x, vehicle)[LUMPED_STATE.index("t_cab")] for x in run["x"]])


@pytest.mark.parametrize("battery_c, battery_first", [(18.0, False), (0.0, True)])
@pytest.mark.slow  # closed loops
def test_the_rule_settles_the_cabin_within_the_thermostat_band(vehicle, battery_c, battery_first):
    """Warm cabin: the thermostat brings T_cab into +-band and keeps it there, in both
    branches of eq. (6) - also when battery priority never ends (cold pack all run)."""
    s = _warm_cabin(battery_c)
    r = run_closed_loop("rule_based", vehicle, s)
    t_cab = _mean_cabin(r, vehicle)[1:]
    settled = r["t"] >= s.duration - 600.0
    assert np.all(np.abs(t_cab[settled] - s.setpoints.cabin_c) <= BAND_K), t_cab[settled].min()
    u, t_bat = r["u"], r["x"][1:, STATE.index("t_bat")]
    if battery_first:
        assert np.all(t_bat < RuleParams().t_bound_min_c)
        assert np.all(u[:, M_B] > u[:, M_C])   # eq. (6) kept: this cabin's demand fits the pump
    else:
        assert np.all(u[10:, M_B] <= u[10:, M_C] + 1e-12)
    # The thermostat throttles the cabin branch below the old rule's fixed cabin-first flow.
    assert np.max(u[:, M_C]) < RuleParams().high_flow_kg_s


def test_the_thermostat_does_not_wind_up_while_saturated():
    """Conditional integration: after an hour saturated cold, the demand leaves saturation
    as soon as the proportional part alone is below the ceiling."""
    pr = RuleParams()
    th = CabinThermostat(pr, 23.0, 0.4)
    for _ in range(3600):
        m = th.target(0.0, battery_first=True, dt_s=1.0)
    hi = th.ceiling
    assert m[1] == pytest.approx(hi) and th.integral == pytest.approx(0.0)
    # Cold cabin, battery first: the cabin is served, the battery gets what the pump has left.
    assert m[0] == pytest.approx(0.4 - hi)
    near = th.target(23.0 - 0.5 * hi / pr.thermostat_gain_kg_s_k, battery_first=True, dt_s=1.0)
    assert 0.0 < near[1] < 0.5 * hi + 1e-9
    assert near[0] == pytest.approx(pr.high_flow_kg_s) and near[0] > near[1]   # eq. (6) again
    warm = th.target(24.0, battery_first=False, dt_s=1.0)
    assert warm[0] <= warm[1]                                                   # m_b <= m_c


def test_the_boarding_boost_stays_inside_the_shared_limits(vehicle):
    """A passenger boarding in section 4 gets extra air, within the hardware limits, and the
    split returns to nominal after the hold."""
    data = load_scenario().model_dump()
    data.update(duration_s=500.0, drive_cycle={"name": "udds", "repetitions": 1},
                door_events=[dict(time_s=30.0, duration_s=20.0, section=4, passengers_boarding=1)])
    s = Scenario.model_validate(data)
    r = run_closed_loop("rule_based", vehicle, s, rule={"boost_hold_s": 200.0})
    air = r["u"][:, INPUT.slice("airflow")]
    lb, ub = section_airflow_limits(vehicle, s)
    nominal = nominal_airflow(vehicle, s)
    assert np.all(air >= lb - 1e-12) and np.all(air <= ub + 1e-12)
    boosted = (r["t"] > 100.0) & (r["t"] < 240.0)
    assert np.all(air[boosted, 3] > nominal[3] + 0.5 * RuleParams().boost_share * s.blower_flow_kg_s)
    np.testing.assert_allclose(air[-1], nominal, atol=1e-12)
