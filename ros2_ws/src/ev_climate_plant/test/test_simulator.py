"""Plant simulator: drive cycle, energy balance, door response, consumption, determinism."""
from __future__ import annotations

import numpy as np
import pytest

from ev_climate_plant.drive_cycle import load_drive_cycle
from ev_climate_plant.layouts import DISTURBANCE, INPUT, STATE
from ev_climate_plant.loading import load_scenario, load_vehicle_params
from ev_climate_plant.observation import Observation
from ev_climate_plant.physics.models import SHARED_PARAMETERS, PlantModel, clear_shared_plant_models
from ev_climate_plant.scenario import Scenario
from ev_climate_plant.simulator import PlantSimulator

P = load_vehicle_params()
CASE = load_scenario()
IS = STATE.index
SEC = STATE.slice("sections")


def scenario(**changes) -> Scenario:
    """The packaged case study with some fields replaced (validated again)."""
    data = CASE.model_dump()
    if "drive_cycle" in changes or "door_events" in changes:
        data.pop("duration_s")
    data.update(changes)
    return Scenario.model_validate(data)


def cabin_mean(x: np.ndarray) -> float:
    return float(np.average(x[SEC], weights=P.section_air_fractions))


def p_controller(sim: PlantSimulator) -> np.ndarray:
    """A plain proportional cabin controller with a small battery share (test driver only)."""
    m_c = float(np.clip(0.1 + 0.05 * (sim.scenario.setpoints.cabin_c - cabin_mean(sim.x)), 0.0, 0.3))
    return sim.nominal_input(0.05, m_c)


def run(sc: Scenario, controller=p_controller) -> tuple[PlantSimulator, np.ndarray]:
    sim = PlantSimulator(P, sc)
    xs = [sim.x.copy()]
    while not sim.done:
        sim.step(controller(sim))
        xs.append(sim.x.copy())
    return sim, np.array(xs)


@pytest.fixture(scope="module")
def case_run():
    return run(CASE)


@pytest.fixture(scope="module")
def no_door_run():
    return run(scenario(door_events=[]))


# ------------------------------------------------------------------------------ drive cycle
def test_udds_trace_matches_epa_figures():
    c = load_drive_cycle("udds")
    assert len(c.time_s) == 1370 and c.duration_s == 1369.0
    assert c.speed_m_s.max() * 3.6 == pytest.approx(91.25, abs=0.05)       # 56.7 mph
    assert c.distance_m() / 1e3 == pytest.approx(11.99, abs=0.01)           # 7.45 mi
    assert c.speed_at(3.5) == pytest.approx(0.5 * (c.speed_m_s[3] + c.speed_m_s[4]))
    assert c.speed_at(1369.0 + 3.5) == pytest.approx(c.speed_at(3.5))        # periodic
    assert c.acceleration_at(3.5) == pytest.approx(c.speed_m_s[4] - c.speed_m_s[3])


def test_case_study_door_opens_during_a_stop():
    ev = CASE.door_events[0]
    c = load_drive_cycle("udds")
    assert all(c.speed_at(t) == 0.0 for t in np.arange(ev.time_s - 1, ev.time_s + ev.duration_s + 1, 0.5))


# ------------------------------------------------------------------------------ case study
def test_plant_is_built_once_per_process_and_its_parameters_are_data(monkeypatch):
    """What makes runs fast (no wall-clock threshold): the RK4 CasADi function is built once, not
    per step, and not again for a later run whose plant differs only in uncertain parameters."""
    builds = []
    original = PlantModel._build_energy_step
    monkeypatch.setattr(PlantModel, "_build_energy_step",
                        lambda self, *a, **k: builds.append(a) or original(self, *a, **k))
    clear_shared_plant_models()
    sim, xs = run(scenario(duration_s=20.0, door_events=[]))
    assert len(xs) == 21 and builds == [(CASE.step_s, sim.substeps)]
    other = scenario(duration_s=20.0, door_events=[], plant={"door_flow_factor": 0.3, "interior_ua_w_k": 250.0})
    sim2, xs2 = run(other)
    assert len(builds) == 1 and sim2.model is sim.model
    assert not np.array_equal(sim2.model.theta(sim2.vehicle), sim.model.theta(sim.vehicle))
    # A field outside the shared parameters is a constant of the build: its own model.
    sim3, _ = run(scenario(duration_s=20.0, door_events=[], plant={"body_mass_kg": 200.0}))
    assert len(builds) == 2 and sim3.model is not sim.model


