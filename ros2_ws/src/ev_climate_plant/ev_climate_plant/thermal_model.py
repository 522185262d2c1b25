"""Physics of the EV cabin, coolant loop, heaters and battery as CasADi expressions.

The single source of truth for the physics: the plant simulator (``PlantModel``), the upper
layer predictor (``LumpedModel``, the paper's X_H) and the lower layer predictor
(``SectionModel``, the paper's X_L and f_open) are all assembled from the same component
functions below (``cabin_rhs``, ``coolant_rhs``, ``battery_rhs``, ``heat_pump``,
``door_exchange_flow``, ...), generic over the number of cabin sections.

References
    [paper]  Nam et al., "Hierarchical Climate Control Strategy for Electric Vehicles with
             Door-Opening Consideration", section II (eq. 1-3 of the cabin; eq. numbers below).
    [BS62]   Brown & Solvason (1962), natural convection through rectangular openings;
             also ASHRAE Handbook - Refrigeration, "infiltration through doorways".
    [Raj11]  Rajamani, Vehicle Dynamics and Control (2011), longitudinal dynamics.
    [4ZVC]   fourZoneVehicleCab (PyPI), external convection h(v).
    Parameter sources: see the field descriptions of ``config.VehicleParams``.

Conventions: temperatures in degC inside the model (differences only, except where Kelvin is
needed and converted explicitly), flows in kg/s, powers in W, state of charge in [0, 1].
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .config import VehicleParams
from .observation import INPUT_NAMES, STATE_NAMES

__all__ = [
    "DISTURBANCE_NAMES", "OUTPUT_NAMES", "ENERGY_NAMES",
    "LUMPED_STATE_NAMES", "LUMPED_INPUT_NAMES", "LUMPED_DISTURBANCE_NAMES",
    "SECTION_STATE_NAMES", "SECTION_INPUT_NAMES", "SECTION_DISTURBANCE_NAMES",
    "PlantModel", "LumpedModel", "SectionModel", "CabinGeometry",
    "lumped_state", "section_state", "section_capacities", "plant_capacities", "stored_energy",
    "cabin_geometry", "cabin_rhs", "coolant_rhs", "battery_rhs", "battery_electrics", "heat_pump",
    "hx_heat", "door_exchange_flow", "door_inflows", "auxiliary_electric", "outer_htc", "air_density",
    "traction_power", "softplus", "smooth_min", "smooth_abs", "rk4_step_function",
]

KELVIN = 273.15
GRAVITY = 9.81          # [m/s^2]
R_AIR = 287.05          # specific gas constant of dry air [J/(kg K)]
R_GAS = 8.314           # universal gas constant [J/(mol K)]

DISTURBANCE_NAMES: tuple[str, ...] = (
    "t_amb",            # ambient temperature [degC]
    "speed",            # vehicle speed [m/s]
    "p_traction",       # traction electric power at the battery terminals [W], + discharge, - regen
    "q_occ1", "q_occ2", "q_occ3", "q_occ4",   # occupant sensible heat per section [W]
    "q_sol",            # solar heat absorbed by the cabin body [W]
    "door_open1", "door_open2", "door_open3", "door_open4",      # door of section i open [0..1]
    "door_spill1", "door_spill2", "door_spill3", "door_spill4",  # plume of an open door reaches section i [0..1]
)
OUTPUT_NAMES: tuple[str, ...] = (
    "q_heater_w",           # heat pump + PTC heat into the coolant [W]
    "q_heat_pump_w",        # heat pump share [W]
    "q_ptc_w",              # PTC share [W]
    "p_heater_elec_w",      # heat pump + PTC electric power [W]
    "cop",                  # effective heater COP = q_heater / p_heater_elec [-]
    "p_hvac_elec_w",        # heater + blower + pump electric power [W]
    "i_bat_a",              # battery current [A], + discharge
    "v_oc_v",               # open-circuit voltage [V]
    "v_bat_v",              # terminal voltage [V]
    "r_bat_ohm",            # internal resistance [ohm]
    "p_bat_w",              # battery terminal power [W] = traction + hvac + auxiliary
    "p_joule_w",            # Joule heat I^2 R [W]
    "q_hx_cabin_w",         # coolant -> heated air through the cabin HX [W]
    "q_hx_battery_w",       # coolant -> battery [W]
    "q_door1_w", "q_door2_w", "q_door3_w", "q_door4_w",   # heat lost through the open door per section [W]
    "q_ambient_loss_w",     # body + coolant + battery losses to ambient [W]
    "m_door_kg_s",          # total ambient air entering through open doors [kg/s]
    "t_cab_c",              # capacity-weighted mean cabin temperature [degC]
    "t_return_c",           # flow-weighted mean of the sections (HX inlet) [degC]
)
# Power terms integrated alongside the state (RK4-consistent energy bookkeeping) [W] -> [J].
ENERGY_NAMES: tuple[str, ...] = (
    "heater_heat",          # heat pump + PTC heat into the coolant
    "heater_electric",      # heat pump + PTC electric
    "hvac_electric",        # heater + blower + pumps electric
    "traction_electric",    # traction at the battery terminals (regen negative)
    "auxiliary_electric",   # 12 V auxiliaries
    "battery_terminal",     # all electric energy drawn at the terminals
    "battery_chemical",     # V_oc * I (energy taken out of the cells)
    "joule_heat",           # I^2 R into the battery mass
    "solar_heat",
    "occupant_heat",
    "door_loss",            # sensible heat carried out through open doors
    "ambient_loss",         # body, coolant and battery losses to ambient
    "hx_cabin_heat",        # coolant -> heated air
    "hx_battery_heat",      # coolant -> battery
)

LUMPED_STATE_NAMES = ("tc1", "tc2", "tc3", "tc4", "t_ha", "t_cab", "t_cb", "t_bat", "soc")
LUMPED_INPUT_NAMES = ("m_b", "m_c")
LUMPED_DISTURBANCE_NAMES = ("t_amb", "speed", "p_traction", "q_occ_total", "q_sol", "m_a_total")
SECTION_STATE_NAMES = ("t_s1", "t_s2", "t_s3", "t_s4", "t_ha", "t_cb")
SECTION_INPUT_NAMES = ("m_a1", "m_a2", "m_a3", "m_a4")
SECTION_DISTURBANCE_NAMES = (
    "t_amb", "speed", "tc2", "q_occ1", "q_occ2", "q_occ3", "q_occ4", "q_sol",
    "door_open1", "door_open2", "door_open3", "door_open4",
    "door_spill1", "door_spill2", "door_spill3", "door_spill4",
)

_IX = {n: i for i, n in enumerate(STATE_NAMES)}
_ID = {n: i for i, n in enumerate(DISTURBANCE_NAMES)}
_SECTIONS = slice(_IX["t_s1"], _IX["t_s4"] + 1)
_COOLANT = slice(_IX["tc1"], _IX["tc4"] + 1)


# --------------------------------------------------------------------------------------------
# Smooth helpers (the predictors are differentiated by NLP solvers: no if_else)
# --------------------------------------------------------------------------------------------
def softplus(z, width: float):
    """Smooth max(z, 0) with transition width ``width`` (same unit as z); overflow-safe form."""
    s = z / width
    return width * (ca.fmax(s, 0) + ca.log1p(ca.exp(-ca.fabs(s))))


def smooth_min(a, b, width: float):
    """Smooth min(a, b) = a - softplus(a - b); exact far from a = b."""
    return a - softplus(a - b, width)


def smooth_abs(z, width: float):
    """Smooth |z| = sqrt(z^2 + width^2) >= width > 0, so that sqrt(smooth_abs) stays differentiable."""
    return ca.sqrt(z * z + width * width)


# --------------------------------------------------------------------------------------------
# Geometry shared by the cabin models
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CabinGeometry:
    """Numeric cabin description for n sections (n = 4 plant/lower layer, n = 1 lumped)."""

    capacity_j_k: np.ndarray        # C_si: section air + air-coupled interior [J/K]
    inner_ua_w_k: np.ndarray        # alpha_in * A_cb,i [W/K]
    exchange_kg_s: np.ndarray       # symmetric inter-section mass exchange, zero diagonal [kg/s]
    spill: np.ndarray               # spill[k, i]: share of the plume of door k reaching section i [-]
    heated_air_capacity_j_k: float  # m_a c_a of the heated air node, as in paper eq. (2) [J/K]
    body_capacity_j_k: float        # m_cb c_cb [J/K]
    hx_conductance_w_k: float       # Gamma_HX [W/K]
    outer_area_m2: float            # A_out [m^2]
    c_a: float                      # c_a [J/(kg K)]

    @property
    def n(self) -> int:
        return len(self.capacity_j_k)


def section_capacities(p: VehicleParams) -> np.ndarray:
    """C_si = m_si c_a + share of the interior capacity [J/K].

    Assumption: seats and trim near each section exchange heat with its air fast enough to act
    as part of the section's capacity; without it a 30 s door opening would drop a 0.9 kg air
    section to ambient within seconds, which the paper's measurements do not show.
    """
    frac = np.asarray(p.section_air_fractions, dtype=float)
    return frac * (p.cabin_air_mass_kg * p.air_cp_j_kg_k + p.interior_capacity_j_k)


def _exchange_matrix(p: VehicleParams) -> np.ndarray:
    """Symmetric air exchange [kg/s]: side (1-2, 3-4) > front-back (1-3, 2-4) > diagonal (1-4, 2-3)."""
    x = np.zeros((4, 4))
    pairs = {(0, 1): p.exchange_side_kg_s, (2, 3): p.exchange_side_kg_s,
             (0, 2): p.exchange_front_back_kg_s, (1, 3): p.exchange_front_back_kg_s,
             (0, 3): p.exchange_diagonal_kg_s, (1, 2): p.exchange_diagonal_kg_s}
    for (i, j), m in pairs.items():
        x[i, j] = x[j, i] = m
    return x


def _spill_matrix(p: VehicleParams) -> np.ndarray:
    """spill[k, i]: share of the cold plume entering at door k that reaches section i != k."""
    s = np.zeros((4, 4))
    for k in range(4):
        for i in range(4):
            if i == k:
                continue
            same_row = (k // 2) == (i // 2)
            same_side = (k % 2) == (i % 2)
            s[k, i] = p.door_spill_side if same_row else (p.door_spill_front_back if same_side else p.door_spill_diagonal)
    total = s.sum(axis=1)
    if np.any(total > 1.0):
        s = s / np.maximum(total, 1.0)[:, None]
    return s


def cabin_geometry(p: VehicleParams, lumped: bool = False) -> CabinGeometry:
    """Four-section geometry, or its one-section aggregate (sums of capacities and areas)."""
    cap = section_capacities(p)
    ua = p.inner_htc_w_m2k * np.asarray(p.body_inner_area_m2, dtype=float)
    common = dict(
        heated_air_capacity_j_k=p.cabin_air_mass_kg * p.air_cp_j_kg_k,
        body_capacity_j_k=p.body_mass_kg * p.body_cp_j_kg_k,
        hx_conductance_w_k=p.hx_conductance_w_k,
        outer_area_m2=p.body_outer_area_m2,
        c_a=p.air_cp_j_kg_k,
    )
    if lumped:
        return CabinGeometry(np.array([cap.sum()]), np.array([ua.sum()]), np.zeros((1, 1)), np.zeros((1, 1)), **common)
    return CabinGeometry(cap, ua, _exchange_matrix(p), _spill_matrix(p), **common)


# --------------------------------------------------------------------------------------------
# Component functions
# --------------------------------------------------------------------------------------------
def outer_htc(speed_m_s):
    """Body-to-ambient convection coefficient [W/(m^2 K)], [4ZVC]: h = 1.163 (4 + 10 sqrt(v)).

    v in m/s (the source writes sqrt(v_kmh / 3.6)); 1.163 converts kcal/(m^2 h K) to W/(m^2 K).
    sqrt(|v|) is smoothed near standstill ((v^2 + 0.01)^(1/4)) so its derivative stays finite.
    """
    return 1.163 * (4.0 + 10.0 * (speed_m_s * speed_m_s + 0.01) ** 0.25)


def air_density(t_c, p: VehicleParams):
    """Ideal-gas air density [kg/m^3] at temperature t_c [degC]."""
    return p.air_pressure_pa / (R_AIR * (t_c + KELVIN))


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


def coolant_rhs(tc, m_b, m_c, q_heater, q_hx_cabin, q_hx_battery, t_amb, p: VehicleParams):
    """Coolant loop nodes Tc1..Tc4 [K/s] (derived; the paper defers these equations to its prior work).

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
    loss = [p.coolant_loss_ua_w_k * (tc[k] - t_amb) for k in range(4)]
    q = [
        (m_b + m_c) * c * (tc[3] - tc[0]) + q_heater,
        m_c * c * (tc[0] - tc[1]) - q_hx_cabin,
        m_b * c * (tc[0] - tc[2]) - q_hx_battery,
        m_c * c * (tc[1] - tc[3]) + m_b * c * (tc[2] - tc[3]),
    ]
    d = [(q[k] - loss[k]) / (m[k] * c) for k in range(4)]
    return ca.vertcat(*d), sum(loss)


