"""ROS 2 node around one controller layer: states in, commands and status out.

One process per layer, as on the paper's Fig. 5: ``upper`` publishes the coolant split,
``lower`` the section airflows (optimising only while a door event is handled), ``rule`` (the
rule-based baseline) both. The node rebuilds an Observation from the four state messages that
share a stamp and answers with commands carrying that same stamp, which is what the plant's
lockstep waits for. The plant and the recorder never know which controller runs.

Bad input never reaches a solver (README "Failure behaviour"):

* a state message with a non-finite field, or a value outside ``PLAUSIBLE_RANGES``, rejects
  its step: the previous command is repeated with that step's stamp (so the lockstep goes
  on) and the status is published with ``rejected_inputs`` counted;
* a state stamped at or before the last answered step is stale: ignored and counted.

Solver trouble: a failed solve is served by the layer's fallback chain (shifted plan, then a
safe rule; ``ev_climate_mpc.controllers``). With ``solve_budget_s`` > 0 the MPC layers run in
a worker thread; a step that is not answered within the budget is served by the node's own
fallback (next entry of the last plan, else the safe rule), its status has
``solver_status = "over_budget"`` and is counted in ``fallback_count``; the late solve still
updates the layer's plan when it ends. Steps arriving meanwhile hold the last command, or take
the next plan entry when a new period starts. ``force_solver_failure_from_s`` (tests only)
makes every solve from a given simulated time on fail.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import sys
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from ev_climate_msgs.msg import (
    BatteryState, CabinState, ControllerStatus, CoolantFlowCommand, CoolantState, DoorEvent,
    SectionAirflowCommand, VehicleState,
)
from ev_climate_plant.config import ConfigError, load_scenario, load_vehicle_params
from ev_climate_plant.node_main import declare_parameters, run_node
from ev_climate_plant.observation import Observation
from ev_climate_plant.plant_node import COMMAND_QOS, DOOR_QOS, STATE_QOS, TOPICS
from ev_climate_plant.ros_lean import lean_node_kwargs, lean_publisher, lean_subscription
from ev_climate_plant.ros_messages import observation_from_messages, stamp_ns

from .controllers import CONTROLLER_NAMES, make_layer
from .tuning import load_tuning
from .rule_based import CoolantRule, RuleParams, rate_limited

_STATE_TYPES = {"cabin": CabinState, "coolant": CoolantState, "battery": BatteryState, "vehicle": VehicleState}
# Which commands each layer answers with.
LAYER_OUTPUTS = {"upper": ("coolant",), "lower": ("airflow",), "rule": ("coolant", "airflow")}

# Physically possible values of the state fields, by exact field name or name suffix; anything
# outside is a sensor or transport fault, not a plant state. Wide on purpose: only nonsense
# (a 500 degC section, SOC 1.7, a negative flow) is rejected, never a cold or hot cabin.
PLAUSIBLE_RANGES: dict[str, tuple[float, float]] = {
    "_c": (-60.0, 120.0),               # every temperature [degC]
    "soc": (0.0, 1.0),                  # state of charge [-]
    "_kg_s": (0.0, math.inf),           # every mass flow [kg/s]
    "speed_m_s": (0.0, 100.0),          # vehicle speed [m/s]
    "door_heat_loss_w": (0.0, math.inf),  # door exchange losses [W]
    "distance_m": (0.0, math.inf),      # distance driven [m]
}

# name: (default, description with unit).
PARAMETERS: dict[str, tuple[object, str]] = {
    "controller": ("hierarchical", "hierarchical | single_layer | rule_based"),
    "layer": ("upper", "upper | lower | rule"),
    "scenario_file": ("", "scenario YAML file; '' = the packaged case study"),
    "vehicle_file": ("", "vehicle parameter YAML file; '' = the packaged Kona-EV-like vehicle"),
    "tuning_file": ("", "controller tuning YAML (ev_climate_mpc.tuning); '' = the documented defaults"),
    # Off by default: a wall-clock budget makes a lockstep run depend on machine load, and the
    # lockstep plant waits for the answer anyway; use it for real-time operation.
    "solve_budget_s": (0.0, "MPC layers: wall time a step may take before the fallback answers it [s], "
                            ">= 0, 0 = no budget; keep it below the plant's command_timeout_s"),
    "command_subscribers": (1, "listen to the plant once each command publisher has this many readers [-]"),
    "status_subscribers": (0, "... and the status publisher this many (a recorder: 1) [-]"),
    "startup_timeout_s": (60.0, "... or after this much wall time [s]"),
    "force_solver_failure_from_s": (-1.0, "fault injection for tests: every NMPC solve of this layer from this "
                                          "simulated time on fails [s]; < 0 = never (the default)"),
}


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
        self.close(t_ns)
        return parts

    def close(self, t_ns: int) -> None:
        """Mark the step at ``t_ns`` done (answered or rejected); forget it and older parts."""
        self.last_done_ns = max(self.last_done_ns, t_ns)
        for old in [k for k in self._steps if k <= t_ns]:
            del self._steps[old]


@functools.lru_cache(maxsize=None)
def _range_for(field: str) -> tuple[float, float]:
    """The plausible range of a state field; (-inf, inf) when only finiteness is required."""
    if field in PLAUSIBLE_RANGES:
        return PLAUSIBLE_RANGES[field]
    return next((r for suffix, r in PLAUSIBLE_RANGES.items() if suffix.startswith("_") and field.endswith(suffix)),
                (-math.inf, math.inf))


def implausible(msg) -> str | None:
    """Why a state message cannot be a plant state (non-finite or out-of-range field), or None.

    Plain Python on purpose: it runs on every message, and numpy's per-call overhead on a few
    scalars was a large share of a controller step.
    """
    for field in msg.get_fields_and_field_types():
        value = getattr(msg, field)
        if isinstance(value, float):
            values = (value,)
        elif isinstance(value, (list, tuple, np.ndarray)) and len(value) and isinstance(value[0], (float, np.floating)):
            values = tuple(float(v) for v in value)
        else:
            continue
        low, high = _range_for(field)
        for v in values:
            if not math.isfinite(v):
                return f"{field} = {list(values)} is not finite"
            if not low <= v <= high:
                return f"{field} = {list(values)} is outside {low:g}..{high:g}"
    return None


class ControllerNode(Node):
    """One controller layer on the graph."""

    def __init__(self, node_name: str = "controller", **kwargs) -> None:
        super().__init__(node_name, **lean_node_kwargs(kwargs))
        declare_parameters(self, PARAMETERS)
        get = lambda name: self.get_parameter(name).value  # noqa: E731
        self.controller_name, self.layer_name = str(get("controller")), str(get("layer"))
        if self.controller_name not in CONTROLLER_NAMES:
            raise ConfigError("parameters", "controller", f"'{self.controller_name}' is not a controller",
                              " | ".join(CONTROLLER_NAMES))
        if self.layer_name not in LAYER_OUTPUTS:
            raise ConfigError("parameters", "layer", f"'{self.layer_name}' is not a layer", " | ".join(LAYER_OUTPUTS))
        budget = get("solve_budget_s")
        if isinstance(budget, bool) or not isinstance(budget, (int, float)) or not 0 <= budget < math.inf:
            raise ConfigError("parameters", "solve_budget_s", f"{budget!r} is not allowed", "a finite number >= 0")
        vehicle = load_vehicle_params(get("vehicle_file") or None)
        scenario = load_scenario(get("scenario_file") or None)
        try:
            self.layer = make_layer(self.controller_name, self.layer_name, vehicle, scenario,
                                    **load_tuning(get("tuning_file")))
        except ValueError as exc:
            raise ConfigError("parameters", "layer", str(exc), "a layer of the controller") from None
        fail_from = get("force_solver_failure_from_s")
        if isinstance(fail_from, (int, float)) and not isinstance(fail_from, bool) and fail_from >= 0:
            self._inject_solver_failure(float(fail_from))

        self.assembler = StepAssembler()
        self.rejected_inputs = 0      # non-finite, implausible and stale state messages [-]
        self.over_budget_steps = 0    # steps answered by the node's fallback [-]
        self.last_command: np.ndarray | None = None
        self._last_status: dict = {}
        self._rejected_ns = -1        # parts of a rejected step arriving later are not counted again
        self.door_events: deque[DoorEvent] = deque(maxlen=100)  # bounded: long runs must not grow
        self._init_budget(float(budget), scenario)
        self.pub_coolant = lean_publisher(self, CoolantFlowCommand, TOPICS["coolant_cmd"], COMMAND_QOS)
        self.pub_airflow = lean_publisher(self, SectionAirflowCommand, TOPICS["airflow_cmd"], COMMAND_QOS)
        self.pub_status = lean_publisher(self, ControllerStatus, "/control/status", COMMAND_QOS)
        # Listen to the plant only once every expected reader of our answers is matched: the plant
        # starts when the controllers listen, so nothing it triggers can go unrecorded.
        self._readers = {pub: int(get(param)) for pub, param in (
            (self.pub_coolant if "coolant" in LAYER_OUTPUTS[self.layer_name] else None, "command_subscribers"),
            (self.pub_airflow if "airflow" in LAYER_OUTPUTS[self.layer_name] else None, "command_subscribers"),
            (self.pub_status, "status_subscribers")) if pub is not None}
        self._startup_deadline = time.monotonic() + float(get("startup_timeout_s"))
        self._startup_timer = self.create_timer(0.01, self._listen_when_matched,
                                                clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _listen_when_matched(self) -> None:
        matched = all(pub.get_subscription_count() >= n for pub, n in self._readers.items())
        if not matched and time.monotonic() < self._startup_deadline:
            return
        if not matched:
            self.get_logger().warning("starting before every reader of the commands matched")
        self.destroy_timer(self._startup_timer)
        for kind, msg_type in _STATE_TYPES.items():
            lean_subscription(self, msg_type, TOPICS[kind], lambda m, kind=kind: self._on_state(kind, m), STATE_QOS)
        # Door events are logged for the status; decisions use the step-synchronous door flags
        # of CabinState so that runs are deterministic.
        lean_subscription(self, DoorEvent, TOPICS["door"], lambda m: self.door_events.append(m), DOOR_QOS)

    def _inject_solver_failure(self, from_s: float) -> None:
        """From ``from_s`` on, every solve of an MPC layer reports failure (the solver still runs).

        Marking the result failed, rather than starving the solver (one iteration), fails
        every solve for sure: a warm-started solve can converge in one iteration.
        """
        core = getattr(self.layer, "core", None)
        if core is None:
            return
        solve = core._solve

        def failing(obs: Observation, u_prev: np.ndarray):
            result = solve(obs, u_prev)
            return dataclasses.replace(result, ok=False, status="forced_failure") if obs.t_s >= from_s - 1e-9 else result

        core._solve = failing
        self.get_logger().warning(f"fault injection: every solve from t = {from_s:g} s fails")

    def _init_budget(self, budget_s: float, scenario) -> None:
        """The worker thread of the MPC layers (rule and fixed split are instant: inline)."""
        core = getattr(self.layer, "core", None)
        self.solve_budget_s = budget_s
        self._worker = ThreadPoolExecutor(1, f"{self.get_name()}_solver") if budget_s > 0 and core else None
        self._pending: Future | None = None
        self._plan_snapshot: tuple[np.ndarray | None, int] = (None, 0)
        self._fallback_next_t = -math.inf  # next period start while a late solve still runs [s]
        self._safe_coolant = CoolantRule(RuleParams())
        self._nominal_air = float(scenario.blower_flow_kg_s) * np.asarray(scenario.nominal_split, float)

    # ------------------------------------------------------------------ states in
    def _on_state(self, kind: str, msg) -> None:
        t_ns = stamp_ns(msg.header.stamp)
        if t_ns <= self.assembler.last_done_ns:
            if t_ns == self._rejected_ns:  # rest of a rejected step: only its bad parts count
                if implausible(msg) is not None:
                    self.rejected_inputs += 1
            else:
                self._count_rejected(f"stale {kind} state at t = {t_ns * 1e-9:g} s (last answered step "
                                     f"{self.assembler.last_done_ns * 1e-9:g} s); ignored")
            return
        problem = implausible(msg)
        if problem is not None:
            self._reject(kind, msg, problem)
            return
        step = self.assembler.add(kind, msg)
        if step is not None:
            self._answer(step)

    def _count_rejected(self, text: str) -> None:
        self.rejected_inputs += 1
        self.get_logger().warning(text, throttle_duration_sec=1.0)

    def _reject(self, kind: str, msg, problem: str) -> None:
        """Never feed a bad state to a solver: close the step, repeat the last command for it."""
        t_ns = stamp_ns(msg.header.stamp)
        self._count_rejected(f"rejected {kind} state at t = {t_ns * 1e-9:g} s: {problem}; repeating the last command")
        self.assembler.close(t_ns)
        self._rejected_ns = t_ns
        # Before the first answer there is nothing to repeat: the plant's command timeout holds.
        if self.last_command is not None:
            self._publish_command(msg.header.stamp, self.last_command)
            self._publish_status(msg.header.stamp, self._last_status)

    # ------------------------------------------------------------------ stepping
    def _answer(self, step: dict[str, object]) -> None:
        obs = observation_from_messages(step["cabin"], step["coolant"], step["battery"], step["vehicle"])
        command, status = self._step_layer(obs)
        command = np.asarray(command, dtype=float)
        self.last_command = command
        stamp = step["cabin"].header.stamp
        self._publish_command(stamp, command)
        self._publish_status(stamp, status)

    def _step_layer(self, obs: Observation) -> tuple[np.ndarray, dict]:
        """The layer's answer, or the node's fallback when the budget runs out."""
        if self._worker is None:
            return self._remember(*self.layer.step(obs))
        core = self.layer.core
        if self._pending is not None and not self._pending.done():
            # The last solve is still running: a new period takes the next plan entry, a step
            # inside the period holds the last command (as the layer itself would).
            if obs.t_s >= max(core.next_solve_t, self._fallback_next_t) - 1e-9 or self.last_command is None:
                return self._budget_fallback(obs)
            return self.last_command, {**self._last_status, "solver_status": "over_budget"}
        self._plan_snapshot = (core.plan, core.plan_idx)
        self._pending = self._worker.submit(self.layer.step, obs)
        try:
            return self._remember(*self._pending.result(timeout=self.solve_budget_s))
        except FutureTimeout:
            return self._budget_fallback(obs)

    def _remember(self, command: np.ndarray, status: dict) -> tuple[np.ndarray, dict]:
        self._last_status = status
        return command, status

    def _budget_fallback(self, obs: Observation) -> tuple[np.ndarray, dict]:
        """A period not solved in time: next entry of the plan the layer had, else the safe rule."""
        self.over_budget_steps += 1
        core = self.layer.core
        self._fallback_next_t = obs.t_s + core.period_s  # one plan entry per period, as the layer does
        plan, idx = self._plan_snapshot
        if plan is not None and idx + 1 < len(plan):
            self._plan_snapshot = (plan, idx + 1)
            target, fallback = plan[idx + 1], "shifted_plan"
        else:
            self._plan_snapshot = (None, 0)
            target, fallback = self._safe_target(obs), "safe_rule"
        u_prev = np.asarray(obs.u_applied[:2] if self.layer_name == "upper" else obs.u_applied[2:], float)
        command = rate_limited(np.asarray(target, float), u_prev, core.du, core.lb, core.ub, core.total)
        status = {**self._last_status, "solver_status": "over_budget", "fallback": fallback}
        self._last_status = status
        self.get_logger().warning(f"step at t = {obs.t_s:g} s not solved within {self.solve_budget_s:g} s; "
                                  f"served by {fallback}", throttle_duration_sec=1.0)
        return command, status

    def _safe_target(self, obs: Observation) -> np.ndarray:
        """The layers' safe rule: eq. 6 coolant rule (upper) or the nominal air split (lower)."""
        if self.layer_name == "upper":
            return self._safe_coolant.target(obs.state("t_bat"))
        return self._nominal_air

    # ------------------------------------------------------------------ out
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
            fallback_count=int(status.get("fallback_count", 0)) + self.over_budget_steps,
            rejected_inputs=self.rejected_inputs + int(status.get("rejected_inputs", 0)),
        )
        msg.header.stamp = stamp
        self.pub_status.publish(msg)

    def destroy_node(self) -> None:
        """Stop the solver worker (a running solve is left to finish on its own), then the node."""
        if self._worker is not None:
            self._worker.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point: ``controller_node --ros-args -p controller:=hierarchical -p layer:=upper``."""
    return run_node("controller_node", ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