def test_shared_parametric_plant_matches_a_plant_of_constants():
    """The parameters-as-data model computes what a model with those values as constants does
    (to round-off), for a vehicle away from the defaults, doors open and spilling."""
    v = load_vehicle_params().model_copy(update={"door_flow_factor": 0.7, "door_spill_side": 0.45,
                                                 "exchange_front_back_kg_s": 0.03, "interior_ua_w_k": 450.0,
                                                 "cabin_air_mass_kg": 3.4, "hp_carnot_efficiency": 0.41})
    shared, constants = PlantModel(v, SHARED_PARAMETERS), PlantModel(v)
    sim = PlantSimulator(v, CASE)
    rng = np.random.default_rng(1)
    for k in range(20):
        x = sim.x + rng.normal(0.0, 3.0, sim.x.shape)
        x[STATE.index("soc")] = 0.6
        d = sim.disturbances(float(k))
        d[DISTURBANCE.slice("door_open")] = rng.integers(0, 2, 4)
        d[DISTURBANCE.slice("door_spill")] = rng.integers(0, 2, 4)
        u = sim.nominal_input(0.05, 0.1)
        a = constants.energy_step_function(1.0, 10)(x, u, d)
        b = shared.energy_step_function(1.0, 10)(x, u, d, shared.theta(v))
        for got, want in zip(b, a):
            np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(np.asarray(shared.outputs(x, u, d, shared.theta(v))),
                                   np.asarray(constants.outputs(x, u, d)), rtol=1e-12, atol=1e-9)


def test_case_study_closes_energy_balance(case_run):
    sim, xs = case_run
    assert sim.t_s == pytest.approx(2738.0) and sim.done
    e = sim.energy
    heat_in = e["heater_heat"] + e["joule_heat"] + e["solar_heat"] + e["occupant_heat"]
    losses = e["ambient_loss"] + e["door_loss"]
    d_stored = sim.stored_energy_j() - sim.stored_energy_initial_j
    assert e["door_loss"] > 0 and e["heater_heat"] > 1e6
    assert abs(heat_in - losses - d_stored) < 1e-9 * heat_in            # RK4-consistent bookkeeping
    assert e["hvac_electric"] > e["heater_electric"] > 0
    assert e["battery_terminal"] == pytest.approx(e["traction_electric"] + e["hvac_electric"] + e["auxiliary_electric"])
    assert e["battery_chemical"] == pytest.approx(e["battery_terminal"] + e["joule_heat"], rel=1e-9)
    assert sim.distance_m == pytest.approx(2 * 11990.24, abs=1.0)


def test_case_study_warms_up_before_the_door_opens(case_run):
    sim, xs = case_run
    t_door = int(CASE.door_events[0].time_s)
    means = np.array([cabin_mean(x) for x in xs])
    warm = int(np.argmax(means >= 22.0))
    # Interior and shell as own masses, calibrated on the ADAC warm-up (~26 min to 20 degC at
    # -10 degC, scripts/validate): with a battery share of the coolant, 22 degC at -7 degC takes
    # ~34 min here, still before the door opens at 40 min.
    assert 15 * 60 < warm < 38 * 60
    assert np.all(np.abs(xs[t_door, SEC] - 23.0) < 2.5)
    assert xs[-1, IS("t_bat")] > xs[0, IS("t_bat")] + 10.0