def battery_electrics(soc, t_bat, p_terminal, p: VehicleParams):
    """Equivalent circuit V_oc(SOC) - R(T) I [V, ohm, A, W].

    V_oc: affine per-cell fit times the series count (assumption, see VehicleParams).
    R(T) = R_ref exp(E_a / R_gas (1/T - 1/T_ref)), Arrhenius-type rise at low temperature.
    Current from P = V_oc I - R I^2 (the physical, smaller root), written as
    I = 2 P / (V_oc + sqrt(V_oc^2 - 4 R P)) which is stable for P -> 0 and for regen (P < 0);
    the discriminant is smoothly kept >= 1 % of V_oc^2 (beyond the pack's power limit).

    Returns (i, v_oc, v_term, r, p_joule, p_chemical).
    """
    v_oc = p.battery_series_cells * (p.battery_ocv_cell_empty_v + p.battery_ocv_cell_slope_v * soc)
    t_k = t_bat + KELVIN
    t_ref_k = p.battery_resistance_ref_temp_c + KELVIN
    r = p.battery_resistance_ref_ohm * ca.exp(p.battery_activation_energy_j_mol / R_GAS * (1.0 / t_k - 1.0 / t_ref_k))
    disc_floor = 0.01 * v_oc * v_oc
    disc = disc_floor + softplus(v_oc * v_oc - 4.0 * r * p_terminal - disc_floor, 0.001 * v_oc * v_oc)
    i = 2.0 * p_terminal / (v_oc + ca.sqrt(disc))
    p_joule = r * i * i
    return i, v_oc, v_oc - r * i, r, p_joule, v_oc * i


