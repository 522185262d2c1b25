"""Fault injection into the real plant node (rclpy + Fast DDS, no mocks).

Each test runs a PlantNode and a scripted test controller in one in-process executor on the
test's own context (leased domain id, localhost-only) and injects one kind of fault: bad
commands, a silent or half-silent controller, traffic from another run, bad parameters, and
real-time pacing without any controller.
"""
from __future__ import annotations

import math
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ev_climate_msgs.msg import CabinState, CoolantFlowCommand, CoolantState, SectionAirflowCommand
from ev_climate_plant.limits import nominal_airflow
from ev_climate_plant.loading import load_scenario, load_vehicle_params
from ev_climate_ros.nodes.plant_node import PlantNode
from ev_climate_ros.conversions import to_seconds, to_time
from ev_climate_ros.isolation import isolated_context, isolated_environ, lease_domain_id
from ev_climate_ros.qos import COMMAND_QOS, DIAGNOSTICS_QOS, STATE_QOS
from ev_climate_ros.runtime import READY_KEY
from ev_climate_ros.topics import TOPICS

from ev_climate_testing.executors import spinning
from ev_climate_testing.scenario_files import write_scenario

# The test controller's normal commands: inside every limit and unlike the safe default.
GOOD_COOLANT = [0.10, 0.25]                # [kg/s] battery, cabin branch
GOOD_AIRFLOW = [0.02, 0.02, 0.03, 0.03]    # [kg/s] sections 1..4, sums to the 0.10 kg/s blower
SAFE_COOLANT = [0.05, 0.15]                # the plant's documented safe default [kg/s]
# blower flow x the nominal split derived from the default vehicle (ev_climate_plant.air_distribution)
SAFE_AIRFLOW = nominal_airflow(load_vehicle_params(), load_scenario()).tolist()
FAST_TIMEOUT_S = 0.05                      # lockstep wait for commands [wall s]


class Command(NamedTuple):
    """One command the test controller sends: ``kind`` 'coolant' | 'airflow', stamped ``stamp_s``."""

    kind: str
    values: list[float]
    stamp_s: float


Script = Callable[[float], list[Command]]


def good(t_s: float, kinds: tuple[str, ...] = ("coolant", "airflow")) -> list[Command]:
    """The normal answer to the state of step ``t_s``."""
    values = {"coolant": GOOD_COOLANT, "airflow": GOOD_AIRFLOW}
    return [Command(kind, values[kind], t_s) for kind in kinds]


class ScriptedController(Node):
    """Answers each /plant/cabin state with what ``script(t)`` says; records what the plant publishes."""

    def __init__(self, context: Context, script: Script, name: str = "test_controller") -> None:
        super().__init__(name, context=context)
        self.script = script
        self.pub = {"coolant": self.create_publisher(CoolantFlowCommand, TOPICS["coolant_cmd"], COMMAND_QOS),
                    "airflow": self.create_publisher(SectionAirflowCommand, TOPICS["airflow_cmd"], COMMAND_QOS)}
        self.cabin: dict[float, CabinState] = {}
        self.coolant: dict[float, CoolantState] = {}
        self.diagnostics: list[DiagnosticArray] = []
        self.create_subscription(CabinState, TOPICS["cabin"], self._on_cabin, STATE_QOS)
        self.create_subscription(CoolantState, TOPICS["coolant"],
                                 lambda m: self.coolant.__setitem__(to_seconds(m.header.stamp), m), STATE_QOS)
        self.create_subscription(DiagnosticArray, TOPICS["diagnostics"], self.diagnostics.append, DIAGNOSTICS_QOS)

    def _on_cabin(self, msg: CabinState) -> None:
        t_s = to_seconds(msg.header.stamp)
        self.cabin[t_s] = msg
        for command in self.script(t_s):
            self.send(command)

    def send(self, command: Command) -> None:
        """Publish one command as the real controllers do (header stamp = the answered step)."""
        if command.kind == "coolant":
            battery, cabin = (float(v) for v in command.values)
            msg = CoolantFlowCommand(battery_flow_kg_s=battery, cabin_flow_kg_s=cabin)
        else:
            msg = SectionAirflowCommand(airflow_kg_s=[float(v) for v in command.values])
        msg.header.stamp = to_time(command.stamp_s)
        self.pub[command.kind].publish(msg)

    def last_counters(self) -> DiagnosticStatus:
        """The plant's last counters status received on /diagnostics.

        The plant also announces its readiness there (a status carrying READY_KEY, repeated on a
        wall-clock timer for late joiners), so the last message received may be a readiness repeat.
        """
        counters = [status for array in self.diagnostics for status in array.status
                    if all(kv.key != READY_KEY for kv in status.values)]
        assert counters, "no counters status on /diagnostics"
        return counters[-1]

    def applied(self, t_s: float) -> list[float]:
        """Input [coolant 2, airflow 4] the plant applied during the step that ended at ``t_s``."""
        coolant, cabin = self.coolant[t_s], self.cabin[t_s]
        return [coolant.battery_flow_kg_s, coolant.cabin_flow_kg_s, *cabin.section_airflow_kg_s]


