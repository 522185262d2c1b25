"""ROS 2 node around PlantSimulator: owns simulated time, publishes the plant, applies commands.

Lockstep mode (default): the state of step k is published; the plant advances once the coolant
and airflow commands stamped with step k's time have arrived, or after ``command_timeout_s``
of wall time with the last good command held. Deterministic and as fast as the controllers.
Real-time mode: a wall-clock timer advances the plant every ``step_s / real_time_factor``.

Commands: non-finite or stale (stamped before the current step) ones are rejected and counted,
never integrated; out-of-range values are clamped to the physical limits by the simulator. If no
good command came for ``silence_timeout_s`` of simulated time, a safe default is applied
(documented in docs/failure-behaviour.md) until control resumes.

Services (:mod:`ev_climate_ros.nodes.plant_services`): open/close a door now, change the cabin set
point (published on /plant/setpoint), pause/resume and reset; every call is recorded on /plant/events.
"""
from __future__ import annotations

import sys
import time
from typing import Annotated, Literal

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from pydantic import BaseModel, field_validator
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from ev_climate_msgs.msg import (
    BatteryState, CabinState, CoolantFlowCommand, CoolantState, DoorEvent, DoorSchedule, EnergyState, Measurements,
    SectionAirflowCommand, VehicleState,
)
from ev_climate_plant.door_schedule import announced_schedule
from ev_climate_plant.limits import nominal_airflow
from ev_climate_plant.loading import load_scenario, load_vehicle_params
from ev_climate_plant.simulator import PlantSimulator
from ev_climate_plant.validation import Expected, documented
from ev_climate_ros.conversions import (
    FRAME_ID, airflow_flows, all_finite, coolant_flows, measurements_message, published_messages, stamp_ns,
    to_time,
)
from ev_climate_ros.qos import CLOCK_QOS, COMMAND_QOS, DIAGNOSTICS_QOS, DOOR_QOS, EVENT_QOS, STATE_QOS
from ev_climate_ros.runtime import (
    NODE_PARAMETERS_CONFIG, ReadinessGate, ReadyAnnouncer, declare_parameters, publisher_without_qos_events, run_node,
    subscription_without_qos_events, without_parameter_services,
)
from ev_climate_ros.schedule_conversions import door_schedule_message
from ev_climate_ros.topics import TOPICS

from .plant_services import PlantServices


class PlantParameters(BaseModel):
    """The plant node's ROS parameters (``--ros-args -p name:=value``), with units and ranges."""

    model_config = NODE_PARAMETERS_CONFIG

    scenario_file: str = documented("scenario YAML file; '' = the packaged case study", "")
    vehicle_file: str = documented("vehicle parameter YAML file; '' = the packaged Kona-EV-like vehicle", "")
    mode: Annotated[Literal["lockstep", "realtime"], Expected("lockstep | realtime")] = documented(
        "lockstep: advance when the step's commands are in; realtime: advance on a wall-clock timer", "lockstep")
    real_time_factor: float = documented("realtime mode: simulated seconds per wall second [-]", 1.0, gt=0)
    command_timeout_s: float = documented("lockstep: wall time to wait for a step's commands [s]", 2.0, gt=0)
    silence_timeout_s: float = documented(
        "simulated time to hold the last command before the safe default [s]", 10.0, ge=0)
    expect_coolant_command: bool = documented("lockstep: a step waits for a coolant command", True)
    expect_airflow_command: bool = documented("lockstep: a step waits for an airflow command", True)
    safe_battery_flow_kg_s: float = documented("safe default coolant flow to the battery branch [kg/s]", 0.05, ge=0)
    safe_cabin_flow_kg_s: float = documented("safe default coolant flow to the cabin branch [kg/s]", 0.15, ge=0)
    wait_for_subscribers: int = documented(f"start once {TOPICS['cabin']} has this many subscribers [-]", 0, ge=0)
    # [""]: rclpy infers a parameter's type from its default, and an empty list has none.
    wait_for_topics: Annotated[list[str], Expected("'topic:count' entries")] = documented(
        "... and each 'topic:count' listed (e.g. a recorder on the command topics); '' entries are ignored", [""])
    startup_timeout_s: float = documented("... or start after this much wall time [s]", 30.0, ge=0)
    # Counts seen here do not mean that every other pair (controller -> recorder) has matched.
    startup_grace_s: float = documented(
        "once the listeners are there, wait this much wall time before step 0 [s]", 0.5, ge=0)
    exit_when_done: bool = documented("end the process when the scenario is done", False)
    # Off by default: four more entities in every wait set slow a lockstep run by a third or more.
    services: bool = documented(
        "serve /plant/set_door, /plant/set_cabin_setpoint, /plant/pause, /plant/reset "
        "(scripts/graph turns them on in realtime mode)", False)

    @field_validator("wait_for_topics")
    @classmethod
    def _counted(cls, items: list[str]) -> list[str]:
        for item in items:
            if item and not item.rpartition(":")[2].isdigit():
                raise ValueError(f"'{item}' has no count")
        return items

    def listeners(self) -> dict[str, int]:
        """Readers to wait for before step 0: topic -> count."""
        wanted = {TOPICS["cabin"]: self.wait_for_subscribers}
        for item in self.wait_for_topics:
            if item:
                topic, _, count = item.rpartition(":")
                wanted[topic] = int(count)
        return wanted