def battery_rhs(t_bat, soc, tc3, i, p_joule, t_amb, p: VehicleParams):
    """Battery temperature [K/s] and SOC [1/s] with its heat flows [W].

        m_bat c_bat dT_bat/dt = UA_bat (Tc3 - T_bat) + I^2 R - UA_amb (T_bat - T_amb)
        dSOC/dt = -I / (3600 Q_Ah)

    Returns (dT_bat, dSOC, q_hx_battery, q_loss).
    """
    q_hx = p.battery_coolant_ua_w_k * (tc3 - t_bat)
    q_loss = p.battery_ambient_ua_w_k * (t_bat - t_amb)
    d_t = (q_hx + p_joule - q_loss) / (p.battery_mass_kg * p.battery_cp_j_kg_k)
    d_soc = -i / (3600.0 * p.battery_capacity_ah)
    return d_t, d_soc, q_hx, q_loss


def auxiliary_electric(m_b, m_c, m_a_total, p: VehicleParams):
    """Blower + pump electric power [W], proportional to flow (assumption)."""
    p_pump = p.pump_power_w * (m_b + m_c) / p.pump_flow_max_kg_s
    p_blower = p.blower_power_w * m_a_total / p.blower_nominal_flow_kg_s
    return p_pump + p_blower


def traction_power(speed_m_s: float, accel_m_s2: float, t_amb_c: float, p: VehicleParams) -> float:
    """Traction electric power at the battery terminals [W], + discharge, - regeneration.

    [Raj11]: F = m a + 1/2 rho c_d A v^2 + m g c_rr cos(theta) + m g sin(theta) (rolling
    resistance only while moving). Wheel power F v is limited to the motor power; driving
    draws F v / eta_drive, braking recovers eta_regen F v down to the regen power limit.
    Numeric (not CasADi): it is an exactly known disturbance computed by the simulator.
    """
    v = max(float(speed_m_s), 0.0)
    if v <= 0.0:
        return 0.0
    m = p.total_mass_kg
    rho = p.air_pressure_pa / (R_AIR * (t_amb_c + KELVIN))
    th = p.road_grade_rad
    force = (m * accel_m_s2 + 0.5 * rho * p.drag_coefficient * p.frontal_area_m2 * v * v
             + m * GRAVITY * p.rolling_resistance * np.cos(th) + m * GRAVITY * np.sin(th))
    p_wheel = float(np.clip(force * v, -p.motor_power_max_w, p.motor_power_max_w))
    if p_wheel >= 0.0:
        return p_wheel / p.drivetrain_efficiency
    return max(p_wheel * p.regen_efficiency, -p.regen_power_max_w)