def make_plant(context: Context, scenario: Path, **params) -> PlantNode:
    """A plant node on ``context`` with the given parameter overrides."""
    overrides = [Parameter(name, value=value) for name, value in {"scenario_file": str(scenario), **params}.items()]
    return PlantNode(context=context, parameter_overrides=overrides)


def spin_until_finished(executors: list[SingleThreadedExecutor], plant: PlantNode, timeout_s: float = 20.0) -> None:
    """Spin until ``plant`` finishes its scenario, then deliver the last step's messages."""
    deadline = time.monotonic() + timeout_s
    while not plant.finished and time.monotonic() < deadline:
        for executor in executors:
            executor.spin_once(timeout_sec=0.005)
    assert plant.finished, f"plant stuck at t = {plant.sim.t_s} s: {plant.counters}"
    for _ in range(20):
        for executor in executors:
            executor.spin_once(timeout_sec=0.005)


def run_lockstep(context: Context, scenario: Path, script: Script, **params) -> tuple[PlantNode, ScriptedController]:
    """One lockstep run of ``scenario`` against ``script``; returns the (destroyed) plant and controller."""
    plant = make_plant(context, scenario, wait_for_subscribers=1, **params)
    controller = ScriptedController(context, script)
    with spinning(context, plant, controller) as executor:
        spin_until_finished([executor], plant)
    return plant, controller


def diagnostic_values(status: DiagnosticStatus) -> dict[str, int]:
    """The counters a DiagnosticStatus carries as key/values."""
    return {kv.key: int(kv.value) for kv in status.values}


def assert_all_finite(plant: PlantNode, controller: ScriptedController) -> None:
    """No state the plant published or holds has become NaN/Inf."""
    assert np.all(np.isfinite(plant.sim.x))
    for t_s, cabin in controller.cabin.items():
        coolant = controller.coolant[t_s]
        values = [*cabin.section_temperature_c, cabin.body_temperature_c, cabin.heated_air_temperature_c,
                  coolant.tc1_c, coolant.tc2_c, coolant.tc3_c, coolant.tc4_c]
        assert all(math.isfinite(v) for v in values), t_s


# ---------------------------------------------------------------------------- 1. bad commands
BAD_COMMANDS: dict[float, list[Command]] = {
    # non-finite: only the other kind is good that step, so the bad one's kind must be held
    3.0: [Command("coolant", [math.nan, 0.2], 3.0), *good(3.0, ("airflow",))],
    5.0: [Command("coolant", [0.1, math.inf], 5.0), *good(5.0, ("airflow",))],
    7.0: [Command("airflow", [0.02, math.nan, 0.03, 0.03], 7.0), *good(7.0, ("coolant",))],
    9.0: [Command("airflow", [-math.inf, 0.02, 0.03, 0.03], 9.0), *good(9.0, ("coolant",))],
    # out of range: accepted and clamped to the physical limits
    11.0: [Command("coolant", [-0.1, 0.2], 11.0), *good(11.0, ("airflow",))],
    13.0: [Command("coolant", [1e6, 1e6], 13.0), *good(13.0, ("airflow",))],
    15.0: [Command("airflow", [1.0, 1.0, 1.0, 1.0], 15.0), *good(15.0, ("coolant",))],
    17.0: [Command("airflow", [-0.5, 0.02, 0.03, 0.03], 17.0), *good(17.0, ("coolant",))],
    # stale: answers step 18 although step 19 is running (finite, visibly different values)
    19.0: [Command("coolant", [0.29, 0.01], 18.0), Command("airflow", [0.0, 0.0, 0.05, 0.05], 18.0), *good(19.0)],
}
# Applied input of the step starting at t [coolant 2, airflow 4] after clamping (branch max 0.3,
# pump max 0.4 kg/s scaled; section max 0.06, blower 0.10 kg/s scaled).
CLAMPED = {11.0: [0.0, 0.2, *GOOD_AIRFLOW], 13.0: [0.2, 0.2, *GOOD_AIRFLOW],
           15.0: [*GOOD_COOLANT, 0.025, 0.025, 0.025, 0.025], 17.0: [*GOOD_COOLANT, 0.0, 0.02, 0.03, 0.03]}


