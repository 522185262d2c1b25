"""Lower layers as controller layers (no ROS imports): the conditional lower MPC of the
hierarchical controller, and the single-layer MPC's fixed nominal split."""
from __future__ import annotations

from typing import Any, Optional

import numpy as np
from pydantic import Field

from ev_climate_plant.layouts import INPUT, STATE
from ev_climate_plant.limits import nominal_airflow
from ev_climate_plant.observation import Observation
from ev_climate_plant.simulator import start_observation

from .fallback import ConstantTarget
from .lower_ocp import LowerOcp, LowerParams
from .ocp.spec import SolverOptions
from .parameters import Parameters
from .plan_layer import PlanLayer
from .plausibility import finite_observation
from .status import FIXED, LayerStatus

_AIRFLOW, _SECTIONS = INPUT.slice("airflow"), STATE.slice("sections")


class Activation(Parameters):
    """When the conditional lower layer runs.

    Attributes:
        band_k: recovery band around T_set,c for every section [K] (assumption).
        hold_s: time all sections must stay inside the band with the door closed [s]
            (assumption).
        max_recovery_s: hand back at the latest this long after the door closed [s]; a
            cabin still warming up would otherwise keep the layer on (assumption).
    """

    band_k: float = Field(0.5, ge=0)
    hold_s: float = Field(20.0, ge=0)
    max_recovery_s: float = Field(300.0, ge=0)


class LowerLayer:
    """Conditional lower MPC layer (eq. 5): section airflows while a door event runs.

    Idle -> active on any door open; active until the door is closed and every section is
    within ``band_k`` of T_set,c for ``hold_s`` (or ``max_recovery_s`` after closing); then
    it returns to the nominal split at the rate limit and goes idle. Idle: no optimisation.
    Its safe rule is the nominal split.
    """

    def __init__(self, vehicle: Any, scenario: Any, params: LowerParams | None = None,
                 options: SolverOptions | None = None, activation: Activation | None = None,
                 controller: str = "hierarchical") -> None:
        self.ocp = self.make_ocp(vehicle, scenario, params, options)
        self.activation = activation or Activation()
        pr = self.ocp.params
        self.nominal = nominal_airflow(vehicle, scenario)
        self.set_c = float(scenario.setpoints.cabin_c)
        self.core = PlanLayer(controller, "lower", self.ocp.solve_obs, ConstantTarget(self.nominal),
                              pr.period_s, self.ocp.u_lb, self.ocp.u_ub, self.ocp.du_max, self.ocp.total)
        start = start_observation(vehicle, scenario)
        self.core.warm_up(start, self.applied(start), self.ocp.ocp.reset)
        self.mode = "idle"  # idle | active | returning
        self._closed_t: Optional[float] = None
        self._in_band_since: Optional[float] = None

    def make_ocp(self, vehicle: Any, scenario: Any, params: LowerParams | None,
                 options: SolverOptions | None) -> LowerOcp:
        """The layer's OCP (a subclass's cost: the comfort controller's)."""
        return LowerOcp(vehicle, scenario, params, options)

    @property
    def active(self) -> bool:
        """Whether the layer currently commands the airflows."""
        return self.mode != "idle"

    @staticmethod
    def applied(obs: Observation) -> np.ndarray:
        """The plant's last applied command of this layer, m_a1..m_a4 [kg/s]."""
        return np.asarray(obs.u_applied[_AIRFLOW], float)

    def _update_mode(self, obs: Observation) -> None:
        if any(obs.door_open):
            if self.mode != "active":
                self.ocp.ocp.reset()
                self.core.chain.drop()
                self.core.next_solve_t = -np.inf
            self.mode, self._closed_t, self._in_band_since = "active", None, None
            return
        if self.mode != "active":
            return
        self._closed_t = obs.t_s if self._closed_t is None else self._closed_t
        in_band = np.all(np.abs(obs.x[_SECTIONS] - self.set_c) <= self.activation.band_k)
        self._in_band_since = (self._in_band_since if in_band and self._in_band_since
                               is not None else (obs.t_s if in_band else None))
        held = in_band and obs.t_s - self._in_band_since >= self.activation.hold_s
        if held or obs.t_s - self._closed_t >= self.activation.max_recovery_s:
            self.mode = "returning"

    def step(self, obs: Observation) -> tuple[np.ndarray, LayerStatus]:
        """Airflows m_a1..m_a4 [kg/s] for this plant step, and status."""
        c = self.core
        if not finite_observation(obs):
            c.rejected += 1
            cmd = c.command if c.command is not None else self.nominal
            return cmd.copy(), c.status(self.active)
        self._update_mode(obs)
        prev = self.applied(obs)
        if self.mode == "active" and c.due(obs.t_s):
            c.update(obs, prev)
        elif self.mode == "returning" and c.due(obs.t_s):
            c.next_solve_t = obs.t_s + c.period_s
            c.command = c.limited(self.nominal, prev)
            if np.allclose(c.command, self.nominal, atol=1e-12, rtol=0):
                self.mode, c.command = "idle", None
        if self.mode == "idle" or c.command is None:
            return self.nominal.copy(), c.status(self.active)
        return c.command.copy(), c.status(True)


class FixedSplit:
    """The single-layer MPC's air distribution: the nominal split all run long, no optimisation."""

    def __init__(self, vehicle: Any, scenario: Any, controller: str) -> None:
        self.nominal = nominal_airflow(vehicle, scenario)
        self.controller = controller

    def step(self, obs: Observation) -> tuple[np.ndarray, LayerStatus]:
        """Nominal section airflows [kg/s] and an idle status."""
        return self.nominal.copy(), LayerStatus(self.controller, "lower", False, FIXED)