# --------------------------------------------------------------------------------------------
# Integration
# --------------------------------------------------------------------------------------------
def rk4_step_function(ode: ca.Function, dt_s: float, substeps: int, name: str = "step") -> ca.Function:
    """(x, u, d) -> x after dt_s, classical RK4 with ``substeps`` equal substeps, u and d held."""
    if substeps < 1 or dt_s <= 0:
        raise ValueError("dt_s must be > 0 and substeps >= 1")
    x = ca.SX.sym("x", ode.size1_in(0))
    u = ca.SX.sym("u", ode.size1_in(1))
    d = ca.SX.sym("d", ode.size1_in(2))
    h = dt_s / substeps
    xk = x
    for _ in range(substeps):
        k1 = ode(xk, u, d)
        k2 = ode(xk + 0.5 * h * k1, u, d)
        k3 = ode(xk + 0.5 * h * k2, u, d)
        k4 = ode(xk + h * k3, u, d)
        xk = xk + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    # cse: common-subexpression elimination roughly halves the SX instructions of the unrolled RK4.
    return ca.Function(name, [x, u, d], [xk], ["x", "u", "d"], ["x_next"], {"cse": True})


class _Model:
    """Common helpers: ``ode`` (x, u, d) -> xdot and RK4 ``step_function``."""

    nx: int
    nu: int
    nd: int
    ode: ca.Function

    def step_function(self, dt_s: float, substeps: int) -> ca.Function:
        """(x, u, d) -> x_next after dt_s with RK4 substeps (u, d held over the step)."""
        return rk4_step_function(self.ode, dt_s, substeps, f"{type(self).__name__}_step")


