"""Cabin: sections, body and heated air (paper eq. 1-3), the heat exchanger and the door exchange."""
from __future__ import annotations

import casadi as ca

from ..vehicle_params import VehicleParams
from .geometry import CabinGeometry
from .properties import GRAVITY, KELVIN, air_density
from .smooth import smooth_abs


def outer_htc(speed_m_s):
    """Body-to-ambient convection coefficient [W/(m^2 K)], [4ZVC]: h = 1.163 (4 + 10 sqrt(v)).

    v in m/s (the source writes sqrt(v_kmh / 3.6)); 1.163 converts kcal/(m^2 h K) to W/(m^2 K).
    sqrt(|v|) is smoothed near standstill ((v^2 + 0.01)^(1/4)) so its derivative stays finite.
    """
    return 1.163 * (4.0 + 10.0 * (speed_m_s * speed_m_s + 0.01) ** 0.25)


def door_exchange_flow(t_in_c, t_amb_c, p: VehicleParams):
    """Ambient air mass flow entering an open car door [kg/s], [BS62] / ASHRAE doorway infiltration.

    Buoyancy-driven two-way flow through a rectangular opening of width W and height H:
        V = (C_d W H / 3) sqrt(g H |dT| / T_mean)          [m^3/s]
    times an effective open fraction (door_flow_factor, assumption) and the ambient density.
    An equal mass of cabin air leaves, so the section loses m c_a (T_in - T_amb).
    """
    dT = smooth_abs(t_in_c - t_amb_c, 0.1)
    t_mean_k = 0.5 * (t_in_c + t_amb_c) + KELVIN
    v_dot = (p.door_discharge_coefficient * p.door_width_m * p.door_height_m / 3.0
             * ca.sqrt(GRAVITY * p.door_height_m * dT / t_mean_k))
    return p.door_flow_factor * air_density(t_amb_c, p) * v_dot


def door_inflows(t_s, t_amb, door_open, door_spill, geom: CabinGeometry, p: VehicleParams):
    """Ambient air entering each section through open doors [kg/s] (n = 4 vector).

    Door k lets in m_k = door_open_k * door_exchange_flow(T_sk); a share spill[k, i] of it is
    carried to section i once the delayed gate door_spill_i is set (transport delay, paper: ~3 s),
    the rest stays in section k. Each section loses m_in,i c_a (T_si - T_amb): mass and energy
    are conserved because the same mass of section air leaves through the doorway.
    """
    n = geom.n
    inflow = [0] * n
    for k in range(n):
        m_k = door_open[k] * door_exchange_flow(t_s[k], t_amb, p)
        kept = 1
        for i in range(n):
            if i != k and geom.spill[k, i] > 0:
                share = geom.spill[k, i] * door_spill[i]
                inflow[i] = inflow[i] + share * m_k
                kept = kept - share
        inflow[k] = inflow[k] + kept * m_k
    return ca.vertcat(*inflow)


def cabin_rhs(t_s, t_cb, t_ha, m_a, t_c2, t_amb, speed, q_occ, q_sol, m_door, geom: CabinGeometry):
    """Sections, cabin body and heated air (paper eq. 1-3, generic over n sections).

    Args (CasADi column vectors of length n where noted): t_s (n) section temperatures [degC],
    t_cb body [degC], t_ha heated air [degC], m_a (n) inflow air [kg/s], t_c2 coolant after the
    cabin HX [degC], t_amb [degC], speed [m/s], q_occ (n) occupant heat [W], q_sol solar heat
    into the body [W], m_door (n) ambient air entering through doors [kg/s].

    Returns (dT_s (n), dT_cb, dT_ha, powers) with powers a dict of [W] terms.

    Deviation from the paper: eq. (1) uses alpha_cab for the air side and alpha_cb for the body
    side of the same interface; here ONE inner conductance alpha_in A_cb,i is used on both sides
    so that the heat leaving the air equals the heat entering the body (energy conservation).
    Eq. (1)'s body-to-ambient term uses the speed-dependent outer coefficient h(v) A_out.
    The heated-air inlet is the flow-weighted mean of the sections (recirculation).
    """
    n = geom.n
    c_a = geom.c_a
    q_body = [geom.inner_ua_w_k[i] * (t_cb - t_s[i]) for i in range(n)]   # body -> section i
    q_door = [m_door[i] * c_a * (t_s[i] - t_amb) for i in range(n)]       # lost through doors
    dts = []
    for i in range(n):
        q_inflow = m_a[i] * c_a * (t_ha - t_s[i])                         # eq. (3): m_a,i c_a (T_ha - T_si)
        q_mix = 0
        for j in range(n):
            if j != i and geom.exchange_kg_s[i, j] > 0:
                q_mix = q_mix + geom.exchange_kg_s[i, j] * c_a * (t_s[j] - t_s[i])
        q_add = q_occ[i] - q_door[i] + q_mix                              # eq. (3): Q_add,i
        dts.append((q_body[i] + q_inflow + q_add) / geom.capacity_j_k[i])
    q_outer = outer_htc(speed) * geom.outer_area_m2 * (t_cb - t_amb)      # body -> ambient
    d_tcb = (-sum(q_body) - q_outer + q_sol) / geom.body_capacity_j_k     # eq. (1b), body
    q_hx = hx_heat(t_c2, t_ha, geom.hx_conductance_w_k)                       # eq. (2): Gamma_HX (T_c2 - T_ha)
    q_return = sum(m_a[i] * c_a * (t_s[i] - t_ha) for i in range(n))      # eq. (2): m_a c_a (T_ret - T_ha)
    d_tha = (q_return + q_hx) / geom.heated_air_capacity_j_k
    powers = {
        "q_outer": q_outer,
        "q_door": ca.vertcat(*q_door),
        "q_door_total": sum(q_door),
        "q_hx_cabin": q_hx,
        "q_occ_total": sum(q_occ[i] for i in range(n)),
        "q_sol": q_sol,
    }
    return ca.vertcat(*dts), d_tcb, d_tha, powers


def hx_heat(t_c2, t_ha, conductance: float):
    """Cabin heat exchanger duty Gamma_HX (T_c2 - T_ha) [W] (paper eq. 2)."""
    return conductance * (t_c2 - t_ha)
