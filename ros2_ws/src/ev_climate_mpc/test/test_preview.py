"""The preview controller ``hierarchical_preview``: identical to ``hierarchical`` without a
forecast, guarded with a right and a wrong one (short pure closed loops around one door)."""
from __future__ import annotations

import numpy as np
import pytest

from ev_climate_mpc.closed_loop import run_closed_loop
from ev_climate_mpc.preview import hardware_lead_s
from ev_climate_plant.door_schedule import announced_schedule
from ev_climate_plant.layouts import INPUT, STATE
from ev_climate_plant.limits import nominal_airflow
from ev_climate_plant.loading import load_scenario, load_vehicle_params
from ev_climate_plant.scenario import Scenario
from ev_climate_plant.validation import ConfigError, validate_model

DOOR_S, OPEN_S, RUN_S = 320.0, 20.0, 480.0
FAST = {"upper": {"horizon": 12}}
#: Reported margin of a wrong forecast against hierarchical [K] (docs/controllers.md "The preview controller").
WRONG_FORECAST_MARGIN_K = 0.3
_SECTIONS, _AIR = STATE.slice("sections"), INPUT.slice("airflow")


def scenario(**forecast) -> Scenario:
    """Warm cabin near the set point, door 4 open at 320 s for 20 s, a passenger boarding."""
    data = load_scenario().model_dump()
    data["drive_cycle"]["repetitions"] = 1
    data.update(duration_s=RUN_S, door_forecast=forecast,
                door_events=[dict(time_s=DOOR_S, duration_s=OPEN_S, section=4, passengers_boarding=1)],
                initial=dict(section_c=[23.0] * 4, interior_c=[22.5] * 4, body_c=12.0, heated_air_c=40.0,
                             coolant_c=[50.0, 45.0, 40.0, 45.0], battery_c=14.0, soc=0.8))
    return Scenario.model_validate(data)


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle_params()


def _hvac_energy_j(sim) -> float:
    """The HVAC's electric energy since the start [J] (recorded at t = 0 and after every step)."""
    return float(sim.energy["hvac_electric"])


def _run(name, vehicle, sc):
    return run_closed_loop(name, vehicle, sc, record_plant=_hvac_energy_j, **FAST)


def _door_min_and_gap(r) -> tuple[float, float]:
    """Lowest door-section temperature after the opening [degC], largest gap after it [K]."""
    t, temps = r["t"], r["x"][:-1, _SECTIONS]
    after = t >= DOOR_S
    return float(temps[after, 3].min()), float(np.ptp(temps[after], axis=1).max())


def _hvac_j(r) -> float:
    return r["plant_records"][-1]


@pytest.fixture(scope="module")
def hierarchical(vehicle):
    return _run("hierarchical", vehicle, scenario())


@pytest.mark.slow  # two closed loops
def test_without_a_forecast_it_is_hierarchical(vehicle) -> None:
    sc = scenario(announced=False)
    a, b = run_closed_loop("hierarchical", vehicle, sc, **FAST), run_closed_loop("hierarchical_preview", vehicle, sc, **FAST)
    assert np.array_equal(a["x"], b["x"]) and np.array_equal(a["u"], b["u"])


def test_it_wakes_before_the_door_within_the_guards(vehicle, hierarchical) -> None:
    p = _run("hierarchical_preview", vehicle, scenario())
    t = p["t"]
    lead = hardware_lead_s(vehicle, scenario())
    before = (t >= DOOR_S - lead) & (t < DOOR_S)
    assert p["lower_active"][before].all() and not hierarchical["lower_active"][before].any()
    assert p["u"][t == DOOR_S - 1.0, _AIR][0, 3] > hierarchical["u"][t == DOOR_S - 1.0, _AIR][0, 3] + 1e-3
    # Guards: no section above T_set + 2 K in the 5 min before the door, energy within 5 %.
    set_c = scenario().setpoints.cabin_c
    assert p["x"][:-1, _SECTIONS][(t >= DOOR_S - 300) & (t < DOOR_S)].max() <= set_c + 2.0
    assert abs(_hvac_j(p) / _hvac_j(hierarchical) - 1.0) <= 0.05
    # ... and it is not worse where the door bites (the lowest door-section air, the gap).
    (pm, pg), (hm, hg) = _door_min_and_gap(p), _door_min_and_gap(hierarchical)
    assert pm >= hm - 0.05 and pg <= hg + 0.05


@pytest.mark.parametrize("forecast", [dict(delay_s=60.0),
                                      dict(unannounced=[0], cancelled=[dict(time_s=DOOR_S, section=4)])],
                         ids=["60 s late", "cancelled, then unannounced"])
def test_a_wrong_forecast_costs_at_most_the_reported_margin(vehicle, forecast) -> None:
    sc = scenario(**forecast)
    stop = announced_schedule(sc).stops[0]
    p, h = _run("hierarchical_preview", vehicle, sc), _run("hierarchical", vehicle, sc)
    t = p["t"]
    # It gives up on the announced stop and is back on the nominal split before the door opens.
    waited = (t > stop.time_s + 10.0 + 10.0) & (t < DOOR_S)
    if forecast.get("delay_s"):
        assert np.allclose(p["u"][waited][-1, _AIR], nominal_airflow(vehicle, sc))
    (pm, pg), (hm, hg) = _door_min_and_gap(p), _door_min_and_gap(h)
    assert pm >= hm - WRONG_FORECAST_MARGIN_K and pg <= hg + WRONG_FORECAST_MARGIN_K
    assert p["x"][:-1, _SECTIONS][(t >= DOOR_S - 300) & (t < DOOR_S)].max() <= sc.setpoints.cabin_c + 2.0
    assert abs(_hvac_j(p) / _hvac_j(h) - 1.0) <= 0.05


def test_a_forecast_naming_no_door_event_is_one_line() -> None:
    data = scenario().model_dump()
    data["door_forecast"] = {"unannounced": [3]}
    with pytest.raises(ConfigError, match=r"door_forecast\.unannounced\[0\]: .*an index in \[0, 0\]"):
        validate_model(Scenario, data, "s.yaml")


def test_the_schedule_survives_the_message() -> None:
    from ev_climate_ros.schedule_conversions import door_schedule_message, schedule_from_message
    sc = scenario(delay_s=-5.0, cancelled=[dict(time_s=100.0, section=2, passengers_boarding=3)])
    sched = announced_schedule(sc)
    assert [s.time_s for s in sched.stops] == [100.0, DOOR_S + 5.0]
    assert schedule_from_message(door_schedule_message(sched)) == sched


def test_the_controller_node_receives_the_plants_schedule_over_ros(ros_context) -> None:
    """The node path: the plant announces the schedule on /plan/door_schedule (latched), the
    preview's layer node hands the same object to its core as the pure closed loop does."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from ev_climate_ros.nodes.controller_node import ControllerNode
    from ev_climate_ros.nodes.plant_node import PlantNode

    plant = PlantNode("plant_preview_test", context=ros_context)
    ctrl = ControllerNode("preview_lower_test", context=ros_context, parameter_overrides=[
        Parameter("controller", value="hierarchical_preview"), Parameter("layer", value="lower"),
        Parameter("command_subscribers", value=0)])
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(plant)
    executor.add_node(ctrl)
    try:
        for _ in range(500):  # bounded by callbacks handled, not by wall time
            if ctrl.layer.stops.schedule is not None:
                break
            executor.spin_once(timeout_sec=0.1)
        assert ctrl.layer.stops.schedule == announced_schedule(load_scenario())
    finally:
        executor.shutdown()
        ctrl.destroy_node()
        plant.destroy_node()
