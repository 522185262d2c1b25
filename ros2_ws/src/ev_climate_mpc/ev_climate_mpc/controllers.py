"""Controller cores selectable by name (no ROS imports).

``make_controller(name, vehicle, scenario, **overrides)`` with names ``hierarchical``,
``single_layer`` and ``rule_based``. On ROS each layer is its own node, so the layers are
exposed separately: ``UpperLayer.step(obs) -> ([m_b, m_c], status)``,
``LowerLayer.step(obs) -> (airflows[4], status)``, ``RuleBased.step(obs) -> (u6, status)``;
``Controller.step(obs) -> (u6, [status, ...])`` combines them for the pure closed loop.

Fallback on a failed or non-finite solve: the next entry of the previous (shifted) plan,
then, once no plan is left, a safe rule (eq. 6 coolant rule / nominal air split).
An Observation with non-finite values is rejected: the last command is kept.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Callable, Optional

import numpy as np

from ev_climate_plant.observation import Observation

from .lower_ocp import LowerOcp, LowerParams
from .rule_based import CoolantRule, RuleBased, RuleParams, _finite, rate_limited
from .solver import SolveResult, SolverOptions
from .upper_ocp import UpperOcp, UpperParams

CONTROLLER_NAMES = ("hierarchical", "single_layer", "rule_based")


class _PlanLayer:
    """Period timing, plan holding and the fallback chain shared by both MPC layers."""

    def __init__(self, controller: str, layer: str, solve: Callable[[Observation, np.ndarray],
                 SolveResult], safe: Callable[[Observation], np.ndarray], period_s: float,
                 lb: np.ndarray, ub: np.ndarray, du: np.ndarray,
                 total: Optional[float]) -> None:
        self.controller, self.layer = controller, layer
        self._solve, self._safe = solve, safe
        self.period_s = period_s
        self.lb, self.ub, self.du, self.total = lb, ub, du, total
        self.plan: Optional[np.ndarray] = None
        self.plan_idx = 0
        self.next_solve_t = -np.inf
        self.command: Optional[np.ndarray] = None
        self.solve_count = 0
        self.fallback = "none"
        self.fallback_count = 0
        self.rejected = 0
        self.last: Optional[SolveResult] = None

    def due(self, t_s: float) -> bool:
        """Whether a new period starts at ``t_s`` [s]."""
        return t_s >= self.next_solve_t - 1e-9

    def update(self, obs: Observation, u_prev: np.ndarray) -> np.ndarray:
        """Solve (or fall back) at a period start; the command is held between periods."""
        self.next_solve_t = obs.t_s + self.period_s
        res = self._solve(obs, u_prev)
        self.solve_count += 1
        self.last = res
        if res.ok and np.all(np.isfinite(res.u_plan[0])):
            self.plan, self.plan_idx, self.fallback = res.u_plan, 0, "none"
            target = res.u_plan[0]
        else:
            self.fallback_count += 1
            target = self._fallback(obs)
        self.command = rate_limited(target, u_prev, self.du, self.lb, self.ub, self.total)
        return self.command

    def _fallback(self, obs: Observation) -> np.ndarray:
        if self.plan is not None and self.plan_idx + 1 < len(self.plan):
            self.plan_idx += 1
            self.fallback = "shifted_plan"
            return self.plan[self.plan_idx]
        self.plan = None
        self.fallback = "safe_rule"
        return self._safe(obs)

    def status(self, active: bool) -> dict:
        """Status dict (keys documented in the module of the ROS ControllerStatus message)."""
        r = self.last
        return {"controller": self.controller, "layer": self.layer, "active": active,
                "solver_status": r.status if r else "none",
                "iterations": r.iterations if r else 0,
                "solve_time_s": r.solve_time_s if r else 0.0,
                "cost": r.cost if r else float("nan"),
                "constraint_violation": r.constraint_violation if r else 0.0,
                "solve_count": self.solve_count, "fallback": self.fallback,
                "fallback_count": self.fallback_count, "rejected_inputs": self.rejected,
                "max_slack": r.max_slack if r and r.ok else 0.0}


class UpperLayer:
    """Upper NMPC layer (eq. 4): coolant split, re-solved every ``period_s``."""

    def __init__(self, vehicle: Any, scenario: Any, params: UpperParams | None = None,
                 options: SolverOptions | None = None, rule: RuleParams | None = None,
                 controller: str = "hierarchical") -> None:
        self.ocp = UpperOcp(vehicle, scenario, params, options)
        pr = self.ocp.params
        du = pr.du_max_frac * (self.ocp.u_ub - self.ocp.u_lb)
        self._rule = CoolantRule(rule or RuleParams())
        self.core = _PlanLayer(controller, "upper", self.ocp.solve_obs, self._safe,
                               pr.period_s, self.ocp.u_lb, self.ocp.u_ub, du, None)

    def _safe(self, obs: Observation) -> np.ndarray:
        return self._rule.target(obs.state("t_bat"))

    def step(self, obs: Observation) -> tuple[np.ndarray, dict]:
        """Coolant command [m_b, m_c] [kg/s] for this plant step, and status."""
        c = self.core
        if not _finite(obs):
            c.rejected += 1
        elif c.due(obs.t_s):
            c.update(obs, np.asarray(obs.u_applied[:2], float))
        if c.command is None:  # rejected before the first solve: hold what the plant has
            c.command = np.clip(np.nan_to_num(obs.u_applied[:2]), c.lb, c.ub)
        return c.command.copy(), c.status(True)


@dataclass(frozen=True)
class Activation:
    """When the conditional lower layer runs.

    Attributes:
        band_k: recovery band around T_set,c for every section [K] (assumption).
        hold_s: time all sections must stay inside the band with the door closed [s]
            (assumption).
        max_recovery_s: hand back at the latest this long after the door closed [s]; a
            cabin still warming up would otherwise keep the layer on (assumption).
    """

    band_k: float = 0.5
    hold_s: float = 20.0
    max_recovery_s: float = 300.0


class LowerLayer:
    """Conditional lower MPC layer (eq. 5): section airflows while a door event runs.

    Idle -> active on any door open; active until the door is closed and every section is
    within ``band_k`` of T_set,c for ``hold_s`` (or ``max_recovery_s`` after closing); then
    it returns to the nominal split at the rate limit and goes idle. Idle: no optimisation.
    """

    def __init__(self, vehicle: Any, scenario: Any, params: LowerParams | None = None,
                 options: SolverOptions | None = None, activation: Activation | None = None,
                 controller: str = "hierarchical") -> None:
        self.ocp = LowerOcp(vehicle, scenario, params, options)
        self.activation = activation or Activation()
        pr = self.ocp.params
        self.nominal = self.ocp.total * np.asarray(scenario.nominal_split, float)
        self.set_c = float(scenario.setpoints.cabin_c)
        du = np.full(4, pr.du_max_share * self.ocp.total)
        self.core = _PlanLayer(controller, "lower", self.ocp.solve_obs, lambda o: self.nominal,
                               pr.period_s, self.ocp.u_lb, self.ocp.u_ub, du, self.ocp.total)
        self.mode = "idle"  # idle | active | returning
        self._closed_t: Optional[float] = None
        self._in_band_since: Optional[float] = None

    @property
    def active(self) -> bool:
        """Whether the layer currently commands the airflows."""
        return self.mode != "idle"

    def _update_mode(self, obs: Observation) -> None:
        if any(obs.door_open):
            if self.mode != "active":
                self.ocp.ocp.reset()
                self.core.plan, self.core.next_solve_t = None, -np.inf
            self.mode, self._closed_t, self._in_band_since = "active", None, None
            return
        if self.mode != "active":
            return
        self._closed_t = obs.t_s if self._closed_t is None else self._closed_t
        in_band = np.all(np.abs(obs.x[5:9] - self.set_c) <= self.activation.band_k)
        self._in_band_since = (self._in_band_since if in_band and self._in_band_since
                               is not None else (obs.t_s if in_band else None))
        held = in_band and obs.t_s - self._in_band_since >= self.activation.hold_s
        if held or obs.t_s - self._closed_t >= self.activation.max_recovery_s:
            self.mode = "returning"

    def step(self, obs: Observation) -> tuple[np.ndarray, dict]:
        """Airflows m_a1..m_a4 [kg/s] for this plant step, and status."""
        c = self.core
        if not _finite(obs):
            c.rejected += 1
            cmd = c.command if c.command is not None else self.nominal
            return cmd.copy(), c.status(self.active)
        self._update_mode(obs)
        prev = np.asarray(obs.u_applied[2:], float)
        if self.mode == "active" and c.due(obs.t_s):
            c.update(obs, prev)
        elif self.mode == "returning" and c.due(obs.t_s):
            c.next_solve_t = obs.t_s + c.period_s
            c.command = rate_limited(self.nominal, prev, c.du, c.lb, c.ub, c.total)
            if np.allclose(c.command, self.nominal, atol=1e-12, rtol=0):
                self.mode, c.command = "idle", None
        if self.mode == "idle" or c.command is None:
            return self.nominal.copy(), c.status(self.active)
        return c.command.copy(), c.status(True)


class Controller:
    """A named controller: ``step(obs) -> (u6, statuses)`` for the pure closed loop."""

    def __init__(self, name: str, upper: Optional[UpperLayer] = None,
                 lower: Optional["LowerLayer | FixedSplit"] = None, rule: Optional[RuleBased] = None) -> None:
        self.name, self.upper, self.lower, self.rule = name, upper, lower, rule

    def step(self, obs: Observation) -> tuple[np.ndarray, list[dict]]:
        """Full input [m_b, m_c, m_a1..m_a4] [kg/s] and one status per layer."""
        if self.rule is not None:
            u, st = self.rule.step(obs)
            return u, [st]
        coolant, st_up = self.upper.step(obs)
        air, st_lo = self.lower.step(obs)
        return np.concatenate([coolant, air]), [st_up, st_lo]


# The layers (one ROS node each) of every controller.
CONTROLLER_LAYERS: dict[str, tuple[str, ...]] = {
    "hierarchical": ("upper", "lower"),
    "single_layer": ("upper", "lower"),   # its lower layer is the fixed nominal split
    "rule_based": ("rule",),
}
_OVERRIDES = {"upper", "lower", "rule", "activation", "solver", "upper_solver", "lower_solver"}


class FixedSplit:
    """The single-layer MPC's air distribution: the nominal split all run long, no optimisation."""

    def __init__(self, scenario: Any, controller: str) -> None:
        self.nominal = float(scenario.blower_flow_kg_s) * np.asarray(scenario.nominal_split, float)
        self.controller = controller

    def step(self, obs: Observation) -> tuple[np.ndarray, dict]:
        """Nominal section airflows [kg/s] and an idle status."""
        return self.nominal.copy(), {
            "controller": self.controller, "layer": "lower", "active": False, "solver_status": "fixed",
            "iterations": 0, "solve_time_s": 0.0, "cost": 0.0, "constraint_violation": 0.0, "max_slack": 0.0,
            "solve_count": 0, "fallback": "none", "fallback_count": 0, "rejected_inputs": 0}


