"""The comfort controller ``hierarchical_comfort``: its comfort form against ISO 7730 (pythermalcomfort),
occupancy as the cost's weights (an empty section has only the floor, a boarding passenger's section is
defended from boarding), the upper layer's comfort option, its tuning section."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ev_climate_mpc.closed_loop import run_closed_loop
from ev_climate_mpc.comfort import (
    OPERATIVE_AIR_WEIGHT, ComfortLower, ComfortLowerOcp, ComfortUpper, comfort_cabin_reference_c, comfort_targets_c,
    operative_c, radiant_c,
)
from ev_climate_mpc.lower_ocp import LowerOcp
from ev_climate_mpc.registry import make_controller
from ev_climate_mpc.tuning import load_tuning
from ev_climate_plant.layouts import INPUT, STATE
from ev_climate_plant.limits import nominal_airflow
from ev_climate_plant.loading import load_scenario
from ev_climate_plant.scenario import ComfortInputs
from ev_climate_plant.simulator import PlantSimulator, start_observation
from ev_climate_plant.thermal_comfort import air_speed_m_s, mean_radiant_c, pmv_ppd
from ev_climate_plant.validation import ConfigError
from ev_climate_testing.scenarios import DOOR_DURATION_S, DOOR_OPEN_S, FAST

_SECTIONS, _INTERIOR, _SHELL = STATE.slice("sections"), STATE.slice("interior"), STATE.index("t_cb")
_AIR = INPUT.slice("airflow")
#: Stated accuracy of the controller's form (ev_climate_mpc.comfort): |PMV(linear t_op) - PMV(exact)|
#: inside ISO 7730's ranges over the default case study's trajectory, largest and mean [-].
PMV_MAX_ERROR, PMV_MEAN_ERROR = 0.5, 0.25
#: Largest shortfall of the linear mean radiant temperature against the fourth-power mean [K].
RADIANT_MAX_ERROR_K = 1.2


@pytest.fixture(scope="module")
def case_study_run(vehicle):
    """The default case study (cold shell, -7 degC) under the comfort controller."""
    return run_closed_loop("hierarchical_comfort", vehicle, load_scenario(), **FAST)


def _exact_and_form_pmv(run, inputs: ComfortInputs, air_weight: float):
    x, u = run["x"][:-1], run["u"]
    air, interior, shell = x[:, _SECTIONS], x[:, _INTERIOR], x[:, _SHELL]
    v = air_speed_m_s(u[:, _AIR], air, 101325.0)
    exact, _, inside = pmv_ppd(air, mean_radiant_c(interior, shell), v, inputs)
    t_op = air_weight * air + (1.0 - air_weight) * radiant_c(interior, shell[:, None])
    form = pmv_ppd(t_op, t_op, v, inputs)[0]
    return exact[inside], form[inside]


@pytest.mark.slow  # a closed loop of the case study
def test_the_operative_form_predicts_pmv_over_the_plants_trajectory(case_study_run) -> None:
    inputs = ComfortInputs()
    exact, form = _exact_and_form_pmv(case_study_run, inputs, OPERATIVE_AIR_WEIGHT)
    assert len(exact) > 1000  # most of the warm part of the run is inside ISO 7730's ranges
    err = np.abs(form - exact)
    assert err.max() <= PMV_MAX_ERROR and err.mean() <= PMV_MEAN_ERROR, (err.max(), err.mean())
    # ISO 7726's A = 0.5 (still air) fits the jets worse than A = 0.6: the reason for the choice.
    still = np.abs(_exact_and_form_pmv(case_study_run, inputs, 0.5)[1] - exact)
    assert still.mean() > err.mean()
    x = case_study_run["x"]
    short = mean_radiant_c(x[:, _INTERIOR], x[:, _SHELL]) - radiant_c(x[:, _INTERIOR], x[:, _SHELL][:, None])
    assert short.min() >= -1e-6 and short.max() <= RADIANT_MAX_ERROR_K


def test_the_comfort_target_is_where_pmv_is_zero(vehicle) -> None:
    sc = load_scenario()
    targets = comfort_targets_c(vehicle, sc)
    speeds = air_speed_m_s(nominal_airflow(vehicle, sc), sc.setpoints.cabin_c, vehicle.air_pressure_pa)
    pmv, _, inside = pmv_ppd(targets, targets, speeds, sc.comfort)
    assert np.all(np.abs(pmv) < 1e-3) and inside.all()
    lighter = sc.model_copy(update={"comfort": ComfortInputs(clothing_clo=0.5)})
    assert np.all(comfort_targets_c(vehicle, lighter) > targets + 1.0)  # less clothing: a warmer target


def _solve_first_move(ocp: LowerOcp, sc, x, occupants) -> np.ndarray:
    """First planned change of the airflows from the nominal split [kg/s], door closed."""
    obs = replace(start_observation(ocp.vehicle, sc), x=x, occupants=tuple(occupants))
    nominal = nominal_airflow(ocp.vehicle, sc)
    ocp.ocp.reset()
    return np.asarray(ocp.solve_obs(obs, nominal).u_plan[0], float) - nominal


def _cool_cabin_state(vehicle, sc) -> np.ndarray:
    """Air at 22 degC, interior 20 degC, shell 5 degC, supply air 40 degC: every t_op well below
    the comfort target, more supply air warms a section."""
    x = np.asarray(start_observation(vehicle, sc).x, float).copy()
    x[_SECTIONS], x[_INTERIOR], x[_SHELL], x[STATE.index("t_ha")] = 22.0, 20.0, 5.0, 40.0
    return x


def test_an_empty_section_has_only_the_floor(vehicle) -> None:
    sc = load_scenario()
    ocp = ComfortLowerOcp(vehicle, sc)
    assert list(ocp.weights()) == [1.0, 0.0, 0.0, 0.0]  # driver only: alpha_1, the others nothing
    x = _cool_cabin_state(vehicle, sc)
    move = _solve_first_move(ocp, sc, x, (1, 0, 0, 0))
    assert move[0] > 1e-4 and np.all(move[1:] < 0)  # the empty sections' air goes to the driver
    # An empty section below the floor t_min_c keeps its air: the soft bound, no comfort term.
    x[STATE.index("t_s2")] = ocp.params.t_min_c - 1.0
    floored = _solve_first_move(ocp, sc, x, (1, 0, 0, 0))
    assert floored[1] >= 0.0 > move[1]


def test_a_seated_passenger_gets_the_air(vehicle) -> None:
    sc = load_scenario()
    ocp = ComfortLowerOcp(vehicle, sc)
    both = _solve_first_move(ocp, sc, _cool_cabin_state(vehicle, sc), (1, 0, 0, 1))
    assert list(ocp.weights()) == [1.0, 0.0, 0.0, 1.0]
    assert both[0] > 0 and both[3] > 1e-4 and np.all(both[1:3] < 0)


def _run_through_the_door(vehicle, sc):
    """Steps the comfort controller through the door: per step the time, the lower layer's comfort
    weights and the applied airflows."""
    sim, ctrl = PlantSimulator(vehicle, sc), make_controller("hierarchical_comfort", vehicle, sc, **FAST)
    assert isinstance(ctrl.lower, ComfortLower) and isinstance(ctrl.upper, ComfortUpper)
    t, weights, air = [], [], []
    while not sim.done:
        obs = sim.observation()
        u, _ = ctrl.step(obs)
        sim.step(u)
        t.append(obs.t_s)
        weights.append(ctrl.lower.ocp.weights().copy())
        air.append(sim.u[_AIR].copy())
    return np.asarray(t), np.asarray(weights), np.asarray(air)


@pytest.mark.slow  # two closed loops
def test_a_boarding_passengers_section_is_defended_from_boarding(vehicle, scenario) -> None:
    closed = DOOR_OPEN_S + DOOR_DURATION_S
    t, weights, air = _run_through_the_door(vehicle, scenario)
    door_open = (t >= DOOR_OPEN_S) & (t < closed)
    assert np.all(weights[door_open, 3] == 0.0)            # the door section is empty while open
    after = (t >= closed + 2) & (t <= closed + 60)
    assert np.all(weights[after, 3] == 1.0)                # the passenger sat down: weight on
    alone = scenario.model_copy(update={"door_events": [
        scenario.door_events[0].model_copy(update={"passengers_boarding": 0})]})
    t0, weights0, air0 = _run_through_the_door(vehicle, alone)
    assert np.all(weights0[:, 3] == 0.0)
    # With the passenger seated section 4 keeps more air after the closing than with nobody there.
    assert air[after, 3].mean() > air0[after, 3].mean() + 1e-3


def test_before_the_door_it_is_the_hierarchical_controller(runs) -> None:
    h, c = runs["hierarchical"], runs["hierarchical_comfort"]
    before = h["t"] < DOOR_OPEN_S
    assert np.array_equal(h["u"][before], c["u"][before])
    opened = (h["t"] >= DOOR_OPEN_S) & (h["t"] < DOOR_OPEN_S + DOOR_DURATION_S)
    assert not np.allclose(h["u"][opened][:, _AIR], c["u"][opened][:, _AIR])
    # The driver keeps more air than under the air-equalising layer while the door is open.
    assert c["u"][opened][:, _AIR][:, 0].mean() > h["u"][opened][:, _AIR][:, 0].mean()


def test_the_upper_comfort_reference(vehicle) -> None:
    sc = load_scenario()
    targets = comfort_targets_c(vehicle, sc)
    obs = start_observation(vehicle, sc)
    x = np.asarray(obs.x, float).copy()
    x[_INTERIOR], x[_SHELL] = 20.0, -3.0       # the case study's cold shell: capped at the soft maximum
    assert comfort_cabin_reference_c(replace(obs, x=x), targets, 23.0, 26.0) == 26.0
    x[_INTERIOR], x[_SHELL] = 26.0, 26.0       # warm surfaces: a reference between set point and cap
    ref = comfort_cabin_reference_c(replace(obs, x=x), targets, 23.0, 26.0)
    expected = (targets[0] - (1 - OPERATIVE_AIR_WEIGHT) * 26.0) / OPERATIVE_AIR_WEIGHT  # driver only
    assert 23.0 < ref < 26.0 and ref == pytest.approx(expected)
    assert operative_c(ref, 26.0, 26.0) == pytest.approx(targets[0])
    assert comfort_cabin_reference_c(replace(obs, x=x, occupants=(0, 0, 0, 0)), targets, 23.0, 26.0) == 23.0


def test_the_upper_comfort_option_heats_the_cabin_more(vehicle, scenario, runs) -> None:
    on = run_closed_loop("hierarchical_comfort", vehicle, scenario, comfort={"upper_target": True}, **FAST)
    off = runs["hierarchical_comfort"]
    cabin = lambda r: r["x"][1:, _SECTIONS].mean(axis=1)  # noqa: E731
    assert cabin(on)[-1] > cabin(off)[-1] + 0.1
    assert on["u"][:, INPUT.index("m_c")].sum() > off["u"][:, INPUT.index("m_c")].sum()


def test_the_comfort_tuning_section(tmp_path) -> None:
    good = tmp_path / "good.yaml"
    good.write_text("comfort: {upper_target: true}\n")
    assert load_tuning(str(good)) == {"comfort": {"upper_target": True}}
    for text, field in (("comfort: {upper_target: maybe}\n", "comfort.upper_target"),
                        ("comfort: {target_c: 24}\n", "comfort.target_c")):
        bad = tmp_path / "bad.yaml"
        bad.write_text(text)
        with pytest.raises(ConfigError) as err:
            load_tuning(str(bad))
        assert field in str(err.value) and "\n" not in str(err.value)