# --------------------------------------------------------------------------------------------
# Full plant
# --------------------------------------------------------------------------------------------
class PlantModel(_Model):
    """Full plant: coolant loop, heated air, four sections, body, battery, SOC (STATE_NAMES)."""

    def __init__(self, p: VehicleParams) -> None:
        self.p = p
        self.geom = cabin_geometry(p)
        self.nx, self.nu, self.nd = len(STATE_NAMES), len(INPUT_NAMES), len(DISTURBANCE_NAMES)
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        d = ca.SX.sym("d", self.nd)
        xdot, outputs, powers = self._equations(x, u, d)
        self.ode = ca.Function("plant_ode", [x, u, d], [xdot], ["x", "u", "d"], ["xdot"])
        self.outputs = ca.Function("plant_outputs", [x, u, d], [ca.vertcat(*[outputs[n] for n in OUTPUT_NAMES])],
                                   ["x", "u", "d"], ["y"])
        self.power = ca.Function("plant_power", [x, u, d], [ca.vertcat(*[powers[n] for n in ENERGY_NAMES])],
                                 ["x", "u", "d"], ["p"])
        self.capacities = plant_capacities(p)

    def _equations(self, x, u, d):
        p, g = self.p, self.geom
        tc = x[_COOLANT]
        t_ha, t_s, t_cb = x[_IX["t_ha"]], x[_SECTIONS], x[_IX["t_cb"]]
        t_bat, soc = x[_IX["t_bat"]], x[_IX["soc"]]
        m_b, m_c, m_a = u[0], u[1], u[2:6]
        t_amb, speed, p_trac = d[_ID["t_amb"]], d[_ID["speed"]], d[_ID["p_traction"]]
        q_occ = d[_ID["q_occ1"]:_ID["q_occ4"] + 1]
        q_sol = d[_ID["q_sol"]]
        door_open = d[_ID["door_open1"]:_ID["door_open4"] + 1]
        door_spill = d[_ID["door_spill1"]:_ID["door_spill4"] + 1]

        m_door = door_inflows(t_s, t_amb, door_open, door_spill, g, p)
        dts, dtcb, dtha, cab = cabin_rhs(t_s, t_cb, t_ha, m_a, tc[1], t_amb, speed, q_occ, q_sol, m_door,
                                         g)
        itms = _itms(tc, t_bat, soc, m_b, m_c, ca.sum1(m_a), cab["q_hx_cabin"], t_amb, p_trac, p)
        xdot = ca.vertcat(itms["dtc"], dtha, dts, dtcb, itms["dt_bat"], itms["dsoc"])
        outputs = _common_outputs(itms, cab)
        outputs.update({f"q_door{i + 1}_w": cab["q_door"][i] for i in range(4)})
        outputs["m_door_kg_s"] = ca.sum1(m_door)
        outputs["t_cab_c"] = ca.dot(ca.DM(g.capacity_j_k), t_s) / float(g.capacity_j_k.sum())
        m_tot = ca.sum1(m_a)
        outputs["t_return_c"] = (ca.dot(m_a, t_s) + 1e-6 * ca.sum1(t_s) / 4) / (m_tot + 1e-6)
        powers = _energy_terms(itms, cab)
        return xdot, outputs, powers

    def energy_step_function(self, dt_s: float, substeps: int) -> ca.Function:
        """(x, u, d) -> (x_next, energy increments [J] in ENERGY_NAMES order), one RK4 pass.

        The power terms are integrated as extra RK4 states of the same scheme, so the energy
        balance of the discrete trajectory closes to round-off (stored energy is linear in x).
        """
        xa = ca.SX.sym("xa", self.nx + len(ENERGY_NAMES))
        u = ca.SX.sym("u", self.nu)
        d = ca.SX.sym("d", self.nd)
        aug = ca.Function("plant_aug", [xa, u, d],
                          [ca.vertcat(self.ode(xa[:self.nx], u, d), self.power(xa[:self.nx], u, d))])
        step = rk4_step_function(aug, dt_s, substeps, "plant_aug_step")
        x = ca.SX.sym("x", self.nx)
        out = step(ca.vertcat(x, ca.SX.zeros(len(ENERGY_NAMES))), u, d)
        return ca.Function("plant_energy_step", [x, u, d], [out[:self.nx], out[self.nx:]],
                           ["x", "u", "d"], ["x_next", "energy"], {"cse": True})


