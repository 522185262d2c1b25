"""Cabin: section air, section interior, shell and heated air (paper eq. 1-3), the heat exchanger, the
fresh-air share and the door exchange."""
from __future__ import annotations

import casadi as ca

from ..vehicle_params import VehicleParams
from .geometry import CabinGeometry, may_be_nonzero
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
            if i != k and may_be_nonzero(geom.spill[k, i]):
                share = geom.spill[k, i] * door_spill[i]
                inflow[i] = inflow[i] + share * m_k
                kept = kept - share
        inflow[k] = inflow[k] + kept * m_k
    return ca.vertcat(*inflow)


def interior_rhs(t_s, t_i, q_sol, geom: CabinGeometry):
    """Interior nodes (seats, trim, dashboard share of each section) [K/s].

        C_ii dT_ii/dt = (h A)_int,i (T_si - T_ii) + share_i Q_sol

    The interior is insulated from outside (its only path is its section's air), so it warms
    towards the cabin temperature; the solar heat transmitted by the glazing is absorbed here.
    Returns (dT_i (n), q_to_air: list of n interior -> section air heat flows [W]).
    """
    q_to_air = [geom.interior_ua_w_k[i] * (t_i[i] - t_s[i]) for i in range(geom.n)]
    d = [(geom.solar_share[i] * q_sol - q_to_air[i]) / geom.interior_capacity_j_k[i] for i in range(geom.n)]
    return ca.vertcat(*d), q_to_air


def shell_rhs(t_s, t_cb, t_amb, speed, geom: CabinGeometry):
    """Shell and glazing node T_cb (the paper's cabin body, eq. 1b) [K/s].

        C_cb dT_cb/dt = sum_i alpha_in A_cb,i (T_si - T_cb) - h(v) A_out (T_cb - T_amb)

    Deviation from the paper: eq. (1) uses alpha_cab for the air side and alpha_cb for the body
    side of the same interface; here ONE inner conductance alpha_in A_cb,i is used on both sides
    so that the heat leaving the air equals the heat entering the shell (energy conservation).
    Returns (dT_cb, q_to_air: list of n shell -> section air flows [W], q_outer shell -> ambient [W]).
    """
    q_to_air = [geom.inner_ua_w_k[i] * (t_cb - t_s[i]) for i in range(geom.n)]
    q_outer = outer_htc(speed) * geom.outer_area_m2 * (t_cb - t_amb)
    return (-sum(q_to_air) - q_outer) / geom.body_capacity_j_k, q_to_air, q_outer


def hvac_inlet(m_a, t_s, t_ha, t_amb, geom: CabinGeometry):
    """Air entering the heated-air node: (1 - f) recirculated section air + f outside air.

    The HVAC draws sum_i m_a,i; the recirculated part (1 - f) m_a,i leaves section i at T_si,
    the fresh part f m_a,i comes from outside and the same mass of cabin air leaves through the
    body leaks at the section temperatures. The section equations do not change (every section
    gets m_a,i at T_ha and loses m_a,i at T_si either way).
    Returns (q_in [W], the enthalpy flow into the heated-air node relative to T_ha;
    q_vent [W] = f sum_i m_a,i c_a (T_si - T_amb), the ventilation loss).
    """
    f, c_a = geom.fresh_air_fraction, geom.c_a
    q_in = sum(m_a[i] * c_a * ((1.0 - f) * t_s[i] + f * t_amb - t_ha) for i in range(geom.n))
    q_vent = sum(f * m_a[i] * c_a * (t_s[i] - t_amb) for i in range(geom.n))
    return q_in, q_vent


