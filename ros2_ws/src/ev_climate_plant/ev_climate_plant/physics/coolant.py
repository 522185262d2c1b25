"""Coolant loop: four well-mixed nodes between heater, cabin heat exchanger and battery plate."""
from __future__ import annotations

import casadi as ca

from ..layouts import STATE, Layout
from ..vehicle_params import VehicleParams

#: Coolant nodes in the order of a coolant vector tc (the "coolant" group of STATE and LUMPED_STATE).
COOLANT_NODES = Layout(STATE.groups["coolant"])


def coolant_rhs(tc, m_b, m_c, q_heater, q_hx_cabin, q_hx_battery, t_amb, p: VehicleParams):
    """Coolant loop nodes Tc1..Tc4 (tc in ``COOLANT_NODES`` order) [K/s] (derived; the paper defers these equations to its prior work).

    Topology (paper, Fig. 1): pump -> heater HX (node 1, Tc1) -> 3-way valve -> cabin branch
    m_c through the cabin HX (node 2, Tc2) and battery branch m_b through the battery cold
    plate (node 3, Tc3) -> mixing point (node 4, Tc4) -> back to the heater. Each node is a
    well-mixed coolant mass M_k c_c; advection carries m c_c T between nodes, so all transport
    terms cancel in the sum and energy is conserved. Each node loses UA_loss (T_ck - T_amb).

        M1 c dTc1/dt = (m_b + m_c) c (Tc4 - Tc1) + Q_heater
        M2 c dTc2/dt = m_c c (Tc1 - Tc2) - Gamma_HX (Tc2 - T_ha)
        M3 c dTc3/dt = m_b c (Tc1 - Tc3) - UA_bat (Tc3 - T_bat)
        M4 c dTc4/dt = m_c c (Tc2 - Tc4) + m_b c (Tc3 - Tc4)

    Returns (dTc (4), q_loss [W]).
    """
    c = p.coolant_cp_j_kg_k
    m = p.coolant_node_mass_kg
    n = COOLANT_NODES.size
    tc1, tc2, tc3, tc4 = (tc[COOLANT_NODES.index(name)] for name in ("tc1", "tc2", "tc3", "tc4"))
    loss = [p.coolant_loss_ua_w_k * (tc[k] - t_amb) for k in range(n)]
    q = [
        (m_b + m_c) * c * (tc4 - tc1) + q_heater,
        m_c * c * (tc1 - tc2) - q_hx_cabin,
        m_b * c * (tc1 - tc3) - q_hx_battery,
        m_c * c * (tc2 - tc4) + m_b * c * (tc3 - tc4),
    ]
    d = [(q[k] - loss[k]) / (m[k] * c) for k in range(n)]
    return ca.vertcat(*d), sum(loss)