def test_door_opening_response(case_run, no_door_run):
    """Section 4 drops most, section 3 more than 1 and 2, nothing elsewhere within the delay tau."""
    _, xs = case_run
    _, ref = no_door_run
    ev = CASE.door_events[0]
    tau = 3.0                                      # the paper's transport delay (not the parameter under test)
    t0, t1 = int(ev.time_s), int(ev.time_s + ev.duration_s)
    delta = xs[:, SEC] - ref[:, SEC]               # effect of the door alone (same controller)
    assert np.all(np.abs(delta[: t0 + 1]) < 1e-12)
    early = delta[t0: t0 + int(tau) + 1]
    # within the transport delay sections 1-3 feel only the inter-section exchange, not the plume
    # (a plume share from the start would move section 3 by ~25 % of section 4)
    assert np.max(np.abs(early[:, :3])) < 0.1 * np.max(np.abs(early[:, 3]))
    assert early[-1, 3] < -0.5                      # section 4 reacts at once
    drop = delta[t1]
    assert drop[3] < -2.0                           # several K in the door section
    assert drop[3] < drop[2] < min(drop[0], drop[1])
    assert drop[2] < -0.5 and max(drop[0], drop[1]) < -0.05
    # recovery: passenger heat and the controller bring section 4 back within 300 s
    assert abs(xs[t1 + 300, IS("t_s4")] - 23.0) < 2.0


def test_observation_and_boarding(case_run):
    sim = PlantSimulator(P, CASE)
    ev = CASE.door_events[0]
    while sim.t_s < ev.time_s + 1:
        sim.step(sim.nominal_input(0.0, 0.1))
    obs = sim.observation()
    assert isinstance(obs, Observation)
    assert obs.door_open == (False, False, False, True)
    assert obs.occupants == (1, 0, 0, 0) and obs.speed_m_s == 0.0
    d = sim.disturbances(sim.t_s)
    ID = DISTURBANCE.index
    assert d[ID("door_open4")] == 1.0 and d[ID("door_spill4")] == 0.0 and d[ID("door_spill3")] == 0.0  # t < t_open + tau
    while sim.t_s < ev.time_s + ev.duration_s + 1:
        sim.step(sim.nominal_input(0.0, 0.1))
    obs = sim.observation()
    assert obs.door_open == (False,) * 4 and obs.occupants == (1, 0, 0, 1)
    assert sim.disturbances(sim.t_s)[DISTURBANCE.index("q_occ4")] == pytest.approx(P.occupant_heat_w)
    assert len(sim.door_events_log) == 1 and sim.door_events_log[0].section == 4
    y = sim.outputs()
    assert y["q_door4_w"] == 0.0 and y["p_bat_w"] > 0
    assert case_run[0].door_events_log == sim.door_events_log


def test_deterministic(case_run):
    _, xs = case_run
    _, xs2 = run(CASE)
    assert np.array_equal(xs, xs2)


# ------------------------------------------------------------------------------ physics sanity
def test_no_heating_relaxes_towards_ambient():
    sc = scenario(initial={"section_c": [20.0] * 4, "interior_c": [20.0] * 4, "body_c": 15.0, "heated_air_c": 20.0, "soc": 0.8},
                  door_events=[], drive_cycle={"name": "udds", "repetitions": 1})
    sim, xs = run(sc, lambda s: INPUT.zeros())
    means = np.array([cabin_mean(x) for x in xs])
    assert means[-1] < means[0] - 10.0
    assert np.all(np.diff(means) < 1e-9)                      # monotone cooling
    assert np.all(xs[:, SEC] > -7.0)                          # never below ambient
    assert sim.energy["heater_heat"] == pytest.approx(0.0, abs=1.0)   # no coolant flow: the interlock keeps the heater off


