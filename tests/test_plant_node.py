"""The plant node on the real stack (rclpy + Fast DDS) with a test controller in one executor."""
from __future__ import annotations

import math
import time

import numpy as np
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ev_climate_msgs.msg import CabinState, CoolantFlowCommand, DoorEvent, SectionAirflowCommand
from ev_climate_ros.nodes.plant_node import PlantNode
from ev_climate_ros.qos import COMMAND_QOS, DOOR_QOS, STATE_QOS
from ev_climate_ros.topics import TOPICS

from ev_climate_testing.scenario_files import write_scenario


class ConstantController(Node):
    """Answers every cabin state with fixed commands (optionally a NaN one at a chosen step)."""

    def __init__(self, context, nan_at_s: float | None = None) -> None:
        super().__init__("test_controller", context=context)
        self.coolant = self.create_publisher(CoolantFlowCommand, TOPICS["coolant_cmd"], COMMAND_QOS)
        self.airflow = self.create_publisher(SectionAirflowCommand, TOPICS["airflow_cmd"], COMMAND_QOS)
        self.cabin: list[CabinState] = []
        self.doors: list[DoorEvent] = []
        self.nan_at_s = nan_at_s
        self.create_subscription(CabinState, TOPICS["cabin"], self._on_cabin, STATE_QOS)
        self.create_subscription(DoorEvent, TOPICS["door"], self.doors.append, DOOR_QOS)

    def _on_cabin(self, msg: CabinState) -> None:
        self.cabin.append(msg)
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if self.nan_at_s is not None and abs(t - self.nan_at_s) < 1e-6:
            bad = CoolantFlowCommand(battery_flow_kg_s=math.nan, cabin_flow_kg_s=0.1)
            bad.header.stamp = msg.header.stamp
            self.coolant.publish(bad)
        cmd = CoolantFlowCommand(battery_flow_kg_s=0.05, cabin_flow_kg_s=0.2)
        cmd.header.stamp = msg.header.stamp
        self.coolant.publish(cmd)
        air = SectionAirflowCommand(airflow_kg_s=[0.03, 0.03, 0.02, 0.02])
        air.header.stamp = msg.header.stamp
        self.airflow.publish(air)


def _run(context, scenario_file, nan_at_s=None, timeout_s=60.0):
    plant = PlantNode(context=context, parameter_overrides=[
        Parameter("scenario_file", value=str(scenario_file)), Parameter("wait_for_subscribers", value=1)])
    controller = ConstantController(context, nan_at_s=nan_at_s)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(plant)
    executor.add_node(controller)
    deadline = time.monotonic() + timeout_s
    while not plant.finished and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    for _ in range(20):  # deliver the last step's messages
        executor.spin_once(timeout_sec=0.01)
    result = (plant.finished, dict(plant.counters), controller.cabin, controller.doors)
    executor.shutdown()
    plant.destroy_node()
    controller.destroy_node()
    return result


def test_lockstep_run_is_complete_and_deterministic(ros_context, tmp_path) -> None:
    scenario = write_scenario(tmp_path / "s.yaml", duration_s=60.0, door_at_s=10.0)
    first = _run(ros_context, scenario)
    second = _run(ros_context, scenario)
    for finished, counters, cabin, _ in (first, second):
        assert finished
        assert counters["steps"] == 60 and counters["command_timeouts"] == 0
        assert [c.header.stamp.sec for c in cabin] == list(range(61))  # every step, in order
    temps = [np.array([c.section_temperature_c for c in run[2]]) for run in (first, second)]
    assert np.array_equal(temps[0], temps[1])
    doors = first[3]
    assert [(d.section, d.open, d.header.stamp.sec) for d in doors] == [(4, True, 10), (4, False, 30)]
    assert doors[1].passengers_boarding == 1 and list(doors[1].occupants) == [1, 0, 0, 1]
    # the door section is the coldest one at the end of the opening
    at_close = first[2][30]
    assert list(at_close.door_open) == [False] * 4
    assert list(first[2][20].door_open) == [False, False, False, True]
    assert np.argmin(first[2][29].section_temperature_c) == 3


def test_non_finite_command_is_rejected_and_counted(ros_context, tmp_path) -> None:
    scenario = write_scenario(tmp_path / "s.yaml", duration_s=20.0, door_at_s=None)
    finished, counters, cabin, _ = _run(ros_context, scenario, nan_at_s=5.0)
    assert finished
    assert counters["rejected_nonfinite"] == 1
    assert all(np.all(np.isfinite(c.section_temperature_c)) for c in cabin)
    assert cabin[-1].header.stamp.sec == 20
