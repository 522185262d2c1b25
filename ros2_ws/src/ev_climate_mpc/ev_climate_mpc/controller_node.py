"""ROS 2 node around one controller layer: states in, commands and status out.

One process per layer, as on the paper's Fig. 5: ``upper`` publishes the coolant split,
``lower`` the section airflows (optimising only while a door event is handled), ``rule`` (the
rule-based baseline) both. The node rebuilds an Observation from the four state messages that
share a stamp and answers with commands carrying that same stamp, which is what the plant's
lockstep waits for. The plant and the recorder never know which controller runs.
"""
from __future__ import annotations

import math
import sys

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from ev_climate_msgs.msg import (
    BatteryState, CabinState, ControllerStatus, CoolantFlowCommand, CoolantState, DoorEvent,
    SectionAirflowCommand, VehicleState,
)
from ev_climate_plant.config import ConfigError, load_scenario, load_vehicle_params
from ev_climate_plant.plant_node import COMMAND_QOS, DOOR_QOS, STATE_QOS, TOPICS
from ev_climate_plant.ros_messages import observation_from_messages, stamp_ns

from .controllers import CONTROLLER_NAMES, make_layer

_STATE_TYPES = {"cabin": CabinState, "coolant": CoolantState, "battery": BatteryState, "vehicle": VehicleState}
# Which commands each layer answers with.
LAYER_OUTPUTS = {"upper": ("coolant",), "lower": ("airflow",), "rule": ("coolant", "airflow")}


class StepAssembler:
    """Collects the state messages of one step; yields them once all four share a stamp."""

    def __init__(self) -> None:
        self._steps: dict[int, dict[str, object]] = {}
        self.last_done_ns = -1

    def add(self, kind: str, msg) -> dict[str, object] | None:
        """Add one message; returns the complete step, or None. Stale steps return None."""
        t_ns = stamp_ns(msg.header.stamp)
        if t_ns <= self.last_done_ns:
            return None
        parts = self._steps.setdefault(t_ns, {})
        parts[kind] = msg
        if len(parts) < len(_STATE_TYPES):
            return None
        self.last_done_ns = t_ns
        for old in [k for k in self._steps if k <= t_ns]:
            del self._steps[old]
        return parts


def _finite_fields(msg) -> bool:
    """True when every float field (scalars and arrays) of a state message is finite."""
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if isinstance(value, float) and not math.isfinite(value):
            return False
        if isinstance(value, (list, tuple, np.ndarray)) and len(value) and isinstance(value[0], float):
            if not np.all(np.isfinite(np.asarray(value, dtype=float))):
                return False
    return True


class ControllerNode(Node):
    """One controller layer on the graph."""

    def __init__(self, node_name: str = "controller", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self.declare_parameter("controller", "hierarchical")  # hierarchical | single_layer | rule_based
        self.declare_parameter("layer", "upper")               # upper | lower | rule
        self.declare_parameter("scenario_file", "")
        self.declare_parameter("vehicle_file", "")
        get = lambda name: self.get_parameter(name).value  # noqa: E731
        self.controller_name, self.layer_name = str(get("controller")), str(get("layer"))
        if self.controller_name not in CONTROLLER_NAMES:
            raise ConfigError("parameters", "controller", f"'{self.controller_name}' is not a controller",
                              " | ".join(CONTROLLER_NAMES))
        if self.layer_name not in LAYER_OUTPUTS:
            raise ConfigError("parameters", "layer", f"'{self.layer_name}' is not a layer", " | ".join(LAYER_OUTPUTS))
        vehicle = load_vehicle_params(get("vehicle_file") or None)
        scenario = load_scenario(get("scenario_file") or None)
        self.layer = make_layer(self.controller_name, self.layer_name, vehicle, scenario)

        self.assembler = StepAssembler()
        self.rejected_inputs = 0
        self.last_command: np.ndarray | None = None
        self.door_events: list[DoorEvent] = []
        self.pub_coolant = self.create_publisher(CoolantFlowCommand, TOPICS["coolant_cmd"], COMMAND_QOS)
        self.pub_airflow = self.create_publisher(SectionAirflowCommand, TOPICS["airflow_cmd"], COMMAND_QOS)
        self.pub_status = self.create_publisher(ControllerStatus, "/control/status", COMMAND_QOS)
        for kind, msg_type in _STATE_TYPES.items():
            self.create_subscription(msg_type, TOPICS[kind], lambda m, kind=kind: self._on_state(kind, m), STATE_QOS)
        # Door events are logged for the status; decisions use the step-synchronous door flags
        # of CabinState so that runs are deterministic.
        self.create_subscription(DoorEvent, TOPICS["door"], self.door_events.append, DOOR_QOS)

    def _on_state(self, kind: str, msg) -> None:
        if not _finite_fields(msg):
            self._reject(kind, msg)
            return
        step = self.assembler.add(kind, msg)
        if step is not None:
            self._answer(step)

    def _reject(self, kind: str, msg) -> None:
        """Never feed a non-finite state to a solver: skip the step, hold the last command."""
        self.rejected_inputs += 1
        t_ns = stamp_ns(msg.header.stamp)
        self.get_logger().warning(f"rejected non-finite {kind} state at t = {t_ns * 1e-9:g} s; holding the last command")
        if t_ns <= self.assembler.last_done_ns:
            return
        self.assembler.last_done_ns = t_ns
        if self.last_command is not None:  # answer the step so the plant's lockstep goes on
            self._publish_command(msg.header.stamp, self.last_command)

    def _answer(self, step: dict[str, object]) -> None:
        obs = observation_from_messages(step["cabin"], step["coolant"], step["battery"], step["vehicle"])
        command, status = self.layer.step(obs)
        command = np.asarray(command, dtype=float)
        self.last_command = command
        stamp = step["cabin"].header.stamp
        self._publish_command(stamp, command)
        self._publish_status(stamp, status)

    def _publish_command(self, stamp, command: np.ndarray) -> None:
        outputs = LAYER_OUTPUTS[self.layer_name]
        if outputs == ("airflow",):
            coolant, airflow = None, command
        elif outputs == ("coolant",):
            coolant, airflow = command, None
        else:
            coolant, airflow = command[:2], command[2:6]
        if coolant is not None:
            msg = CoolantFlowCommand(battery_flow_kg_s=float(coolant[0]), cabin_flow_kg_s=float(coolant[1]))
            msg.header.stamp = stamp
            self.pub_coolant.publish(msg)
        if airflow is not None:
            msg = SectionAirflowCommand(airflow_kg_s=[float(v) for v in airflow])
            msg.header.stamp = stamp
            self.pub_airflow.publish(msg)

    def _publish_status(self, stamp, status: dict) -> None:
        msg = ControllerStatus(
            controller=self.controller_name, layer=self.layer_name, active=bool(status.get("active", True)),
            solver_status=str(status.get("solver_status", "")), iterations=int(status.get("iterations", 0)),
            solve_time_s=float(status.get("solve_time_s", 0.0)), cost=float(status.get("cost", 0.0)),
            constraint_violation=float(status.get("constraint_violation", 0.0)),
            solve_count=int(status.get("solve_count", 0)), fallback=str(status.get("fallback", "none")),
            fallback_count=int(status.get("fallback_count", 0)),
            rejected_inputs=self.rejected_inputs + int(status.get("rejected_inputs", 0)),
        )
        msg.header.stamp = stamp
        self.pub_status.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Entry point: ``controller_node --ros-args -p controller:=hierarchical -p layer:=upper``."""
    rclpy.init(args=args)
    try:
        node = ControllerNode()
    except ConfigError as exc:
        print(f"controller_node: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
