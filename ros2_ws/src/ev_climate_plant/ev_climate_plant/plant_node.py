"""ROS 2 node around PlantSimulator: owns simulated time, publishes the plant, applies commands.

Lockstep mode (default): the state of step k is published; the plant advances once the coolant
and airflow commands stamped with step k's time have arrived, or after ``command_timeout_s``
of wall time with the last good command held. Deterministic and as fast as the controllers.
Real-time mode: a wall-clock timer advances the plant every ``step_s / real_time_factor``.

Commands: non-finite or stale (stamped before the current step) ones are rejected and counted,
never integrated; out-of-range values are clamped to the physical limits by the simulator. If no
good command came for ``silence_timeout_s`` of simulated time, a safe default is applied
(documented in README "Failure behaviour") until control resumes.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from ev_climate_msgs.msg import (
    BatteryState, CabinState, CoolantFlowCommand, CoolantState, DoorEvent, SectionAirflowCommand,
    VehicleState,
)

from .config import ConfigError, load_scenario, load_vehicle_params
from .node_main import declare_parameters, run_node
from .ros_lean import lean_node_kwargs, lean_publisher, lean_subscription
from .ros_messages import all_finite, plant_messages, stamp_ns, to_time
from .simulator import PlantSimulator

STATE_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
# Late joiners (a controller or recorder started after a door opened) still get the door history.
DOOR_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
COMMAND_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)

TOPICS = {
    "cabin": "/plant/cabin", "coolant": "/plant/coolant", "battery": "/plant/battery",
    "vehicle": "/plant/vehicle", "door": "/plant/door",
    "coolant_cmd": "/control/coolant_flows", "airflow_cmd": "/control/section_airflows",
}

# name: (default, description with unit). Float ones also take an integer (``real_time_factor:=50``).
PARAMETERS: dict[str, tuple[object, str]] = {
    "scenario_file": ("", "scenario YAML file; '' = the packaged case study"),
    "vehicle_file": ("", "vehicle parameter YAML file; '' = the packaged Kona-EV-like vehicle"),
    "mode": ("lockstep", "lockstep | realtime"),
    "real_time_factor": (1.0, "realtime mode: simulated seconds per wall second [-], > 0"),
    "command_timeout_s": (2.0, "lockstep: wall time to wait for a step's commands [s], > 0"),
    "silence_timeout_s": (10.0, "simulated time to hold the last command before the safe default [s], >= 0"),
    "expect_coolant_command": (True, "lockstep: a step waits for a coolant command"),
    "expect_airflow_command": (True, "lockstep: a step waits for an airflow command"),
    "safe_battery_flow_kg_s": (0.05, "safe default coolant flow to the battery branch [kg/s], >= 0"),
    "safe_cabin_flow_kg_s": (0.15, "safe default coolant flow to the cabin branch [kg/s], >= 0"),
    "wait_for_subscribers": (0, "start once /plant/cabin has this many subscribers [-]"),
    "wait_for_topics": ([""], "... and each 'topic:count' listed (e.g. a recorder on the command topics)"),
    "startup_timeout_s": (30.0, "... or start after this much wall time [s], >= 0"),
    # Counts seen here do not mean that every other pair (controller -> recorder) has matched.
    "startup_grace_s": (0.5, "once the listeners are there, wait this much wall time before step 0 [s], >= 0"),
    "exit_when_done": (False, "end the process when the scenario is done"),
}


class PlantNode(Node):
    """The simulated vehicle on the ROS graph."""

    def __init__(self, node_name: str = "plant", **kwargs) -> None:
        super().__init__(node_name, **lean_node_kwargs(kwargs))
        declare_parameters(self, PARAMETERS)
        get = lambda name: self.get_parameter(name).value  # noqa: E731
        scenario = load_scenario(get("scenario_file") or None)
        vehicle = load_vehicle_params(get("vehicle_file") or None)
        self.sim = PlantSimulator(vehicle, scenario)
        self.mode: str = get("mode")
        if self.mode not in ("lockstep", "realtime"):
            raise ConfigError("parameters", "mode", f"'{self.mode}' is not a mode", "lockstep | realtime")
        real_time_factor = self._number("real_time_factor", positive=True)
        self.command_timeout_s = self._number("command_timeout_s", positive=True)
        self.silence_timeout_s = self._number("silence_timeout_s")
        self.expected = {"coolant": bool(get("expect_coolant_command")), "airflow": bool(get("expect_airflow_command"))}
        self.safe_coolant = np.array([self._number("safe_battery_flow_kg_s"), self._number("safe_cabin_flow_kg_s")])
        self.safe_airflow = self.sim.nominal_input(0.0, 0.0)[2:6]
        self.exit_when_done = bool(get("exit_when_done"))

        self.pub = {
            "clock": lean_publisher(self, Clock, "/clock", 10),
            "cabin": lean_publisher(self, CabinState, TOPICS["cabin"], STATE_QOS),
            "coolant": lean_publisher(self, CoolantState, TOPICS["coolant"], STATE_QOS),
            "battery": lean_publisher(self, BatteryState, TOPICS["battery"], STATE_QOS),
            "vehicle": lean_publisher(self, VehicleState, TOPICS["vehicle"], STATE_QOS),
            "door": lean_publisher(self, DoorEvent, TOPICS["door"], DOOR_QOS),
            "diagnostics": lean_publisher(self, DiagnosticArray, "/diagnostics", 10),
        }
        lean_subscription(self, CoolantFlowCommand, TOPICS["coolant_cmd"], self._on_coolant, COMMAND_QOS)
        lean_subscription(self, SectionAirflowCommand, TOPICS["airflow_cmd"], self._on_airflow, COMMAND_QOS)

        # Last good command of each kind and the simulated time it answered [s].
        self.held = {"coolant": (self.safe_coolant.copy(), -np.inf), "airflow": (self.safe_airflow.copy(), -np.inf)}
        self.pending: dict[str, np.ndarray] = {}
        self.counters = {"rejected_nonfinite": 0, "rejected_stale": 0, "clamped_steps": 0,
                         "command_timeouts": 0, "safe_default_steps": 0, "steps": 0}
        self.started = False
        self.finished = False
        self._published_wall = 0.0
        self._door_state = self.sim.door_open_at(0.0)
        self._doors_announced = 0
        self._startup_wall = time.monotonic()
        self._wait_for = {TOPICS["cabin"]: int(get("wait_for_subscribers"))}
        for item in get("wait_for_topics"):
            if item:
                topic, _, count = item.rpartition(":")
                if not count.isdigit():
                    raise ConfigError("parameters", "wait_for_topics", f"'{item}' has no count", "'topic:count'")
                self._wait_for[topic] = int(count)
        self._startup_timeout_s = self._number("startup_timeout_s")
        self._startup_grace_s = self._number("startup_grace_s")
        self._listeners_since: float | None = None  # wall time the expected listeners were first all there
        if self.mode == "lockstep":
            self.create_timer(0.002, self._lockstep_watchdog)
        else:
            self.create_timer(self.sim.step_s / real_time_factor, self._realtime_tick)

    def _number(self, name: str, positive: bool = False) -> float:
        """A float parameter that must be finite and >= 0 (> 0 with ``positive``)."""
        value = self.get_parameter(name).value
        number = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan
        if not math.isfinite(number) or number < 0 or (positive and number == 0):
            allowed = "a finite number > 0" if positive else "a finite number >= 0"
            raise ConfigError("parameters", name, f"{value!r} is not allowed", allowed)
        return number

    # ------------------------------------------------------------------ commands in
    def _accept(self, kind: str, stamp, values: list[float]) -> None:
        if not all_finite(*values):
            self.counters["rejected_nonfinite"] += 1
            self.get_logger().warning(f"rejected non-finite {kind} command {values}")
            return
        t_ns = stamp_ns(stamp)
        if t_ns < round(self.sim.t_s * 1e9):  # answers a step that is already over
            self.counters["rejected_stale"] += 1
            return
        self.held[kind] = (np.asarray(values, dtype=float), self.sim.t_s)
        self.pending[kind] = self.held[kind][0]
        if self.mode == "lockstep" and self.started and not self.finished and self._step_complete():
            self._advance()

    def _on_coolant(self, msg: CoolantFlowCommand) -> None:
        self._accept("coolant", msg.header.stamp, [msg.battery_flow_kg_s, msg.cabin_flow_kg_s])

    def _on_airflow(self, msg: SectionAirflowCommand) -> None:
        self._accept("airflow", msg.header.stamp, list(msg.airflow_kg_s))

    def _step_complete(self) -> bool:
        return all(kind in self.pending for kind, wanted in self.expected.items() if wanted)

    # ------------------------------------------------------------------ stepping
    def _command(self) -> np.ndarray:
        """Input for this step: the held commands, or the safe default after a long silence."""
        parts = []
        silent = False
        for kind, safe in (("coolant", self.safe_coolant), ("airflow", self.safe_airflow)):
            values, t_answered = self.held[kind]
            if self.sim.t_s - t_answered > self.silence_timeout_s:
                values, silent = safe, True
            parts.append(values)
        if silent:
            self.counters["safe_default_steps"] += 1
        return np.concatenate(parts)

    def _advance(self) -> None:
        self.sim.step(self._command())
        self.counters["steps"] += 1
        if self.sim.last_clamped:
            self.counters["clamped_steps"] += 1
        self.pending.clear()
        self._publish_step()
        if self.sim.done:
            self._finish()

    def _publish_step(self) -> None:
        cabin, coolant, battery, vehicle = plant_messages(self.sim)
        self.pub["clock"].publish(Clock(clock=cabin.header.stamp))
        self._publish_door_changes()
        for name, msg in (("cabin", cabin), ("coolant", coolant), ("battery", battery), ("vehicle", vehicle)):
            self.pub[name].publish(msg)
        self._published_wall = time.monotonic()
        if self.counters["steps"] % 60 == 0:
            self._publish_diagnostics()

    def _publish_door_changes(self) -> None:
        """One DoorEvent per opening and per closing, stamped with the event's own time."""
        events = sorted(self.sim.scenario.door_events, key=lambda e: e.time_s)
        changes = [(e.time_s, e, True) for e in events] + [(e.time_s + e.duration_s, e, False) for e in events]
        changes.sort(key=lambda c: c[0])
        while self._doors_announced < len(changes) and changes[self._doors_announced][0] <= self.sim.t_s + 1e-9:
            t_change, event, is_open = changes[self._doors_announced]
            msg = DoorEvent(section=event.section, open=is_open,
                            passengers_boarding=0 if is_open else event.passengers_boarding,
                            occupants=list(self.sim.occupants_at(t_change)))
            msg.header.stamp = to_time(t_change)
            msg.header.frame_id = "ev"
            self.pub["door"].publish(msg)
            self._doors_announced += 1

    def _publish_diagnostics(self) -> None:
        level = DiagnosticStatus.OK
        if self.counters["safe_default_steps"] or self.counters["rejected_nonfinite"]:
            level = DiagnosticStatus.WARN
        status = DiagnosticStatus(level=level, name="plant", hardware_id="ev_climate_plant",
                                  message="finished" if self.finished else "running",
                                  values=[KeyValue(key=k, value=str(v)) for k, v in self.counters.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = to_time(self.sim.t_s)
        self.pub["diagnostics"].publish(array)

    def _finish(self) -> None:
        self.finished = True
        self._publish_diagnostics()
        self.get_logger().info(f"scenario done at t = {self.sim.t_s:.0f} s: {self.counters}")

    # ------------------------------------------------------------------ timers
    def _readers(self, topic: str) -> int:
        """Readers of ``topic``: matched to our own publisher where we publish it (the writer's
        view is what delivery needs), else the graph's subscription count."""
        own = next((pub for pub in self.pub.values() if pub.topic_name == topic), None)
        return own.get_subscription_count() if own is not None else self.count_subscribers(topic)

    def _ready_to_start(self) -> bool:
        now = time.monotonic()
        if self._listeners_since is None and all(self._readers(t) >= n for t, n in self._wait_for.items()):
            self._listeners_since = now
        if self._listeners_since is not None and now - self._listeners_since >= self._startup_grace_s:
            return True
        return now - self._startup_wall > self._startup_timeout_s

    def _start_if_ready(self) -> bool:
        if not self.started and self._ready_to_start():
            self.started = True
            self._publish_step()
        return self.started

    def _lockstep_watchdog(self) -> None:
        if self.finished or not self._start_if_ready():
            return
        if time.monotonic() - self._published_wall > self.command_timeout_s:
            self.counters["command_timeouts"] += 1
            self._advance()

    def _realtime_tick(self) -> None:
        if self.finished or not self._start_if_ready():
            return
        self._advance()


def main(args: list[str] | None = None) -> int:
    """Entry point: ``plant_node --ros-args -p scenario_file:=FILE ...``."""
    # The linger lets reliable deliveries of the last step complete before the process ends.
    return run_node("plant_node", PlantNode, args, done=lambda n: n.finished and n.exit_when_done, linger_s=0.5)


if __name__ == "__main__":
    sys.exit(main())