def cabin_rhs(t_s, t_i, t_cb, t_ha, m_a, t_c2, t_amb, speed, q_occ, q_sol, m_door, geom: CabinGeometry):
    """Section air, section interior, shell and heated air (paper eq. 1-3, generic over n sections).

    Args (CasADi column vectors of length n where noted): t_s (n) section air [degC], t_i (n)
    section interior [degC], t_cb shell [degC], t_ha heated air [degC], m_a (n) inflow air
    [kg/s], t_c2 coolant after the cabin HX [degC], t_amb [degC], speed [m/s], q_occ (n)
    occupant heat [W], q_sol solar heat transmitted by the glazing [W], m_door (n) ambient air
    entering through doors [kg/s].

    Section air (paper eq. 3 with Q_add = occupants - door + inter-section exchange, and the
    body term split into the shell and the section's own interior):
        m_si c_a dT_si/dt = m_a,i c_a (T_ha - T_si) + (h A)_int,i (T_ii - T_si)
                            + alpha_in A_cb,i (T_cb - T_si) + sum_j x_ij c_a (T_sj - T_si)
                            + Q_occ,i - m_door,i c_a (T_si - T_amb)
    Heated air (eq. 2, with the fresh-air share of ``hvac_inlet``):
        m_a c_a dT_ha/dt = sum_i m_a,i c_a ((1 - f) T_si + f T_amb - T_ha) + Gamma_HX (T_c2 - T_ha)
    The node is the air leaving the exchanger; its capacity is the paper's m_a c_a (the cabin's air,
    ``CabinGeometry.heated_air_capacity_j_k``), which only sets how fast T_ha follows: a lag
    m_a c_a / (Gamma_HX + sum_i m_a,i c_a) of ~7 s at the default 0.1 kg/s. The air actually in
    the HVAC box and ducts (~15 L, ~18 J/K: assumption) would make that lag ~0.04 s, below the
    explicit RK4 steps of every model (0.1 s plant, 2.5 s upper-layer predictor), which would
    then be unstable. The heat the node stores is small (0.04 kWh per 40 K): quartering the
    capacity shortens scripts/validate's warm-up by ~1 % and its energy by ~2 % and moves no other
    row by more than 0.3 % (tested), well inside the published figures' precision.

    Returns (dT_s (n), dT_i (n), dT_cb, dT_ha, powers) with powers a dict of [W] terms.
    """
    n = geom.n
    c_a = geom.c_a
    dti, q_int = interior_rhs(t_s, t_i, q_sol, geom)
    d_tcb, q_shell, q_outer = shell_rhs(t_s, t_cb, t_amb, speed, geom)
    q_door = [m_door[i] * c_a * (t_s[i] - t_amb) for i in range(n)]       # lost through doors
    dts = []
    for i in range(n):
        q_inflow = m_a[i] * c_a * (t_ha - t_s[i])                         # eq. (3): m_a,i c_a (T_ha - T_si)
        q_mix = 0
        for j in range(n):
            if j != i and may_be_nonzero(geom.exchange_kg_s[i, j]):
                q_mix = q_mix + geom.exchange_kg_s[i, j] * c_a * (t_s[j] - t_s[i])
        q_add = q_occ[i] - q_door[i] + q_mix                              # eq. (3): Q_add,i
        dts.append((q_int[i] + q_shell[i] + q_inflow + q_add) / geom.capacity_j_k[i])
    q_hx = hx_heat(t_c2, t_ha, geom.hx_conductance_w_k)                   # eq. (2): Gamma_HX (T_c2 - T_ha)
    q_in, q_vent = hvac_inlet(m_a, t_s, t_ha, t_amb, geom)
    d_tha = (q_in + q_hx) / geom.heated_air_capacity_j_k
    powers = {
        "q_outer": q_outer + q_vent,                                      # shell + ventilation -> ambient
        "q_vent": q_vent,
        "q_door": ca.vertcat(*q_door),
        "q_door_total": sum(q_door),
        "q_hx_cabin": q_hx,
        "q_occ_total": sum(q_occ[i] for i in range(n)),
        "q_sol": q_sol,
    }
    return ca.vertcat(*dts), dti, d_tcb, d_tha, powers


def hx_heat(t_c2, t_ha, conductance: float):
    """Cabin heat exchanger duty Gamma_HX (T_c2 - T_ha) [W] (paper eq. 2); its effectiveness is
    ``hx_effectiveness``."""
    return conductance * (t_c2 - t_ha)


def hx_effectiveness(m_air_kg_s, conductance_w_k: float, c_a: float):
    """Effectiveness [-] of the cabin heat exchanger as the model computes it, at air flow m [kg/s].

    The heated-air node is well mixed (paper eq. 2): at steady state
    m c_a (T_ha - T_in) = Gamma (T_c2 - T_ha), so T_ha - T_in = eps (T_c2 - T_in) with
        eps = Gamma / (Gamma + m c_a),
    relative to the coolant leaving the exchanger (T_c2). It is not 1 - exp(-Gamma / (m c_a)),
    the effectiveness of air flowing through an exchanger at a uniform coolant temperature (plug
    flow, a coolant capacity flow much larger than the air's), which one well-mixed node cannot
    represent: for the same Gamma that would be higher (0.98 instead of 0.80 at NTU = 4).
    """
    return conductance_w_k / (conductance_w_k + m_air_kg_s * c_a)
