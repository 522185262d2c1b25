"""Smoke test of the interface package over the real stack (rclpy + Fast DDS, no mocks).

Two nodes in one executor: one publishes every ev_climate_msgs type with distinct values, the
other receives each and the fields must come back unchanged.
"""
from __future__ import annotations

import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from ev_climate_msgs.msg import (
    BatteryState, CabinState, ControllerStatus, CoolantFlowCommand, CoolantState, DoorEvent,
    SectionAirflowCommand, VehicleState,
)


def _samples() -> dict[str, object]:
    """One message of each type with distinct, non-default field values."""
    cabin = CabinState(section_temperature_c=[21.5, 22.0, 19.25, 14.75], mean_air_temperature_c=19.4,
                       body_temperature_c=12.0, heated_air_temperature_c=40.5, ambient_temperature_c=-7.0,
                       section_airflow_kg_s=[0.03, 0.03, 0.02, 0.02], door_heat_loss_w=[0.0, 0.0, 0.0, 5200.0],
                       occupants=[1, 0, 0, 1])
    coolant = CoolantState(tc1_c=55.0, tc2_c=41.0, tc3_c=12.5, tc4_c=30.0, battery_flow_kg_s=0.1,
                           cabin_flow_kg_s=0.2, heat_pump_heat_w=4200.0, heat_pump_electric_power_w=1500.0,
                           heat_pump_cop=2.8)
    battery = BatteryState(temperature_c=5.5, soc=0.79, current_a=33.0, voltage_v=355.0, power_w=11715.0,
                           joule_heat_w=120.0)
    vehicle = VehicleState(speed_m_s=12.5, traction_power_w=-8000.0, hvac_power_w=1700.0, distance_m=1234.5,
                           traction_energy_j=1.5e6, hvac_energy_j=2.5e6)
    door = DoorEvent(section=4, open=True, passengers_boarding=1, occupants=[1, 0, 0, 1])
    flows = CoolantFlowCommand(battery_flow_kg_s=0.15, cabin_flow_kg_s=0.12)
    airflows = SectionAirflowCommand(airflow_kg_s=[0.031, 0.029, 0.018, 0.022])
    status = ControllerStatus(controller="hierarchical", layer="lower", active=True, solver_status="Solve_Succeeded",
                              iterations=3, solve_time_s=0.0009, cost=12.5, constraint_violation=0.01, solve_count=7,
                              fallback="shifted_plan", fallback_count=1, rejected_inputs=2)
    samples = {"cabin": cabin, "coolant": coolant, "battery": battery, "vehicle": vehicle, "door": door,
               "flows": flows, "airflows": airflows, "status": status}
    for i, msg in enumerate(samples.values()):
        msg.header.stamp.sec, msg.header.stamp.nanosec = 100 + i, 500
        msg.header.frame_id = "cabin"
    return samples


def test_every_message_type_round_trips_between_two_nodes(ros_context) -> None:
    samples = _samples()
    talker = Node("smoke_talker", context=ros_context)
    listener = Node("smoke_listener", context=ros_context)
    received: dict[str, object] = {}
    publishers = {name: talker.create_publisher(type(msg), f"/smoke/{name}", 10) for name, msg in samples.items()}
    for name, msg in samples.items():
        listener.create_subscription(type(msg), f"/smoke/{name}",
                                     lambda m, name=name: received.setdefault(name, m), 10)

    def publish_missing() -> None:  # repeat until matched: volatile messages before discovery are lost
        for name, pub in publishers.items():
            if name not in received:
                pub.publish(samples[name])

    talker.create_timer(0.05, publish_missing)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(talker)
    executor.add_node(listener)
    deadline = time.monotonic() + 20.0
    while len(received) < len(samples) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    talker.destroy_node()
    listener.destroy_node()

    assert sorted(received) == sorted(samples), f"missing: {set(samples) - set(received)}"
    for name, msg in samples.items():
        assert received[name] == msg, name


@pytest.mark.pure
@pytest.mark.parametrize("msg_type", [CabinState, CoolantState, BatteryState, VehicleState, DoorEvent,
                                      CoolantFlowCommand, SectionAirflowCommand, ControllerStatus])
def test_every_step_message_carries_a_header(msg_type) -> None:
    assert "header" in msg_type.get_fields_and_field_types()
    assert msg_type.get_fields_and_field_types()["header"] == "std_msgs/Header"


@pytest.mark.pure
def test_every_message_field_states_its_unit() -> None:
    """Each field line of every .msg ends with a comment that gives a unit in brackets, or [-]."""
    from pathlib import Path

    msg_dir = Path(__file__).resolve().parents[1] / "ros2_ws/src/ev_climate_msgs/msg"
    for path in sorted(msg_dir.glob("*.msg")):
        for line in path.read_text().splitlines():
            if not line.strip() or line.startswith("#") or line.startswith("std_msgs/Header"):
                continue
            comment = line.partition("#")[2]
            names_a_unit = "[" in comment and "]" in comment
            is_enumeration = " | " in comment  # string fields listing their allowed values
            assert names_a_unit or is_enumeration, f"{path.name}: '{line}' has no unit"