def test_constant_heating_reaches_setpoint():
    """A third of the branch maximum to the cabin, no feedback: the cabin comes near the set point and levels off."""
    sim, xs = run(scenario(door_events=[]), lambda s: s.nominal_input(0.0, 0.1))
    assert np.all(np.abs(xs[-1, SEC] - 23.0) < 2.0)
    assert np.all(np.abs(xs[-300:, SEC] - xs[-1, SEC]).max(axis=0) < 1.0)   # settled


def test_udds_consumption_at_mild_temperature():
    """Battery energy per distance on UDDS at 22 degC with the HVAC off.

    Reference: EPA label of the 2019 Kona Electric, city 132 MPGe = 15.9 kWh/100 km at the wall,
    a value the EPA derives from the dyno UDDS result with a 0.7 derating factor: the raw UDDS
    figure is ~11.1 kWh/100 km at the wall, ~10 kWh/100 km at the battery (~90 % charging).
    A battery-side result between 9.5 and 16 kWh/100 km is therefore plausible.
    """
    sc = scenario(ambient_temperature_c=22.0, door_events=[], drive_cycle={"name": "udds", "repetitions": 1})
    sim, _ = run(sc, lambda s: INPUT.zeros())
    km = sim.distance_m / 1e3
    kwh_100km = sim.energy["battery_terminal"] / 3.6e6 / km * 100
    assert km == pytest.approx(11.99, abs=0.01)
    assert 9.5 < kwh_100km < 16.0
    assert sim.energy["hvac_electric"] < 0.02 * sim.energy["battery_terminal"]


# ------------------------------------------------------------------------------ inputs
def test_input_clamping_and_validation():
    sim = PlantSimulator(P, CASE)
    sim.step([0.5, 0.5, 0.1, -0.01, 0.02, 0.02])
    assert sim.u[0] + sim.u[1] == pytest.approx(P.pump_flow_max_kg_s)
    assert sim.u[0] <= P.branch_flow_max_kg_s and sim.u[3] == 0.0
    assert sim.u[2:].sum() <= CASE.blower_flow_kg_s + 1e-12
    assert set(sim.last_clamped) == {"m_b", "m_c", "m_a1", "m_a2"} and sim.clamp_count == 1
    sim.step(sim.nominal_input(0.1, 0.1))
    assert sim.last_clamped == () and sim.clamp_count == 1
    with pytest.raises(ValueError, match="u must be finite"):
        sim.step([np.nan, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="u must have 6 entries"):
        sim.step([0.1, 0.1])
    assert sim.t_s == 2.0


def test_step_size_and_substeps_follow_scenario():
    sim = PlantSimulator(P, scenario(step_s=0.5, substep_s=0.05, door_events=[]))
    assert sim.substeps == 10 and sim.step_s == 0.5
    for _ in range(4):
        sim.step(sim.nominal_input(0.0, 0.2))
    assert sim.t_s == pytest.approx(2.0)
    assert abs(sim.energy_balance_error_j()) < 1e-6


def test_outputs_are_evaluated_once_per_state_and_follow_every_change(monkeypatch):
    """Every plant message of a step reads the outputs: one model evaluation per state, and a
    step, a reset or a scenario change gives the outputs of the new state (never stale ones)."""
    sim = PlantSimulator(load_vehicle_params(), load_scenario())
    calls = []
    evaluate = sim.model.outputs
    monkeypatch.setattr(sim.model, "outputs", lambda *a: calls.append(1) or evaluate(*a))

    def fresh() -> dict:
        y = np.asarray(evaluate(sim.x, sim.u, sim.disturbances(sim.t_s), sim.model.theta(sim.vehicle))).ravel()
        return dict(zip(sim.outputs().keys(), y))

    assert sim.outputs() == sim.outputs() == fresh() and len(calls) == 1
    sim.step(sim.nominal_input(0.05, 0.15))
    assert sim.outputs() == fresh() and len(calls) == 2
    sim.reset_state()
    assert sim.outputs() == fresh() and len(calls) == 3
    sim.change_scenario(ambient_temperature_c=-20.0)
    assert sim.outputs() == fresh() and len(calls) == 4