def bad_command_script(t_s: float) -> list[Command]:
    """Normal answers, except the faults of BAD_COMMANDS."""
    return BAD_COMMANDS.get(t_s, good(t_s))


def test_bad_commands_are_rejected_clamped_and_counted(ros_context, tmp_path) -> None:
    scenario = write_scenario(tmp_path / "s.yaml", duration_s=22.0, door_at_s=None)
    plant, controller = run_lockstep(ros_context, scenario, bad_command_script, command_timeout_s=0.15)

    expected = {"rejected_nonfinite": 4, "rejected_stale": 2, "clamped_steps": 4,
                "command_timeouts": 4, "safe_default_steps": 0, "steps": 22}
    assert plant.counters == expected
    assert_all_finite(plant, controller)
    # a rejected non-finite command is never applied: its kind keeps the last good command
    for t_s in (3.0, 5.0, 7.0, 9.0):
        assert controller.applied(t_s + 1) == pytest.approx(GOOD_COOLANT + GOOD_AIRFLOW)
    for t_s, applied in CLAMPED.items():
        assert controller.applied(t_s + 1) == pytest.approx(applied)
    assert controller.applied(20.0) == pytest.approx(GOOD_COOLANT + GOOD_AIRFLOW)  # not the stale one
    # the same counters reach /diagnostics, with a warning level
    final = controller.last_counters()
    assert final.message == "finished" and final.level == DiagnosticStatus.WARN
    assert diagnostic_values(final) == expected


# ---------------------------------------------------------------------------- 2./3. silence
def silent_between(start_s: float, end_s: float) -> Script:
    """Normal answers except during [start_s, end_s): nothing at all."""
    return lambda t_s: [] if start_s <= t_s < end_s else good(t_s)


def test_silent_controller_gets_hold_then_safe_default_then_control_back(ros_context, tmp_path) -> None:
    scenario = write_scenario(tmp_path / "s.yaml", duration_s=16.0, door_at_s=None)
    plant, controller = run_lockstep(ros_context, scenario, silent_between(5.0, 12.0),
                                     command_timeout_s=FAST_TIMEOUT_S, silence_timeout_s=3.0)

    # steps 5..11 time out; last good answer at t = 4, so steps 5..7 hold it (5 - 4 <= 3 s)
    # and steps 8..11 get the safe default; step 12 is answered again
    assert plant.counters["command_timeouts"] == 7
    assert plant.counters["safe_default_steps"] == 4
    assert plant.counters["steps"] == 16 and plant.counters["rejected_stale"] == 0
    assert list(plant.safe_coolant) == SAFE_COOLANT and list(plant.safe_airflow) == pytest.approx(SAFE_AIRFLOW)
    for step_start in range(16):
        expected = SAFE_COOLANT + SAFE_AIRFLOW if 8 <= step_start <= 11 else GOOD_COOLANT + GOOD_AIRFLOW
        assert controller.applied(step_start + 1.0) == pytest.approx(expected), step_start
    assert diagnostic_values(controller.last_counters())["safe_default_steps"] == 4


@pytest.mark.parametrize("answered", ["coolant", "airflow"])
def test_half_silent_controller_gets_hold_then_safe_value_for_the_missing_command(
        ros_context, tmp_path, answered: str) -> None:
    scenario = write_scenario(tmp_path / "s.yaml", duration_s=10.0, door_at_s=None)
    plant, controller = run_lockstep(
        ros_context, scenario, lambda t_s: good(t_s) if t_s < 3.0 else good(t_s, (answered,)),
        command_timeout_s=FAST_TIMEOUT_S, silence_timeout_s=3.0)

    assert plant.finished and plant.counters["steps"] == 10
    assert plant.counters["command_timeouts"] == 7          # steps 3..9 wait for the missing kind
    assert plant.counters["safe_default_steps"] == 4        # last answer at t = 2: safe from step 6
    for step_start in range(10):
        applied = controller.applied(step_start + 1.0)
        coolant, airflow = applied[:2], applied[2:]
        missing_is_safe = step_start >= 6
        expected_coolant = SAFE_COOLANT if answered == "airflow" and missing_is_safe else GOOD_COOLANT
        expected_airflow = SAFE_AIRFLOW if answered == "coolant" and missing_is_safe else GOOD_AIRFLOW
        assert coolant == pytest.approx(expected_coolant), step_start
        assert airflow == pytest.approx(expected_airflow), step_start


