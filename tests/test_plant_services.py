"""The plant's services on the real stack: door, set point, pause, reset — applied, refused, recorded."""
from __future__ import annotations

from pathlib import Path

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_srvs.srv import SetBool, Trigger

from ev_climate_bag.reader import read_bag
from ev_climate_bag.recorder_node import Recorder
from ev_climate_ros.nodes.controller_node import ControllerNode
from ev_climate_msgs.msg import CabinSetpoint, CabinState, DoorEvent, PlantEvent
from ev_climate_msgs.srv import SetCabinSetpoint, SetDoor
from ev_climate_ros.nodes.plant_node import PlantNode
from ev_climate_ros.topics import SERVICES, TOPICS

from ev_climate_testing.scenario_files import write_scenario


def _decoded(bag: Path, topic: str, msg_type: type) -> list:
    return [deserialize_message(m.data, msg_type) for m in read_bag(bag, topics=[topic])]


@pytest.fixture
def graph(ros_context, tmp_path: Path, wait_for):
    """Real-time plant (20x), the rule-based controller and a recorder on one executor."""
    scenario = write_scenario(tmp_path / "s.yaml", duration_s=600.0, door_at_s=None)
    recorder = Recorder(tmp_path / "bag", use_sim_time=True, context=ros_context)
    controller = ControllerNode("rule", context=ros_context, parameter_overrides=[
        Parameter("controller", value="rule_based"), Parameter("layer", value="rule"),
        Parameter("scenario_file", value=str(scenario)), Parameter("use_sim_time", value=True)])
    plant = PlantNode(context=ros_context, parameter_overrides=[
        Parameter("scenario_file", value=str(scenario)), Parameter("mode", value="realtime"),
        Parameter("real_time_factor", value=20.0), Parameter("wait_for_subscribers", value=2),
        Parameter("services", value=True)])
    client = Node("service_client", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (recorder, controller, plant, client):
        executor.add_node(node)
    spin = lambda: executor.spin_once(timeout_sec=0.01)  # noqa: E731
    assert wait_for(lambda: plant.started and plant.sim.t_s >= 3.0, 60.0, spin)

    def call(srv_type, name, **fields):
        cli = client.create_client(srv_type, name)
        assert cli.wait_for_service(timeout_sec=30)
        future = cli.call_async(srv_type.Request(**fields))
        executor.spin_until_future_complete(future, timeout_sec=30)
        return future.result()

    yield plant, controller, recorder, call, spin
    recorder.stop()
    executor.shutdown()
    for node in (recorder, controller, plant, client):
        node.destroy_node()


def test_services_change_the_plant_and_are_recorded(graph, tmp_path: Path, wait_for) -> None:
    plant, controller, recorder, call, spin = graph
    opened = call(SetDoor, SERVICES["set_door"], section=2, open=True, duration_s=5.0, passengers_boarding=1)
    assert opened.accepted, opened.message
    overlap = call(SetDoor, SERVICES["set_door"], section=3, open=True, duration_s=5.0)
    assert not overlap.accepted and "overlaps" in overlap.message
    assert wait_for(lambda: plant.sim.t_s >= opened.time_s + 7.0, 60.0, spin)
    not_open = call(SetDoor, SERVICES["set_door"], section=2, open=False)
    assert not not_open.accepted and "is not open" in not_open.message
    too_hot = call(SetCabinSetpoint, SERVICES["set_cabin_setpoint"], cabin_c=40.0)
    assert not too_hot.accepted and "cabin_c" in too_hot.message and "[10, 35]" in too_hot.message
    assert call(SetCabinSetpoint, SERVICES["set_cabin_setpoint"], cabin_c=25.0).accepted
    assert wait_for(lambda: controller.scenario.setpoints.cabin_c == 25.0, 30.0, spin)  # the controller follows

    paused = call(SetBool, SERVICES["pause"], data=True)
    held_at = plant.sim.t_s
    reset = call(Trigger, SERVICES["reset"])  # served while paused: a round trip in which no step happens
    assert paused.success and reset.success and plant.sim.t_s == held_at
    assert call(SetBool, SERVICES["pause"], data=False).success
    assert wait_for(lambda: plant.sim.t_s >= held_at + 2.0, 30.0, spin)
    assert wait_for(lambda: recorder.counts().get(TOPICS["events"]) == 8, 30.0, spin)
    recorder.stop()

    bag = tmp_path / "bag"
    doors = [(d.section, d.open, d.header.stamp.sec) for d in _decoded(bag, TOPICS["door"], DoorEvent)]
    t_open = round(opened.time_s)
    assert doors == [(2, True, t_open), (2, False, t_open + 5)]
    cabin = _decoded(bag, TOPICS["cabin"], CabinState)
    open_steps = [c.header.stamp.sec for c in cabin if c.door_open[1]]
    # Open over [t_open, t_open + 5); the state of t_open was published before the call.
    assert open_steps == list(range(t_open + 1, t_open + 5))
    assert all(c.door_heat_loss_w[1] > 0 for c in cabin if c.door_open[1])
    assert next(c for c in cabin if c.header.stamp.sec == t_open + 6).occupants[1] == 1  # boarded on closing
    events = [(e.service, e.accepted) for e in _decoded(bag, TOPICS["events"], PlantEvent)]
    assert events == [(SERVICES["set_door"], True), (SERVICES["set_door"], False), (SERVICES["set_door"], False),
                      (SERVICES["set_cabin_setpoint"], False), (SERVICES["set_cabin_setpoint"], True),
                      (SERVICES["pause"], True), (SERVICES["reset"], True), (SERVICES["pause"], True)]
    assert [s.cabin_c for s in _decoded(bag, TOPICS["setpoint"], CabinSetpoint)] == [23.0, 25.0, 23.0]
    held = [c for c in cabin if c.header.stamp.sec > held_at]
    assert held and held[0].section_temperature_c[0] == pytest.approx(22.5, abs=0.5)  # the reset's initial state
