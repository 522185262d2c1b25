"""scripts/graph over real processes and DDS: a recorded lockstep run, a node killed mid-run, readiness."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from ev_climate_ros.topics import STATE_KINDS, TOPICS

from ev_climate_testing.launcher_process import LAUNCHER, alive, pids as _pids, read_until_ready, start_graph
from ev_climate_testing.scenario_files import write_scenario

def _counts(bag: Path) -> dict[str, int]:
    with open(bag / f"{bag.name}_0.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    return {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}


def test_lockstep_graph_records_every_step_and_leaves_no_process(tmp_path: Path) -> None:
    scenario = write_scenario(tmp_path / "short.yaml", duration_s=30.0, door_at_s=10.0, door_duration_s=5.0)
    bag = tmp_path / "bag"
    result = subprocess.run([*LAUNCHER, "--controller", "hierarchical", "--scenario", str(scenario),
                             "--record", str(bag)], capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout + result.stderr
    pids = _pids(result.stdout)
    assert set(pids) == {"recorder", "hierarchical_upper", "hierarchical_lower", "plant"}
    assert "all 4 nodes ready" in result.stdout and "DDS domain" in result.stdout
    assert alive(pids) == []
    counts = _counts(bag)
    steps = 31  # states 0..30 s
    for topic in (*(TOPICS[k] for k in STATE_KINDS), TOPICS["coolant_cmd"], TOPICS["airflow_cmd"]):
        assert counts[topic] == steps, (topic, counts)


def test_echo_sees_the_live_graph_and_killing_a_node_stops_it_naming_the_node(tmp_path: Path) -> None:
    process = start_graph("--controller", "hierarchical", "--mode", "realtime", "--rate", "5", "--duration", "300")
    try:
        seen = read_until_ready(process)
        pids = _pids(seen)
        # scripts/echo on the printed domain receives the live plant state.
        domain = seen.split("DDS domain ", 1)[1].split(" ", 1)[0]
        echo = subprocess.run([sys.executable, "-m", "ev_climate_bag.echo", "/plant/cabin", "--once"],
                              env=dict(os.environ, ROS_DOMAIN_ID=domain), capture_output=True, text=True, timeout=60)
        assert echo.returncode == 0 and "section_temperature_c: [" in echo.stdout, echo.stderr
        os.kill(pids["hierarchical_lower"], 9)
        out, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 1
    assert "node 'hierarchical_lower' exited with code -9 (killed by SIGKILL)" in err
    assert alive(pids) == []


def test_interrupt_stops_every_node_and_exits_130(tmp_path: Path) -> None:
    process = start_graph("--controller", "rule_based", "--mode", "realtime")
    try:
        seen = read_until_ready(process)
        process.send_signal(2)
        process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130
    assert alive(_pids(seen)) == []


@pytest.mark.pure
@pytest.mark.slow  # a node process (it prints its help before rclpy.init)
def test_node_help_lists_every_parameter_with_its_unit_and_exits_0() -> None:
    from ev_climate_ros.nodes.plant_node import PlantParameters

    result = subprocess.run([sys.executable, "-m", "ev_climate_ros.nodes.plant_node", "--help"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    for name in PlantParameters.model_fields:
        assert f"  {name} (default " in result.stdout
    assert "realtime mode: simulated seconds per wall second [-]" in result.stdout
    assert "wall time to wait for a step's commands [s]" in result.stdout


def test_parameter_services_are_opt_in(ros_context, domain_id: int) -> None:
    from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from ev_climate_ros.isolation import isolated_environ

    env = isolated_environ(domain_id)
    plant = subprocess.Popen([sys.executable, "-m", "ev_climate_ros.nodes.plant_node", "--parameter-services",
                              "--ros-args", "-p", "mode:=realtime"], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    node = Node("parameter_client", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        get = node.create_client(GetParameters, "/plant/get_parameters")
        assert get.wait_for_service(timeout_sec=60)
        future = get.call_async(GetParameters.Request(names=["mode"]))
        executor.spin_until_future_complete(future, timeout_sec=30)
        assert future.result().values[0].string_value == "realtime"
        put = node.create_client(SetParameters, "/plant/set_parameters")
        assert put.wait_for_service(timeout_sec=30)
        change = ParameterMsg(name="mode", value=ParameterValue(type=4, string_value="lockstep"))
        future = put.call_async(SetParameters.Request(parameters=[change]))
        executor.spin_until_future_complete(future, timeout_sec=30)
        assert not future.result().results[0].successful
    finally:
        plant.terminate()
        plant.wait(30)
        executor.shutdown()
        node.destroy_node()