class PlantNode(Node):
    """The simulated vehicle on the ROS graph."""

    def __init__(self, node_name: str = "plant", **kwargs) -> None:
        super().__init__(node_name, **without_parameter_services(kwargs))
        params = declare_parameters(self, PlantParameters)
        scenario = load_scenario(params.scenario_file or None)
        vehicle = load_vehicle_params(params.vehicle_file or None)
        self.sim = PlantSimulator(vehicle, scenario)
        self.mode = params.mode
        self.command_timeout_s = params.command_timeout_s
        self.silence_timeout_s = params.silence_timeout_s
        self.expected = {"coolant": params.expect_coolant_command, "airflow": params.expect_airflow_command}
        self.safe_coolant = np.array([params.safe_battery_flow_kg_s, params.safe_cabin_flow_kg_s])
        self.safe_airflow = nominal_airflow(vehicle, scenario)
        self.exit_when_done = params.exit_when_done

        self.pub = {
            "clock": publisher_without_qos_events(self, Clock, TOPICS["clock"], CLOCK_QOS),
            "cabin": publisher_without_qos_events(self, CabinState, TOPICS["cabin"], STATE_QOS),
            "coolant": publisher_without_qos_events(self, CoolantState, TOPICS["coolant"], STATE_QOS),
            "battery": publisher_without_qos_events(self, BatteryState, TOPICS["battery"], STATE_QOS),
            "vehicle": publisher_without_qos_events(self, VehicleState, TOPICS["vehicle"], STATE_QOS),
            # What a car measures of the step (the only plant topic of a controller in measured mode).
            "measurements": publisher_without_qos_events(self, Measurements, TOPICS["measurements"], STATE_QOS),
            "door": publisher_without_qos_events(self, DoorEvent, TOPICS["door"], DOOR_QOS),
            "energy": publisher_without_qos_events(self, EnergyState, TOPICS["energy"], STATE_QOS),
            "diagnostics": publisher_without_qos_events(self, DiagnosticArray, TOPICS["diagnostics"], DIAGNOSTICS_QOS),
        }
        # The V2X / dispatch door schedule (scenario door events bent by door_forecast), latched once.
        schedule = announced_schedule(scenario)
        if schedule is not None:
            self.pub["door_schedule"] = publisher_without_qos_events(self, DoorSchedule, TOPICS["door_schedule"], EVENT_QOS)
            self.pub["door_schedule"].publish(door_schedule_message(schedule))
        subscription_without_qos_events(self, CoolantFlowCommand, TOPICS["coolant_cmd"], self._on_coolant, COMMAND_QOS)
        subscription_without_qos_events(self, SectionAirflowCommand, TOPICS["airflow_cmd"], self._on_airflow, COMMAND_QOS)

        # Last good command of each kind and the simulated time it answered [s].
        self.held = {"coolant": (self.safe_coolant.copy(), -np.inf), "airflow": (self.safe_airflow.copy(), -np.inf)}
        self.pending: dict[str, np.ndarray] = {}
        self.counters = {"rejected_nonfinite": 0, "rejected_stale": 0, "clamped_steps": 0,
                         "command_timeouts": 0, "safe_default_steps": 0, "steps": 0}
        self.started = False
        self.finished = False
        self._published_wall = 0.0
        self._doors_announced: set[tuple[float, int, bool]] = set()  # (time [s], section, open)
        self.paused = False
        listeners = params.listeners()
        self._ready = ReadyAnnouncer(self, "ev_climate_plant")
        self._ready.announce(False, "waiting for " + ", ".join(f"{n} readers of {t}" for t, n in listeners.items()))
        self._readiness = ReadinessGate(lambda: all(self._readers(t) >= n for t, n in listeners.items()),
                                        params.startup_timeout_s, params.startup_grace_s)
        self.plant_services = PlantServices(self) if params.services else None
        if self.mode == "lockstep":
            self.create_timer(0.002, self._lockstep_watchdog)
        else:
            self.create_timer(self.sim.step_s / params.real_time_factor, self._realtime_tick)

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
        if self.mode == "lockstep" and self.started and not self.finished and not self.paused and self._step_complete():
            self._advance()

    def _on_coolant(self, msg: CoolantFlowCommand) -> None:
        self._accept("coolant", msg.header.stamp, coolant_flows(msg))

    def _on_airflow(self, msg: SectionAirflowCommand) -> None:
        self._accept("airflow", msg.header.stamp, airflow_flows(msg))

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
        cabin, coolant, battery, vehicle, energy = published_messages(self.sim)
        self.pub["clock"].publish(Clock(clock=cabin.header.stamp))
        self.publish_door_changes()
        for name, msg in (("cabin", cabin), ("coolant", coolant), ("battery", battery), ("vehicle", vehicle)):
            self.pub[name].publish(msg)
        self.pub["measurements"].publish(measurements_message(self.sim.measurements()))
        self.pub["energy"].publish(energy)
        self._published_wall = time.monotonic()
        if self.counters["steps"] % 60 == 0:
            self._publish_diagnostics()

    def publish_door_changes(self) -> None:
        """One DoorEvent per opening and per closing up to now, stamped with the event's own time.

        Door events can change during the run (``/plant/set_door``), so each change is announced
        once by what it is, not by its position in the list."""
        changes = [(e.time_s, e, True) for e in self.sim.scenario.door_events]
        changes += [(e.time_s + e.duration_s, e, False) for e in self.sim.scenario.door_events]
        for t_change, event, is_open in sorted(changes, key=lambda c: c[0]):
            key = (t_change, event.section, is_open)
            if t_change > self.sim.t_s + 1e-9 or key in self._doors_announced:
                continue
            msg = DoorEvent(section=event.section, open=is_open,
                            passengers_boarding=0 if is_open else event.passengers_boarding,
                            occupants=list(self.sim.occupants_at(t_change)))
            msg.header.stamp = to_time(t_change)
            msg.header.frame_id = FRAME_ID
            self.pub["door"].publish(msg)
            self._doors_announced.add(key)

    def set_paused(self, paused: bool) -> None:
        """Hold (no step, no /clock) or resume the simulation; a resumed lockstep step goes on at once."""
        self.paused = paused
        if not paused and self.mode == "lockstep" and self.started and not self.finished and self._step_complete():
            self._advance()
        self._published_wall = time.monotonic()  # the command timeout counts from the resume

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
        """Readers of ``topic``: matched to our own publishers where we publish it (the writer's
        view is what delivery needs; on /diagnostics the most matched of the volatile status and
        the latched readiness writer), else the graph's subscription count."""
        own = [pub.get_subscription_count() for pub in self.publishers if pub.topic_name == topic]
        return max(own) if own else self.count_subscribers(topic)

    def _start_if_ready(self) -> bool:
        if not self.started and self._readiness.is_open():
            self.started = True
            self._ready.announce(True, f"running ({self.mode})")
            self._publish_step()
        return self.started

    def _lockstep_watchdog(self) -> None:
        if self.finished or self.paused or not self._start_if_ready():
            return
        if time.monotonic() - self._published_wall > self.command_timeout_s:
            self.counters["command_timeouts"] += 1
            self._advance()

    def _realtime_tick(self) -> None:
        if self.finished or self.paused or not self._start_if_ready():
            return
        self._advance()


def main(args: list[str] | None = None) -> int:
    """Entry point: ``plant_node --ros-args -p scenario_file:=FILE ...``."""
    # run_node waits for the readers' acknowledgements of the last step before the process ends.
    return run_node("plant_node", PlantNode, args, done=lambda n: n.finished and n.exit_when_done,
                    parameters=PlantParameters)


if __name__ == "__main__":
    sys.exit(main())
