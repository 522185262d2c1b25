"""Conversions between the simulator / Observation and the ev_climate_msgs messages.

Both directions live here so that what the plant publishes and what a controller rebuilds from
it can be checked as one round trip.
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time

from ev_climate_msgs.msg import BatteryState, CabinState, CoolantState, VehicleState

from .observation import STATE_NAMES, Observation

_IX = {n: i for i, n in enumerate(STATE_NAMES)}


def to_time(t_s: float) -> Time:
    """Simulated time [s] as a ROS Time (rounded to the nanosecond)."""
    ns = int(round(t_s * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def to_seconds(stamp: Time) -> float:
    """ROS Time as seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_ns(stamp: Time) -> int:
    """ROS Time as integer nanoseconds (exact key for matching a step)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def plant_messages(sim) -> tuple[CabinState, CoolantState, BatteryState, VehicleState]:
    """The four state messages of the simulator's current step (``sim``: PlantSimulator)."""
    x, u, y = sim.x, sim.u, sim.outputs()
    obs = sim.observation()
    stamp = to_time(sim.t_s)
    cabin = CabinState(
        section_temperature_c=[float(v) for v in x[_IX["t_s1"]:_IX["t_s4"] + 1]],
        mean_air_temperature_c=y["t_cab_c"],
        body_temperature_c=float(x[_IX["t_cb"]]),
        heated_air_temperature_c=float(x[_IX["t_ha"]]),
        ambient_temperature_c=obs.ambient_c,
        section_airflow_kg_s=[float(v) for v in u[2:6]],
        door_heat_loss_w=[max(0.0, y[f"q_door{i}_w"]) for i in range(1, 5)],
        occupants=list(obs.occupants),
        door_open=list(obs.door_open),
    )
    coolant = CoolantState(
        tc1_c=float(x[_IX["tc1"]]), tc2_c=float(x[_IX["tc2"]]), tc3_c=float(x[_IX["tc3"]]),
        tc4_c=float(x[_IX["tc4"]]), battery_flow_kg_s=float(u[0]), cabin_flow_kg_s=float(u[1]),
        heat_pump_heat_w=y["q_heater_w"], heat_pump_electric_power_w=y["p_heater_elec_w"],
        heat_pump_cop=y["cop"],
    )
    battery = BatteryState(
        temperature_c=float(x[_IX["t_bat"]]), soc=float(x[_IX["soc"]]), current_a=y["i_bat_a"],
        voltage_v=y["v_bat_v"], power_w=y["p_bat_w"], joule_heat_w=y["p_joule_w"],
    )
    vehicle = VehicleState(
        speed_m_s=obs.speed_m_s, traction_power_w=obs.traction_power_w, hvac_power_w=y["p_hvac_elec_w"],
        distance_m=sim.distance_m, traction_energy_j=sim.energy["traction_electric"],
        hvac_energy_j=sim.energy["hvac_electric"],
    )
    for msg in (cabin, coolant, battery, vehicle):
        msg.header.stamp = stamp
        msg.header.frame_id = "ev"
    return cabin, coolant, battery, vehicle


def observation_from_messages(cabin: CabinState, coolant: CoolantState, battery: BatteryState,
                              vehicle: VehicleState) -> Observation:
    """Rebuild the controllers' Observation from one step's four state messages."""
    x = np.empty(len(STATE_NAMES))
    x[_IX["tc1"]:_IX["tc4"] + 1] = [coolant.tc1_c, coolant.tc2_c, coolant.tc3_c, coolant.tc4_c]
    x[_IX["t_ha"]] = cabin.heated_air_temperature_c
    x[_IX["t_s1"]:_IX["t_s4"] + 1] = cabin.section_temperature_c
    x[_IX["t_cb"]] = cabin.body_temperature_c
    x[_IX["t_bat"]] = battery.temperature_c
    x[_IX["soc"]] = battery.soc
    return Observation(
        t_s=to_seconds(cabin.header.stamp),
        x=x,
        ambient_c=cabin.ambient_temperature_c,
        speed_m_s=vehicle.speed_m_s,
        traction_power_w=vehicle.traction_power_w,
        door_open=tuple(bool(v) for v in cabin.door_open),
        occupants=tuple(int(v) for v in cabin.occupants),
        u_applied=np.array([coolant.battery_flow_kg_s, coolant.cabin_flow_kg_s, *cabin.section_airflow_kg_s]),
    )


def all_finite(*values: float) -> bool:
    """True when every value is a finite number (guards solvers and the integrator)."""
    return all(math.isfinite(float(v)) for v in values)