def _itms(tc, t_bat, soc, m_b, m_c, m_a_total, q_hx_cabin, t_amb, p_trac, p: VehicleParams) -> dict:
    """Heater, coolant loop, electrics and battery: the part shared by PlantModel and LumpedModel."""
    q_heat, q_hp, q_ptc, p_heater, _cop = heat_pump(tc[0], t_amb, p)
    p_hvac = p_heater + auxiliary_electric(m_b, m_c, m_a_total, p)
    p_term = p_trac + p_hvac + p.auxiliary_power_w
    i, v_oc, v_term, r, p_joule, p_chem = battery_electrics(soc, t_bat, p_term, p)
    q_hx_bat = p.battery_coolant_ua_w_k * (tc[2] - t_bat)
    dtc, q_loss_cool = coolant_rhs(tc, m_b, m_c, q_heat, q_hx_cabin, q_hx_bat, t_amb, p)
    dt_bat, dsoc, _q_hx, q_loss_bat = battery_rhs(t_bat, soc, tc[2], i, p_joule, t_amb, p)
    return dict(dtc=dtc, dt_bat=dt_bat, dsoc=dsoc, q_heat=q_heat, q_hp=q_hp, q_ptc=q_ptc,
                p_heater=p_heater, p_hvac=p_hvac, p_term=p_term, p_trac=p_trac, i=i, v_oc=v_oc,
                v_term=v_term, r=r, p_joule=p_joule, p_chem=p_chem, q_hx_bat=q_hx_bat,
                q_loss=q_loss_cool + q_loss_bat)


