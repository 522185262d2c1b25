"""Rule-based baseline, eq. (6) of the paper (no ROS imports).

Coolant: battery first (m_b > m_c) while T_bat < T_bound,min, then cabin first (m_b <= m_c).
A hysteresis band keeps the rule from chattering around the bound.
Air: the nominal fixed split until a new passenger boards (the occupants of a section
increase), then an extra share of the (fixed) total air goes to that section for a hold time.
Outputs are slew-rate limited like the MPC commands, so every controller obeys the same
actuator rate limits.
"""
from __future__ import annotations

from typing import Any, Optional

import numpy as np
from pydantic import Field

from ev_climate_plant.layouts import INPUT, N_SECTIONS
from ev_climate_plant.limits import coolant_bounds, nominal_airflow, rate_limited, section_airflow_bounds
from ev_climate_plant.observation import Observation
from ev_climate_ros.status import RULE, LayerStatus

from .parameters import Parameters
from .plausibility import finite_observation

_COOLANT, _AIRFLOW = INPUT.slice("coolant"), INPUT.slice("airflow")


class RuleParams(Parameters):
    """Rule-based tuning (assumptions: the paper gives the rule, not its numbers).

    Attributes:
        t_bound_min_c: T_bound,min, battery temperature that ends battery priority [degC];
            15 degC is the low end of the usual 15-35 degC Li-ion window.
        hysteresis_k: battery priority resumes below T_bound,min - hysteresis [K].
        high_flow_kg_s: flow of the prioritised branch [kg/s] (0.25 of the 0.3 max).
        low_flow_kg_s: flow of the other branch [kg/s]; 0.25 + 0.1 stays below the 0.4 pump max.
        boost_share: extra share of the total air for a boarding passenger's section [-].
        boost_hold_s: how long the boost lasts after boarding [s].
        coolant_slew_kg_s2: coolant flow rate limit [kg/s per s]; equals the upper MPC's
            default du bound (0.25 x 0.3 kg/s per 10 s).
        air_slew_kg_s2: airflow rate limit [kg/s per s]; equals the lower MPC's default
            (0.1 x total per 2 s with 0.1 kg/s total).
    """

    t_bound_min_c: float = 15.0
    hysteresis_k: float = Field(0.5, ge=0)
    high_flow_kg_s: float = Field(0.25, ge=0)
    low_flow_kg_s: float = Field(0.10, ge=0)
    boost_share: float = Field(0.15, ge=0, le=1)
    boost_hold_s: float = Field(300.0, ge=0)
    coolant_slew_kg_s2: float = Field(0.0075, gt=0)
    air_slew_kg_s2: float = Field(0.005, gt=0)


class CoolantRule:
    """Eq. (6) with hysteresis: returns [m_b, m_c] targets [kg/s]."""

    def __init__(self, params: RuleParams) -> None:
        self.params = params
        self.battery_first = True

    def target(self, t_bat_c: float) -> np.ndarray:
        """Target flows for the measured battery temperature [degC]."""
        pr = self.params
        if self.battery_first and t_bat_c >= pr.t_bound_min_c:
            self.battery_first = False
        elif not self.battery_first and t_bat_c < pr.t_bound_min_c - pr.hysteresis_k:
            self.battery_first = True
        hi, lo = pr.high_flow_kg_s, pr.low_flow_kg_s
        return np.array([hi, lo]) if self.battery_first else np.array([lo, hi])

    def target_for(self, obs: Observation) -> np.ndarray:
        """Target flows for an observation (the upper layer's safe rule) [kg/s]."""
        return self.target(obs.state("t_bat"))


class RuleBased:
    """Rule-based baseline controller: ``step(obs) -> (u6, status)``."""

    def __init__(self, vehicle: Any, scenario: Any, params: RuleParams | None = None) -> None:
        self.params = params or RuleParams()
        self.vehicle, self.scenario = vehicle, scenario
        self.total = float(scenario.blower_flow_kg_s)
        self.nominal = nominal_airflow(scenario)
        self.c_lb, self.c_ub, _ = coolant_bounds(vehicle)
        self.a_lb, self.a_ub = section_airflow_bounds(vehicle)
        self.coolant = CoolantRule(self.params)
        self._occupants: Optional[np.ndarray] = None
        self._boost_until = np.full(N_SECTIONS, -np.inf)
        self._last: Optional[np.ndarray] = None
        self.rejected = 0

    def air_target(self, obs: Observation) -> np.ndarray:
        """Nominal split plus the boost of sections whose occupants increased [kg/s]."""
        occ = np.asarray(obs.occupants, float)
        if self._occupants is not None:
            boarded = occ > self._occupants
            self._boost_until[boarded] = obs.t_s + self.params.boost_hold_s
        self._occupants = occ
        boosted = obs.t_s < self._boost_until
        if not boosted.any():
            return self.nominal.copy()
        share = np.asarray(self.scenario.nominal_split, float)
        extra = self.params.boost_share * boosted / boosted.sum()
        # The boost is taken from the other sections in proportion to their nominal share.
        others = share * ~boosted
        share = share + extra - self.params.boost_share * others / max(others.sum(), 1e-12)
        return self.total * np.clip(share, 0.0, 1.0)

    def step(self, obs: Observation) -> tuple[np.ndarray, LayerStatus]:
        """Command in INPUT order [m_b, m_c, m_a1..m_a4] [kg/s] and status for one plant step."""
        dt = float(self.scenario.step_s)
        if not finite_observation(obs):
            self.rejected += 1
            u = self._last if self._last is not None else np.concatenate([[0, 0], self.nominal])
            return u.copy(), self._status()
        prev = np.asarray(obs.u_applied, float)
        pr = self.params
        m = rate_limited(self.coolant.target_for(obs), prev[_COOLANT],
                         np.full(2, pr.coolant_slew_kg_s2 * dt), self.c_lb, self.c_ub)
        a = rate_limited(self.air_target(obs), prev[_AIRFLOW], np.full(N_SECTIONS, pr.air_slew_kg_s2 * dt),
                         self.a_lb, self.a_ub, self.total)
        self._last = np.concatenate([m, a])
        return self._last.copy(), self._status()

    def _status(self) -> LayerStatus:
        return LayerStatus("rule_based", "rule", True, RULE, rejected_inputs=self.rejected)
