"""Heat pump + PTC heater with its one operating rule, and the blower/pump electric power."""
from __future__ import annotations

from ..vehicle_params import VehicleParams
from .smooth import smooth_min, softplus


def heat_pump(tc1, t_amb, p: VehicleParams):
    """Heater (heat pump first, PTC for the rest) and its ONE operating rule [W].

    Rule (the same for every controller, it lives in the plant): proportional tracking of the
    coolant supply target, Q = sat(K (T_target - T_c1), 0, Q_hp,max + Q_ptc,max), with smooth
    saturations. The heat pump covers min(Q, Q_hp,max), the PTC the remainder.
    Heat pump capacity and COP are affine in ambient around the published point (3.1 kW at
    COP 3.3, -10 degC); the PTC turns electric power into heat with ptc_efficiency.

    Returns (q_total, q_hp, q_ptc, p_elec, cop_hp) in [W], [W], [W], [W], [-].
    """
    w = p.heater_smoothing_w
    d_amb = t_amb - p.hp_ref_ambient_c
    q_hp_max = softplus(p.hp_capacity_ref_w + p.hp_capacity_slope_w_k * d_amb, w)
    cop_hp = 1.0 + softplus(p.hp_cop_ref - 1.0 + p.hp_cop_slope_per_k * d_amb, 0.05)  # COP >= 1
    demand = softplus(p.heater_gain_w_k * (p.coolant_supply_target_c - tc1), w)
    q_total = smooth_min(demand, q_hp_max + p.ptc_capacity_w, w)
    q_ptc = softplus(q_total - q_hp_max, w)
    q_hp = q_total - q_ptc
    p_elec = q_hp / cop_hp + q_ptc / p.ptc_efficiency
    return q_total, q_hp, q_ptc, p_elec, cop_hp

def auxiliary_electric(m_b, m_c, m_a_total, p: VehicleParams):
    """Blower + pump electric power [W], proportional to flow (assumption)."""
    p_pump = p.pump_power_w * (m_b + m_c) / p.pump_flow_max_kg_s
    p_blower = p.blower_power_w * m_a_total / p.blower_nominal_flow_kg_s
    return p_pump + p_blower