def _common_outputs(itms: dict, cab: dict) -> dict:
    return {
        "q_heater_w": itms["q_heat"], "q_heat_pump_w": itms["q_hp"], "q_ptc_w": itms["q_ptc"],
        "p_heater_elec_w": itms["p_heater"], "cop": itms["q_heat"] / (itms["p_heater"] + 1e-3),
        "p_hvac_elec_w": itms["p_hvac"], "i_bat_a": itms["i"], "v_oc_v": itms["v_oc"],
        "v_bat_v": itms["v_term"], "r_bat_ohm": itms["r"], "p_bat_w": itms["p_term"],
        "p_joule_w": itms["p_joule"], "q_hx_cabin_w": cab["q_hx_cabin"], "q_hx_battery_w": itms["q_hx_bat"],
        "q_ambient_loss_w": cab["q_outer"] + itms["q_loss"],
    }


def _energy_terms(itms: dict, cab: dict) -> dict:
    return {
        "heater_heat": itms["q_heat"], "heater_electric": itms["p_heater"], "hvac_electric": itms["p_hvac"],
        "traction_electric": itms["p_trac"], "auxiliary_electric": itms["p_term"] - itms["p_trac"] - itms["p_hvac"],
        "battery_terminal": itms["p_term"], "battery_chemical": itms["p_chem"], "joule_heat": itms["p_joule"],
        "solar_heat": cab["q_sol"], "occupant_heat": cab["q_occ_total"], "door_loss": cab["q_door_total"],
        "ambient_loss": cab["q_outer"] + itms["q_loss"], "hx_cabin_heat": cab["q_hx_cabin"],
        "hx_battery_heat": itms["q_hx_bat"],
    }


def plant_capacities(p: VehicleParams) -> np.ndarray:
    """Heat capacity [J/K] of each temperature state in STATE_NAMES order (0 for SOC)."""
    g = cabin_geometry(p)
    c = np.zeros(len(STATE_NAMES))
    c[_COOLANT] = np.asarray(p.coolant_node_mass_kg) * p.coolant_cp_j_kg_k
    c[_IX["t_ha"]] = g.heated_air_capacity_j_k
    c[_SECTIONS] = g.capacity_j_k
    c[_IX["t_cb"]] = g.body_capacity_j_k
    c[_IX["t_bat"]] = p.battery_mass_kg * p.battery_cp_j_kg_k
    return c


def stored_energy(x_full: np.ndarray, p: VehicleParams) -> float:
    """Thermal energy stored in all thermal masses relative to 0 degC [J]."""
    return float(plant_capacities(p) @ np.asarray(x_full, dtype=float).ravel())