# ---------------------------------------------------------------------------- 4. isolation
class Jammer(Node):
    """Floods /control/coolant_flows with absurd commands (NaN and huge, stamped far ahead)."""

    def __init__(self, context: Context) -> None:
        super().__init__("jammer", context=context)
        self.pub = self.create_publisher(CoolantFlowCommand, TOPICS["coolant_cmd"], COMMAND_QOS)
        self.create_timer(0.02, self._jam)

    def _jam(self) -> None:
        # A far-future stamp is never stale, so a leaked command would be taken by any plant.
        for values in ((math.nan, 0.1), (1e6, -1e6)):
            msg = CoolantFlowCommand(battery_flow_kg_s=values[0], cabin_flow_kg_s=values[1])
            msg.header.stamp = to_time(1e5)
            self.pub.publish(msg)


def test_runs_on_two_leased_domains_do_not_cross_talk(ros_context, tmp_path) -> None:
    scenario = write_scenario(tmp_path / "s.yaml", duration_s=10.0, door_at_s=None)
    with isolated_context() as context_b:
        assert ros_context.get_domain_id() != context_b.get_domain_id()
        plant_a = make_plant(ros_context, scenario, wait_for_subscribers=1)
        controller_a = ScriptedController(ros_context, good)
        plant_b = make_plant(context_b, scenario, command_timeout_s=FAST_TIMEOUT_S)
        jammer = Jammer(context_b)
        with spinning(ros_context, plant_a, controller_a) as exec_a, \
                spinning(context_b, plant_b, jammer) as exec_b:
            spin_until_finished([exec_a, exec_b], plant_a)
            counters_b = dict(plant_b.counters)

    assert counters_b["rejected_nonfinite"] > 0             # the jammer is live in its own run
    assert plant_a.counters["rejected_nonfinite"] == 0 and plant_a.counters["clamped_steps"] == 0
    assert plant_a.counters["command_timeouts"] == 0 and plant_a.counters["steps"] == 10
    for t_s in range(1, 11):
        assert controller_a.applied(float(t_s)) == pytest.approx(GOOD_COOLANT + GOOD_AIRFLOW)


# ---------------------------------------------------------------------------- 5. bad parameters
def bad_scenario(tmp_path: Path) -> Path:
    """A scenario whose ambient temperature is out of range."""
    return write_scenario(tmp_path / "bad.yaml", ambient_temperature_c=99.0)


@pytest.mark.parametrize(("args", "field"), [
    (["-p", "mode:=bogus"], "mode"),
    (["-p", "scenario_file:={bad}"], "ambient_temperature_c"),
    (["-p", "scenario_file:={missing}"], "file not found"),
    (["-p", "real_time_factor:=0", "-p", "mode:=realtime"], "real_time_factor"),
    (["-p", "command_timeout_s:=-1.0"], "command_timeout_s"),
    (["-p", "expect_coolant_command:=maybe"], "expect_coolant_command"),
    (["-p", f"wait_for_topics:=['{TOPICS['cabin']}']"], "wait_for_topics"),  # no ':count'
    (["-p", "startup_grace_s:=.nan"], "startup_grace_s"),
])
def test_bad_parameters_exit_2_with_one_line_error(tmp_path, args: list[str], field: str) -> None:
    paths = {"bad": bad_scenario(tmp_path), "missing": tmp_path / "missing.yaml"}
    lease = lease_domain_id()
    try:
        result = subprocess.run(
            [sys.executable, "-m", "ev_climate_ros.nodes.plant_node", "--ros-args", *[a.format(**paths) for a in args]],
            env=isolated_environ(lease.domain_id), capture_output=True, text=True, timeout=30)
    finally:
        lease.release()
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("plant_node: ") and field in lines[0], result.stderr
    assert "Traceback" not in result.stderr


# ---------------------------------------------------------------------------- 6. real time
def test_realtime_mode_is_paced_and_steps_without_controller(ros_context, tmp_path) -> None:
    scenario = write_scenario(tmp_path / "s.yaml", duration_s=10.0, door_at_s=None)
    # an integer factor, as typed on a command line (`real_time_factor:=50`)
    plant = make_plant(ros_context, scenario, mode="realtime", real_time_factor=50)
    with spinning(ros_context, plant) as executor:
        start = time.monotonic()
        while not plant.finished and time.monotonic() - start < 10.0:
            executor.spin_once(timeout_sec=0.005)
        wall_s = time.monotonic() - start

    # paced: 10 ticks of 0.02 s cannot come sooner (later, under load, is no fault of pacing)
    assert wall_s > 0.1, f"10 s at 50x took {wall_s:.3f} s of wall time"
    assert plant.counters["steps"] == 10 and plant.counters["command_timeouts"] == 0
    assert plant.counters["safe_default_steps"] == 10       # nobody ever commanded: safe default
    assert list(plant.sim.u) == pytest.approx(SAFE_COOLANT + SAFE_AIRFLOW)
    assert plant.sim.t_s == pytest.approx(10.0) and np.all(np.isfinite(plant.sim.x))
