"""Vehicle parameters: one frozen pydantic model of the vehicle, battery, cabin, coolant and heaters.

Every physical parameter carries its unit and its source (or is marked as an assumption) in its
``Field(description=...)``.
"""
from __future__ import annotations

import math
from typing import Annotated

from pydantic import BaseModel, field_validator, model_validator

from .layouts import N_COOLANT_NODES, N_SECTIONS
from .validation import FRACTIONS_EXPECTED, STRICT_MODEL_CONFIG, Expected, FieldProblem, check_fractions
from .validation import documented as _f

class VehicleParams(BaseModel):
    """Physical parameters of the vehicle, its battery, cabin, coolant loop and heaters."""

    model_config = STRICT_MODEL_CONFIG

    # --- longitudinal dynamics (Rajamani 2011, ch. 4) ---
    vehicle_mass_kg: float = _f("curb mass [kg]; source: openpilot Hyundai car specs (Kona EV ~1685 kg)", 1685.0, gt=500, le=5000)
    driver_mass_kg: float = _f("driver mass added to the curb mass [kg]; assumption: 75 kg reference occupant (ISO 2416)", 75.0, ge=0, le=200)
    drag_coefficient: float = _f("aerodynamic drag coefficient c_d [-]; source: manufacturer figure 0.29 (model_parameters.md)", 0.29, gt=0, le=1.5)
    frontal_area_m2: float = _f("frontal area A [m^2]; assumption: ~0.85 x 1.80 m width x 1.55 m height of a Kona", 2.3, gt=0.5, le=10)
    rolling_resistance: float = _f("rolling resistance coefficient c_rr [-]; assumption: 0.008-0.010 for low-rolling-resistance tyres", 0.009, ge=0, le=0.05)
    road_grade_rad: float = _f("constant road grade theta [rad]; assumption: flat road (UDDS is run on a flat dynamometer)", 0.0, ge=-0.3, le=0.3)
    motor_power_max_w: float = _f("traction motor power limit [W]; source: the paper (150 kW)", 150e3, gt=0, le=1e6)
    drivetrain_efficiency: float = _f("battery-to-wheel efficiency when driving [-]; assumption: ~0.9 for PMSM + inverter + reduction gear", 0.90, gt=0.3, le=1.0)
    regen_efficiency: float = _f("wheel-to-battery efficiency when regenerating [-]; assumption: ~0.7 including friction-brake blending", 0.70, ge=0.0, le=1.0)
    regen_power_max_w: float = _f("regenerative power limit at the battery [W]; assumption: order of magnitude of EV regen limits", 60e3, ge=0, le=1e6)
    auxiliary_power_w: float = _f("12 V auxiliary load (controllers, lights) [W]; assumption: ~250 W", 250.0, ge=0, le=5000)
    air_pressure_pa: float = _f("ambient air pressure [Pa]; source: ISO standard atmosphere at sea level", 101325.0, gt=50e3, le=120e3)

    # --- battery (Kona Electric 64 kWh, 98s3p NMC pouch) ---
    battery_series_cells: int = _f("cells in series [-]; source: the paper / batterydesign.net '2019 Hyundai Kona' (98s3p)", 98, ge=1, le=400)
    battery_parallel_cells: int = _f("cells in parallel [-]; source: batterydesign.net '2019 Hyundai Kona' (98s3p)", 3, ge=1, le=100)
    battery_cell_capacity_ah: float = _f("cell capacity [Ah]; source: batterydesign.net (63.2 Ah, pack 189.6 Ah)", 63.2, gt=0, le=1000)
    battery_ocv_cell_empty_v: float = _f("cell open-circuit voltage at SOC 0 of the affine OCV fit [V]; assumption: NMC OCV fit 3.40-4.05 V, mean ~3.7 V near the 3.63 V nominal", 3.40, gt=2.0, le=4.5)
    battery_ocv_cell_slope_v: float = _f("cell OCV rise from SOC 0 to SOC 1 of the affine fit [V]; assumption (see battery_ocv_cell_empty_v)", 0.65, ge=0, le=2.0)
    battery_resistance_ref_ohm: float = _f("pack internal resistance at the reference temperature [ohm]; assumption: ~0.1 ohm class for a 64 kWh pack", 0.08, gt=0, le=2.0)
    battery_resistance_ref_temp_c: float = _f("reference temperature of the pack resistance [degC]; assumption", 25.0, ge=-20, le=60)
    battery_activation_energy_j_mol: float = _f("Arrhenius activation energy of the resistance [J/mol]; assumption: 20-50 kJ/mol reported for Li-ion impedance, giving R(-7 degC) ~4 x R(25 degC)", 30e3, ge=0, le=100e3)
    battery_mass_kg: float = _f("pack mass [kg]; source: pro.autospt.com Kona spec (~453 kg)", 453.0, gt=0, le=2000)
    battery_cp_j_kg_k: float = _f("pack specific heat [J/(kg K)]; assumption within 850-1350 J/(kg K) cell ranges (model_parameters.md)", 1000.0, ge=500, le=2000)
    battery_coolant_ua_w_k: float = _f("coolant-to-pack conductance of the cold plate [W/K]; assumption", 150.0, ge=0, le=5000)
    battery_ambient_ua_w_k: float = _f("pack-to-ambient conductance [W/K]; assumption: insulated underbody pack", 3.0, ge=0, le=500)

    # --- cabin (paper eq. 1-3) ---
    cabin_air_mass_kg: float = _f("cabin air mass m_a [kg]; source: ~3.0 m^3 cabin (fourZoneVehicleCab) ~3.6 kg", 3.6, gt=0.5, le=20)
    air_cp_j_kg_k: float = _f("specific heat of air c_a [J/(kg K)]; source: dry air at ~0-30 degC", 1005.0, gt=900, le=1100)
    section_air_fractions: Annotated[list[float], Expected(FRACTIONS_EXPECTED)] = _f("share of the cabin air (and of the air-coupled interior) in sections 1..4 [-]; assumption: front row slightly larger", [0.27, 0.27, 0.23, 0.23], min_length=N_SECTIONS, max_length=N_SECTIONS)
    interior_capacity_j_k: float = _f("heat capacity of seats/trim coupled to the section air, split like the air [J/K]; assumption: ~20 % of the 250 kJ/K interior mass (fourZoneVehicleCab, FASTSim)", 48e3, ge=0, le=1e6)
    body_mass_kg: float = _f("cabin body (shell, glazing, rest of the interior) mass m_cb [kg]; assumption: with interior_capacity the total is ~250 kJ/K (FASTSim lumped cabin)", 200.0, gt=0, le=2000)
    body_cp_j_kg_k: float = _f("cabin body specific heat c_cb [J/(kg K)]; assumption (steel/glass/polymer mix), fourZoneVehicleCab uses 1000", 1000.0, gt=100, le=3000)
    body_inner_area_m2: list[float] = _f("inner body surface facing sections 1..4 A_cb,i [m^2]; assumption: ~10 m^2 total, front row larger (windshield, dashboard)", [2.8, 2.8, 2.1, 2.1], min_length=N_SECTIONS, max_length=N_SECTIONS)
    inner_htc_w_m2k: float = _f("inner convection coefficient, ONE value for both sides of the air/body interface [W/(m^2 K)]; assumption: 5-10 typical mixed convection (deviates from the paper's alpha_cab/alpha_cb to conserve energy)", 6.0, gt=0, le=100)
    body_outer_area_m2: float = _f("outer body surface exposed to the airflow A_out [m^2]; assumption", 12.0, gt=0, le=50)
    exchange_side_kg_s: float = _f("air exchange between side-by-side sections 1<->2, 3<->4 [kg/s]; assumption: order of 19-29 W/(m^2 K) zone coefficients (fourZoneVehicleCab), stronger than front-back because seats hinder front-back flow (paper)", 0.03, ge=0, le=1)
    exchange_front_back_kg_s: float = _f("air exchange between front and rear sections 1<->3, 2<->4 [kg/s]; assumption (see exchange_side_kg_s)", 0.012, ge=0, le=1)
    exchange_diagonal_kg_s: float = _f("air exchange between diagonal sections 1<->4, 2<->3 [kg/s]; assumption: weakest", 0.004, ge=0, le=1)
    hx_conductance_w_k: float = _f("cabin heat exchanger conductance Gamma_HX between coolant and heated air [W/K]; assumption (effectiveness ~0.98 at 0.1 kg/s air)", 400.0, gt=0, le=1e4)
    occupant_heat_w: float = _f("sensible heat per occupant [W]; source: 70-100 W (Simscape EV thermal example, ASHRAE-type figures)", 80.0, ge=0, le=200)
    window_area_m2: float = _f("glazing area for the solar load [m^2]; source: fourZoneVehicleCab (~2.5 m^2)", 2.5, ge=0, le=10)
    window_transmissivity: float = _f("solar transmissivity of the glazing [-]; source: fourZoneVehicleCab (~0.6)", 0.6, ge=0, le=1)

    # --- door opening (Brown & Solvason 1962; ASHRAE Handbook-Refrigeration, infiltration through doorways) ---
    door_width_m: float = _f("door opening width W [m]; assumption: Kona rear door ~0.9 m", 0.9, gt=0, le=3)
    door_height_m: float = _f("door opening height H [m]; assumption: ~1.0 m", 1.0, gt=0, le=3)
    door_discharge_coefficient: float = _f("discharge coefficient C_d of the doorway [-]; source: Brown & Solvason 1962 (~0.6)", 0.6, gt=0, le=1)
    door_flow_factor: float = _f("effective open fraction of the doorway [-]; assumption: a person in the doorway and a partly swung door (cf. ASHRAE doorway flow factor D_f 0.8 for traffic)", 0.5, ge=0, le=1)
    door_spill_side: float = _f("share of the door plume reaching the side neighbour (same row) [-]; assumption: the paper's section 3 is hit harder than 1 and 2", 0.25, ge=0, le=1)
    door_spill_front_back: float = _f("share of the door plume reaching the same-side section of the other row [-]; assumption", 0.06, ge=0, le=1)
    door_spill_diagonal: float = _f("share of the door plume reaching the diagonal section [-]; assumption", 0.04, ge=0, le=1)
    door_transport_delay_s: float = _f("delay before the chill reaches the other sections [s]; source: the paper (~3 s)", 3.0, ge=0, le=60)

    # --- coolant loop (not in the paper; derived, see physics.coolant) ---
    coolant_cp_j_kg_k: float = _f("glycol-water specific heat [J/(kg K)]; assumption: 50/50 glycol-water ~3300-3500", 3500.0, gt=1000, le=4500)
    coolant_node_mass_kg: list[float] = _f("coolant mass lumped at nodes Tc1..Tc4 (incl. heat-exchanger metal) [kg]; assumption: ~1 L per node", [1.2, 1.0, 1.0, 0.8], min_length=N_COOLANT_NODES, max_length=N_COOLANT_NODES)
    coolant_loss_ua_w_k: float = _f("loss conductance of each coolant node to ambient [W/K]; assumption: insulated hoses", 1.5, ge=0, le=100)
    branch_flow_max_kg_s: float = _f("max flow of each 3-way-valve branch m_b, m_c [kg/s]; assumption below the pump limit", 0.3, gt=0, le=2)
    pump_flow_max_kg_s: float = _f("max total coolant flow m_b + m_c [kg/s]; source: Simscape EV thermal parameters, 20-24 L/min ~0.35-0.45 kg/s", 0.4, gt=0, le=2)
    pump_power_w: float = _f("pump electric power at the max total flow, proportional to flow [W]; assumption ~50 W", 50.0, ge=0, le=1000)
    section_air_flow_max_kg_s: float = _f("max inflow air per section m_a,i [kg/s]; assumption: half of the 0.12 kg/s blower maximum", 0.06, gt=0, le=0.5)
    blower_power_w: float = _f("blower electric power at blower_nominal_flow_kg_s, proportional to flow [W]; assumption ~150 W", 150.0, ge=0, le=1000)
    blower_nominal_flow_kg_s: float = _f("air flow at which the blower draws blower_power_w [kg/s]; assumption", 0.10, gt=0, le=0.5)

    # --- heat pump + PTC (one operating rule for every controller, see physics.heaters) ---
    hp_capacity_ref_w: float = _f("heat pump heating capacity at hp_ref_ambient_c [W]; source: EV heat-pump study ~3.1 kW at -10 degC (model_parameters.md)", 3100.0, ge=0, le=20e3)
    hp_cop_ref: float = _f("heat pump COP at hp_ref_ambient_c [-]; source: ~3.3 at -10 degC (model_parameters.md)", 3.3, ge=1, le=8)
    hp_ref_ambient_c: float = _f("reference ambient temperature of the heat pump figures [degC]; source: -10 degC", -10.0, ge=-40, le=40)
    hp_capacity_slope_w_k: float = _f("heating-capacity change per K of ambient [W/K]; assumption", 40.0, ge=0, le=1000)
    hp_cop_slope_per_k: float = _f("COP change per K of ambient [1/K]; assumption", 0.04, ge=0, le=0.5)
    ptc_capacity_w: float = _f("PTC heater capacity [W]; source: owner forums/press ~5.5 kW, Simscape reference 4 kW heater; order of magnitude", 4000.0, ge=0, le=20e3)
    ptc_efficiency: float = _f("PTC heat per electric power [-]; assumption: resistive, ~1", 1.0, gt=0.5, le=1.0)
    coolant_supply_target_c: float = _f("Tc1 target of the heater operating rule [degC]; assumption: 55 degC supply", 55.0, ge=20, le=90)
    heater_gain_w_k: float = _f("proportional gain of the heater rule [W/K]; assumption", 1500.0, gt=0, le=1e5)
    heater_smoothing_w: float = _f("width of the smooth saturations of the heater rule [W]; assumption (numerics)", 20.0, gt=0, le=1000)

    @field_validator("section_air_fractions")
    @classmethod
    def _fractions_sum_to_one(cls, v: list[float]) -> list[float]:
        check_fractions(v, "section_air_fractions")
        return v

    @field_validator("body_inner_area_m2", "coolant_node_mass_kg")
    @classmethod
    def _positive_list(cls, v: list[float]) -> list[float]:
        for i, item in enumerate(v):
            if not math.isfinite(item) or item <= 0:
                raise ValueError(f"item {i} is {item}, must be a finite number > 0")
        return v

    @model_validator(mode="after")
    def _pump_limits(self) -> "VehicleParams":
        if self.branch_flow_max_kg_s > self.pump_flow_max_kg_s:
            raise FieldProblem(
                "branch_flow_max_kg_s",
                f"{self.branch_flow_max_kg_s} exceeds pump_flow_max_kg_s {self.pump_flow_max_kg_s}",
                "branch_flow_max_kg_s <= pump_flow_max_kg_s",
            )
        return self

    @property
    def total_mass_kg(self) -> float:
        """Vehicle mass used by the longitudinal dynamics [kg]."""
        return self.vehicle_mass_kg + self.driver_mass_kg

    @property
    def battery_capacity_ah(self) -> float:
        """Pack capacity [Ah]."""
        return self.battery_parallel_cells * self.battery_cell_capacity_ah