# --------------------------------------------------------------------------------------------
# Upper-layer predictor (paper X_H)
# --------------------------------------------------------------------------------------------
class LumpedModel(_Model):
    """One-section cabin + coolant + battery: x_H (9), u_H = [m_b, m_c], d_H (6), see LUMPED_*_NAMES."""

    def __init__(self, p: VehicleParams) -> None:
        self.p = p
        self.geom = cabin_geometry(p, lumped=True)
        self.nx, self.nu, self.nd = len(LUMPED_STATE_NAMES), len(LUMPED_INPUT_NAMES), len(LUMPED_DISTURBANCE_NAMES)
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        d = ca.SX.sym("d", self.nd)
        tc, t_ha, t_cab, t_cb, t_bat, soc = x[0:4], x[4], x[5], x[6], x[7], x[8]
        t_amb, speed, p_trac, q_occ, q_sol, m_a = (d[k] for k in range(6))
        dts, dtcb, dtha, cab = cabin_rhs(ca.vertcat(t_cab), t_cb, t_ha, ca.vertcat(m_a), tc[1], t_amb, speed,
                                         ca.vertcat(q_occ), q_sol, ca.SX.zeros(1), self.geom)
        itms = _itms(tc, t_bat, soc, u[0], u[1], m_a, cab["q_hx_cabin"], t_amb, p_trac, p)
        xdot = ca.vertcat(itms["dtc"], dtha, dts, dtcb, itms["dt_bat"], itms["dsoc"])
        self.ode = ca.Function("lumped_ode", [x, u, d], [xdot], ["x", "u", "d"], ["xdot"])
        outs = _common_outputs(itms, cab)
        self.output_names = tuple(outs)
        self.outputs = ca.Function("lumped_outputs", [x, u, d], [ca.vertcat(*outs.values())], ["x", "u", "d"], ["y"])


# --------------------------------------------------------------------------------------------
# Lower-layer predictor (paper X_L, f_open)
# --------------------------------------------------------------------------------------------
class SectionModel(_Model):
    """Four sections + heated air + body with doors: x_L (6), u_L = m_a1..4, d_L (16), see SECTION_*_NAMES."""

    def __init__(self, p: VehicleParams) -> None:
        self.p = p
        self.geom = cabin_geometry(p)
        self.nx, self.nu, self.nd = len(SECTION_STATE_NAMES), len(SECTION_INPUT_NAMES), len(SECTION_DISTURBANCE_NAMES)
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        d = ca.SX.sym("d", self.nd)
        t_s, t_ha, t_cb = x[0:4], x[4], x[5]
        t_amb, speed, tc2 = d[0], d[1], d[2]
        q_occ, q_sol = d[3:7], d[7]
        door_open, door_spill = d[8:12], d[12:16]
        m_door = door_inflows(t_s, t_amb, door_open, door_spill, self.geom, p)
        dts, dtcb, dtha, _cab = cabin_rhs(t_s, t_cb, t_ha, u, tc2, t_amb, speed, q_occ, q_sol, m_door,
                                          self.geom)
        self.ode = ca.Function("section_ode", [x, u, d], [ca.vertcat(dts, dtha, dtcb)], ["x", "u", "d"], ["xdot"])


def section_state(x_full: np.ndarray) -> np.ndarray:
    """x_L = [t_s1..t_s4, t_ha, t_cb] from the full plant state."""
    x = np.asarray(x_full, dtype=float).ravel()
    return np.concatenate([x[_SECTIONS], [x[_IX["t_ha"]], x[_IX["t_cb"]]]])


def lumped_state(x_full: np.ndarray, p: VehicleParams) -> np.ndarray:
    """x_H from the full plant state; T_cab is the air-mass-weighted mean of the sections.

    The interior share of each section's capacity is split like its air, so this weighting is
    also the capacity weighting and the lumped state holds the same stored energy.
    """
    x = np.asarray(x_full, dtype=float).ravel()
    w = np.asarray(p.section_air_fractions, dtype=float)
    t_cab = float(w @ x[_SECTIONS] / w.sum())
    return np.array([*x[_COOLANT], x[_IX["t_ha"]], t_cab, x[_IX["t_cb"]], x[_IX["t_bat"]], x[_IX["soc"]]])
