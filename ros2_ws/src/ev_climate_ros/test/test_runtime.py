"""Node parameters declared from a pydantic model and validated in one path; ``run_node`` exit
codes; the readiness gate on a simulated wall clock."""
from __future__ import annotations

import subprocess
import sys
import textwrap
from typing import Annotated, Literal

import pytest
from pydantic import BaseModel
from rclpy.node import Node
from rclpy.parameter import Parameter

from ev_climate_plant.validation import ConfigError, Expected, documented
from ev_climate_ros.isolation import isolated_environ, lease_domain_id
from ev_climate_ros.runtime import NODE_PARAMETERS_CONFIG, ReadinessGate, declare_parameters


class Gains(BaseModel):
    """A node's parameters, as every node of the graph writes them."""

    model_config = NODE_PARAMETERS_CONFIG

    gain: float = documented("proportional gain [1/s]", 0.5, gt=0, le=2)
    retries: int = documented("attempts before giving up [-]", 3, ge=1)
    style: Annotated[Literal["calm", "eager"], Expected("calm | eager")] = documented("how to act", "calm")
    verbose: bool = documented("log every step", False)


def node_with(context, **overrides) -> Node:
    return Node("gains", context=context, start_parameter_services=False,
                parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def test_defaults_and_overrides_are_declared_and_typed(ros_context) -> None:
    node = node_with(ros_context, gain=2, verbose=True)  # an integer for a float, as typed on a command line
    try:
        params = declare_parameters(node, Gains)
        assert params == Gains(gain=2.0, retries=3, style="calm", verbose=True)
        assert isinstance(params.gain, float)
        assert node.get_parameter("retries").value == 3
        description = node.describe_parameter("gain").description
        assert description == "proportional gain [1/s]; a finite number in (0, 2]"
    finally:
        node.destroy_node()


@pytest.mark.parametrize(("overrides", "message"), [
    ({"gain": 0.0}, "parameters: gain: Input should be greater than 0 (got 0.0) (expected a finite number in (0, 2])"),
    ({"gain": 2.5}, "parameters: gain: Input should be less than or equal to 2 (got 2.5) "
                    "(expected a finite number in (0, 2])"),
    ({"gain": float("nan")}, "parameters: gain: nan is not a finite number (expected a finite number in (0, 2])"),
    ({"gain": True}, "parameters: gain: Input should be a valid number (got True) (expected a finite number in (0, 2])"),
    ({"retries": 0}, "parameters: retries: Input should be greater than or equal to 1 (got 0) "
                     "(expected an integer >= 1)"),
    ({"style": "wild"}, "parameters: style: Input should be 'calm' or 'eager' (got 'wild') (expected calm | eager)"),
])
def test_a_bad_value_is_one_line_naming_the_parameter_and_the_range(ros_context, overrides, message) -> None:
    node = node_with(ros_context, **overrides)
    try:
        with pytest.raises(ConfigError) as caught:
            declare_parameters(node, Gains)
    finally:
        node.destroy_node()
    assert str(caught.value) == message


def test_an_override_of_the_wrong_type_names_the_parameter(ros_context) -> None:
    node = node_with(ros_context, verbose="maybe")
    try:
        with pytest.raises(ConfigError) as caught:
            declare_parameters(node, Gains)
    finally:
        node.destroy_node()
    text = str(caught.value)
    assert text.startswith("parameters: verbose: ") and text.endswith("(expected a boolean)") and "\n" not in text


NODE_PROCESS = textwrap.dedent('''
    import sys
    from pydantic import BaseModel
    from rclpy.node import Node
    from ev_climate_plant.validation import documented
    from ev_climate_ros.runtime import NODE_PARAMETERS_CONFIG, declare_parameters, run_node

    class Limits(BaseModel):
        model_config = NODE_PARAMETERS_CONFIG
        timeout_s: float = documented("wall time to wait [s]", 1.0, gt=0)

    class LimitedNode(Node):
        def __init__(self):
            super().__init__("limited")
            self.params = declare_parameters(self, Limits)

    sys.exit(run_node("limited_node", LimitedNode, done=lambda node: True))
''')


@pytest.mark.integration
@pytest.mark.parametrize(("value", "code", "stderr"), [
    ("-1", 2, "limited_node: parameters: timeout_s: Input should be greater than 0 (got -1) "
              "(expected a finite number > 0)\n"),
    ("0.5", 0, ""),
])
def test_run_node_exits_2_with_the_one_line_error(value: str, code: int, stderr: str) -> None:
    lease = lease_domain_id()
    try:
        result = subprocess.run([sys.executable, "-c", NODE_PROCESS, "--ros-args", "-p", f"timeout_s:={value}"],
                                env=isolated_environ(lease.domain_id), capture_output=True, text=True, timeout=60)
    finally:
        lease.release()
    assert (result.returncode, result.stderr) == (code, stderr)


class FakeClock:
    """A wall clock the test advances by hand [s]."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_readiness_gate_waits_the_grace_after_the_first_match_and_remembers_it() -> None:
    clock, readers = FakeClock(), {"matched": False}
    gate = ReadinessGate(lambda: readers["matched"], timeout_s=30.0, grace_s=0.5, clock=clock)
    assert not gate.is_open()
    clock.now += 1.0
    readers["matched"] = True
    assert not gate.is_open() and gate.matched_since == 101.0
    readers["matched"] = False                  # a reader going away does not restart the grace
    clock.now += 0.5
    assert gate.is_open()


def test_readiness_gate_opens_after_the_timeout_without_readers() -> None:
    clock = FakeClock()
    gate = ReadinessGate(lambda: False, timeout_s=30.0, grace_s=0.5, clock=clock)
    clock.now += 30.0
    assert not gate.is_open()
    clock.now += 1e-3
    assert gate.is_open() and gate.matched_since is None


def test_runs_get_the_project_dds_profile_unless_the_user_names_one() -> None:
    """Child processes of a run read the project's Fast DDS profile (50 ms heartbeats); a
    profile the user set in the environment is kept."""
    import xml.etree.ElementTree as ET

    from ev_climate_ros.isolation import PROFILES_ENV, dds_profiles_file

    env = isolated_environ(150, base={})
    assert env[PROFILES_ENV] == dds_profiles_file()
    ns = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    writer = ET.parse(dds_profiles_file()).getroot().find("p:data_writer", ns)
    assert writer.get("is_default_profile") == "true"
    period = writer.find("p:times/p:heartbeatPeriod", ns)
    assert (int(period.find("p:sec", ns).text), int(period.find("p:nanosec", ns).text)) == (0, 50_000_000)
    assert isolated_environ(150, base={PROFILES_ENV: "/my/profiles.xml"})[PROFILES_ENV] == "/my/profiles.xml"