def make_layer(name: str, layer: str, vehicle: Any, scenario: Any, **overrides: Any):
    """Build one layer of controller ``name``: ``step(obs) -> (command, status)``.

    ``upper`` -> [m_b, m_c], ``lower`` -> [m_a1..m_a4], ``rule`` -> all six inputs [kg/s].
    Overrides as for :func:`make_controller`.
    """
    if name not in CONTROLLER_NAMES:
        raise ValueError(f"unknown controller '{name}' (expected one of {CONTROLLER_NAMES})")
    if layer not in CONTROLLER_LAYERS[name]:
        raise ValueError(f"controller '{name}' has no layer '{layer}' (expected one of {CONTROLLER_LAYERS[name]})")
    unknown = set(overrides) - _OVERRIDES
    if unknown:
        raise ValueError(f"unknown overrides {sorted(unknown)}")
    rule = _params(RuleParams, overrides.get("rule"))
    solver = _params(SolverOptions, overrides.get("solver"))
    if layer == "rule":
        return RuleBased(vehicle, scenario, rule)
    if layer == "upper":
        return UpperLayer(vehicle, scenario, _params(UpperParams, overrides.get("upper")),
                          _params(solver, overrides.get("upper_solver")), rule, controller=name)
    if name == "single_layer":
        return FixedSplit(scenario, name)
    return LowerLayer(vehicle, scenario, _params(LowerParams, overrides.get("lower")),
                      _params(solver, overrides.get("lower_solver")),
                      _params(Activation, overrides.get("activation")), controller=name)


def make_controller(name: str, vehicle: Any, scenario: Any, **overrides: Any) -> Controller:
    """Build a controller by name, all its layers in one object (the pure closed loop).

    Overrides (all optional): ``upper`` (UpperParams or dict of its fields), ``lower``
    (LowerParams or dict), ``rule`` (RuleParams or dict), ``activation`` (Activation or
    dict), ``solver`` (SolverOptions or dict, both MPC layers), ``upper_solver`` /
    ``lower_solver`` (per layer, take precedence).
    """
    if name not in CONTROLLER_NAMES:
        raise ValueError(f"unknown controller '{name}' (expected one of {CONTROLLER_NAMES})")
    layers = {layer: make_layer(name, layer, vehicle, scenario, **overrides) for layer in CONTROLLER_LAYERS[name]}
    return Controller(name, upper=layers.get("upper"), lower=layers.get("lower"), rule=layers.get("rule"))


def _params(base: Any, value: Any) -> Any:
    """A parameter dataclass from a class or instance ``base`` updated by ``value``."""
    default = base() if isinstance(base, type) else base
    if value is None:
        return default
    if isinstance(value, dict):
        return replace(default, **value)
    return value
