"""Coolant heat pump map + PTC heater with its flow interlock and one operating rule, and the
blower/pump electric power."""
from __future__ import annotations

from typing import NamedTuple

from ..vehicle_params import VehicleParams
from .properties import KELVIN
from .smooth import smooth_min, softplus


class HeaterPowers(NamedTuple):
    """Heat and electric power of the heater [W] (CasADi expressions or numbers)."""

    q: object           # heat into the coolant, heat pump + PTC [W]
    q_hp: object        # heat pump share [W]
    q_ptc: object       # PTC share [W]
    p_hp_elec: object   # heat pump electric power q_hp / COP [W]
    p_ptc_elec: object  # PTC electric power q_ptc / ptc_efficiency [W]
    cop_hp: object      # heat pump COP at the operating point [-]

    @property
    def p_elec(self):
        """Heater electric power, heat pump + PTC [W]."""
        return self.p_hp_elec + self.p_ptc_elec


def heat_pump_map(t_amb, t_supply, p: VehicleParams):
    """Coolant (secondary-loop) heat pump at full speed: heating capacity [W] and COP [-].

    COP: a fixed fraction eta of the Carnot COP between the condensing temperature
    T_cond = T_supply + dT_cond and the evaporating temperature T_evap = T_amb - dT_evap,
        COP = eta (T_cond + 273.15) / (T_cond - T_evap),   1 <= COP <= COP_max (smooth),
    with the lift T_cond - T_evap kept >= 5 K (smooth), so the COP falls as the coolant supply
    temperature rises and as the ambient falls.
    Capacity: affine in ambient and supply temperature around the reference point,
        Q_max = Q_ref (1 + k_amb (T_amb - T_amb,ref) - k_sup (T_supply - T_sup,ref)) >= 0 (smooth).
    Parameter sources: the hp_* fields of ``VehicleParams``.
    """
    t_cond = t_supply + p.hp_condenser_approach_k
    lift = 5.0 + softplus(t_cond - (t_amb - p.hp_evaporator_approach_k) - 5.0, 1.0)
    cop = smooth_min(p.hp_carnot_efficiency * (t_cond + KELVIN) / lift, p.hp_cop_max, 0.05)
    cop = 1.0 + softplus(cop - 1.0, 0.02)                        # never worse than the PTC
    rel = (1.0 + p.hp_capacity_ambient_slope_per_k * (t_amb - p.hp_ref_ambient_c)
           - p.hp_capacity_supply_slope_per_k * (t_supply - p.hp_ref_supply_c))
    return p.hp_capacity_ref_w * softplus(rel, 0.01), cop


def heater_interlock(m_flow, p: VehicleParams):
    """Flow interlock of the coolant heaters [-]: 0 at zero pump flow, -> 1 above the threshold.

    A coolant heater must not fire into stagnant coolant (a flow switch / the HVAC controller
    disables it). Smooth gate g = m^2 / (m^2 + m_min^2): exactly 0 at m = 0, 0.5 at m_min,
    0.96 at 5 m_min, differentiable everywhere (no if_else in the predictors).
    """
    m2 = m_flow * m_flow
    return m2 / (m2 + p.heater_min_flow_kg_s ** 2)


def heater(tc1, t_amb, m_flow, p: VehicleParams) -> HeaterPowers:
    """Heater (heat pump first, PTC for the rest) and its ONE operating rule [W].

    Rule (the same for every controller, it lives in the plant): proportional tracking of the
    coolant supply target, Q = g(m) sat(K (T_target - T_c1), 0, Q_hp,max + Q_ptc,max), with
    smooth saturations and g the flow interlock (``heater_interlock``; m = pump flow through
    the heater HX). The heat pump covers min(Q, Q_hp,max) at the COP of ``heat_pump_map``
    evaluated at the actual supply temperature T_c1, the PTC the remainder at ptc_efficiency.
    Returns the heat and electric powers (``HeaterPowers``).
    """
    w = p.heater_smoothing_w
    q_hp_max, cop_hp = heat_pump_map(t_amb, tc1, p)
    demand = softplus(p.heater_gain_w_k * (p.coolant_supply_target_c - tc1), w)
    q_total = heater_interlock(m_flow, p) * smooth_min(demand, q_hp_max + p.ptc_capacity_w, w)
    q_ptc = softplus(q_total - q_hp_max, w)
    q_hp = q_total - q_ptc
    return HeaterPowers(q_total, q_hp, q_ptc, q_hp / cop_hp, q_ptc / p.ptc_efficiency, cop_hp)


def pump_electric(m_b, m_c, p: VehicleParams):
    """Coolant pump electric power [W], proportional to the total flow (assumption)."""
    return p.pump_power_w * (m_b + m_c) / p.pump_flow_max_kg_s


def blower_electric(m_a_total, p: VehicleParams):
    """Blower electric power [W], proportional to the total inflow air (assumption)."""
    return p.blower_power_w * m_a_total / p.blower_nominal_flow_kg_s
