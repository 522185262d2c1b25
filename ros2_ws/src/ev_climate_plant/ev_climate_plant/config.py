"""Vehicle parameters and scenario: pydantic v2 models and YAML loaders.

Every physical parameter carries its unit and its source (or is marked as an assumption) in
its ``Field(description=...)``. Loading errors are reported as one-line ``ConfigError``
messages of the form ``"<file>: <field.path>: <problem> (expected <allowed>)"``.
"""
from __future__ import annotations

import difflib
import math
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

__all__ = [
    "ConfigError",
    "VehicleParams",
    "Scenario",
    "InitialState",
    "Setpoints",
    "DriveCycleSpec",
    "DoorEvent",
    "load_vehicle_params",
    "load_scenario",
    "scenario_to_dict",
    "resolved_initial_state",
]

_MODEL_CONFIG = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
_SPLIT_TOLERANCE = 1e-6


class ConfigError(Exception):
    """Invalid configuration; ``str(e)`` is one line: ``<file>: <field.path>: <problem> (expected <allowed>)``."""

    def __init__(self, file: str, path: str, problem: str, expected: str) -> None:
        self.file = file
        self.path = path
        self.problem = problem
        self.expected = expected
        super().__init__(_one_line(f"{file}: {path}: {problem} (expected {expected})"))


class FieldProblem(ValueError):
    """Raised inside validators: carries the absolute dotted field path and the allowed values."""

    def __init__(self, path: str, problem: str, expected: str) -> None:
        self.path = path
        self.problem = problem
        self.expected = expected
        super().__init__(f"{path}: {problem} (expected {expected})")


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _f(description: str, default: Any = ..., **constraints: Any) -> Any:
    """Shorthand for a documented field."""
    return Field(default, description=description, **constraints)


# --------------------------------------------------------------------------------------------
# Vehicle parameters
# --------------------------------------------------------------------------------------------
class VehicleParams(BaseModel):
    """Physical parameters of the vehicle, its battery, cabin, coolant loop and heaters."""

    model_config = _MODEL_CONFIG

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
    section_air_fractions: list[float] = _f("share of the cabin air (and of the air-coupled interior) in sections 1..4 [-]; assumption: front row slightly larger", [0.27, 0.27, 0.23, 0.23], min_length=4, max_length=4)
    interior_capacity_j_k: float = _f("heat capacity of seats/trim coupled to the section air, split like the air [J/K]; assumption: ~20 % of the 250 kJ/K interior mass (fourZoneVehicleCab, FASTSim)", 48e3, ge=0, le=1e6)
    body_mass_kg: float = _f("cabin body (shell, glazing, rest of the interior) mass m_cb [kg]; assumption: with interior_capacity the total is ~250 kJ/K (FASTSim lumped cabin)", 200.0, gt=0, le=2000)
    body_cp_j_kg_k: float = _f("cabin body specific heat c_cb [J/(kg K)]; assumption (steel/glass/polymer mix), fourZoneVehicleCab uses 1000", 1000.0, gt=100, le=3000)
    body_inner_area_m2: list[float] = _f("inner body surface facing sections 1..4 A_cb,i [m^2]; assumption: ~10 m^2 total, front row larger (windshield, dashboard)", [2.8, 2.8, 2.1, 2.1], min_length=4, max_length=4)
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

    # --- coolant loop (not in the paper; derived, see thermal_model.coolant_rhs) ---
    coolant_cp_j_kg_k: float = _f("glycol-water specific heat [J/(kg K)]; assumption: 50/50 glycol-water ~3300-3500", 3500.0, gt=1000, le=4500)
    coolant_node_mass_kg: list[float] = _f("coolant mass lumped at nodes Tc1..Tc4 (incl. heat-exchanger metal) [kg]; assumption: ~1 L per node", [1.2, 1.0, 1.0, 0.8], min_length=4, max_length=4)
    coolant_loss_ua_w_k: float = _f("loss conductance of each coolant node to ambient [W/K]; assumption: insulated hoses", 1.5, ge=0, le=100)
    branch_flow_max_kg_s: float = _f("max flow of each 3-way-valve branch m_b, m_c [kg/s]; assumption below the pump limit", 0.3, gt=0, le=2)
    pump_flow_max_kg_s: float = _f("max total coolant flow m_b + m_c [kg/s]; source: Simscape EV thermal parameters, 20-24 L/min ~0.35-0.45 kg/s", 0.4, gt=0, le=2)
    pump_power_w: float = _f("pump electric power at the max total flow, proportional to flow [W]; assumption ~50 W", 50.0, ge=0, le=1000)
    section_air_flow_max_kg_s: float = _f("max inflow air per section m_a,i [kg/s]; assumption: half of the 0.12 kg/s blower maximum", 0.06, gt=0, le=0.5)
    blower_power_w: float = _f("blower electric power at blower_nominal_flow_kg_s, proportional to flow [W]; assumption ~150 W", 150.0, ge=0, le=1000)
    blower_nominal_flow_kg_s: float = _f("air flow at which the blower draws blower_power_w [kg/s]; assumption", 0.10, gt=0, le=0.5)

    # --- heat pump + PTC (one operating rule for every controller, see thermal_model.heat_pump) ---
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
        _check_fractions(v, "section_air_fractions")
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


def _check_fractions(v: list[float], name: str) -> None:
    for i, item in enumerate(v):
        if not math.isfinite(item) or item < 0 or item > 1:
            raise ValueError(f"item {i} is {item}, must be in [0, 1]")
    total = sum(v)
    if abs(total - 1.0) > _SPLIT_TOLERANCE:
        raise ValueError(f"{name} sums to {total:.6g}, must sum to 1")


# --------------------------------------------------------------------------------------------
# Scenario
# --------------------------------------------------------------------------------------------
class InitialState(BaseModel):
    """Initial plant state; a temperature left out starts at the ambient temperature (cold soak)."""

    model_config = _MODEL_CONFIG

    section_c: list[float] | None = _f("section air temperatures 1..4 [degC]; default: ambient", None, min_length=4, max_length=4)
    body_c: float | None = _f("cabin body temperature [degC]; default: ambient", None, ge=-50, le=80)
    heated_air_c: float | None = _f("heated air temperature [degC]; default: ambient", None, ge=-50, le=100)
    coolant_c: list[float] | None = _f("coolant temperatures Tc1..Tc4 [degC]; default: ambient", None, min_length=4, max_length=4)
    battery_c: float | None = _f("battery temperature [degC]; default: ambient", None, ge=-50, le=80)
    soc: float = _f("initial state of charge [-]", 0.8, ge=0.05, le=1.0)

    @field_validator("section_c", "coolant_c")
    @classmethod
    def _temperatures_in_range(cls, v: list[float] | None) -> list[float] | None:
        if v is not None:
            for i, item in enumerate(v):
                if not (-50.0 <= item <= 100.0):
                    raise ValueError(f"item {i} is {item}, must be in [-50, 100] degC")
        return v


class Setpoints(BaseModel):
    """Comfort and battery targets shared by every controller."""

    model_config = _MODEL_CONFIG

    cabin_c: float = _f("cabin set temperature T_set,c [degC]; source: the paper (23 degC)", 23.0, ge=10, le=35)
    battery_c: float = _f("battery set temperature T_set,b [degC]; assumption: 20 degC, low end of the usual 15-35 degC window", 20.0, ge=0, le=45)


class DriveCycleSpec(BaseModel):
    """Which speed trace the vehicle follows."""

    model_config = _MODEL_CONFIG

    name: str = _f("packaged cycle name ('udds') or a label for `file`", "udds", min_length=1)
    file: str | None = _f("CSV with columns time_s, speed_m_s; overrides the packaged cycle", None)
    repetitions: int = _f("how many times the cycle is repeated [-]", 2, ge=1, le=100)


class DoorEvent(BaseModel):
    """One door opening; passengers board (and start emitting heat) when the door closes."""

    model_config = _MODEL_CONFIG

    time_s: float = _f("opening time from the start of the run [s]", ge=0)
    duration_s: float = _f("how long the door stays open [s]", gt=0, le=600)
    section: int = _f("section whose door opens (1 front-left, 2 front-right, 3 rear-left, 4 rear-right) [-]", ge=1, le=4)
    passengers_boarding: int = _f("persons who sit down in that section on closing [-]", 0, ge=0, le=3)


class Scenario(BaseModel):
    """One simulated run: ambient, initial state, drive cycle, door events and HVAC settings."""

    model_config = _MODEL_CONFIG

    name: str = _f("scenario name", min_length=1)
    ambient_temperature_c: float = _f("outside air temperature T_amb [degC]", ge=-30, le=45)
    initial: InitialState = _f("initial state", InitialState())
    setpoints: Setpoints = _f("set points", Setpoints())
    drive_cycle: DriveCycleSpec = _f("drive cycle", DriveCycleSpec())
    duration_s: float | None = _f("run length [s]; default: cycle duration x repetitions", None, gt=0, le=1e6)
    door_events: list[DoorEvent] = _f("door openings, non-overlapping", [])
    occupants: list[int] = _f("persons seated per section 1..4 at the start [-]; default: driver only", [1, 0, 0, 0], min_length=4, max_length=4)
    solar_flux_w_m2: float = _f("solar irradiance on the glazing [W/m^2]; assumption: 0 on a winter morning", 0.0, ge=0, le=1400)
    step_s: float = _f("control / publish step [s]", 1.0, gt=0, le=60)
    substep_s: float = _f("max RK4 integration step [s]", 0.1, gt=0, le=0.1)
    blower_flow_kg_s: float = _f("total inflow air set by the HVAC for every controller [kg/s]; source: range 0.02-0.12 kg/s (fourZoneVehicleCab); 0.10 chosen so that warm-up takes ~15-25 min", 0.10, ge=0.02, le=0.12)
    nominal_split: list[float] = _f("fixed air distribution to sections 1..4 [-], sums to 1; assumption: front-heavy", [0.3, 0.3, 0.2, 0.2], min_length=4, max_length=4)

    @field_validator("occupants")
    @classmethod
    def _occupants_range(cls, v: list[int]) -> list[int]:
        for i, item in enumerate(v):
            if not (0 <= item <= 3):
                raise ValueError(f"item {i} is {item}, must be in [0, 3] persons")
        return v

    @field_validator("nominal_split")
    @classmethod
    def _split_sums_to_one(cls, v: list[float]) -> list[float]:
        _check_fractions(v, "nominal_split")
        return v

    @model_validator(mode="after")
    def _resolve_and_check(self) -> "Scenario":
        cycle = _cached_cycle(self.drive_cycle.name, self.drive_cycle.file)
        if self.duration_s is None:
            # Frozen model: fill the derived default once, during validation.
            object.__setattr__(self, "duration_s", cycle.duration_s * self.drive_cycle.repetitions)
        self._check_door_events()
        return self

    def _check_door_events(self) -> None:
        assert self.duration_s is not None
        for i, ev in enumerate(self.door_events):
            end = ev.time_s + ev.duration_s
            if end > self.duration_s:
                raise FieldProblem(
                    f"door_events[{i}]",
                    f"ends at {end:g} s, after the end of the run at {self.duration_s:g} s",
                    f"time_s + duration_s <= duration_s = {self.duration_s:g}",
                )
        order = sorted(range(len(self.door_events)), key=lambda k: self.door_events[k].time_s)
        for a, b in zip(order, order[1:]):
            ea, eb = self.door_events[a], self.door_events[b]
            if eb.time_s < ea.time_s + ea.duration_s:
                raise FieldProblem(
                    f"door_events[{b}]",
                    f"overlaps door_events[{a}] (section {eb.section} at {eb.time_s:g}-{eb.time_s + eb.duration_s:g} s"
                    f" vs section {ea.section} at {ea.time_s:g}-{ea.time_s + ea.duration_s:g} s)",
                    "non-overlapping door events",
                )

    @property
    def duration(self) -> float:
        """Resolved run length [s]."""
        assert self.duration_s is not None
        return float(self.duration_s)


@lru_cache(maxsize=32)
def _cached_cycle(name: str, file: str | None):  # -> DriveCycle (import cycle avoided)
    from .drive_cycle import DriveCycleError, load_drive_cycle

    try:
        return load_drive_cycle(name, file)
    except DriveCycleError as exc:
        raise FieldProblem(exc.field, exc.problem, exc.expected) from None


def resolved_initial_state(s: Scenario) -> dict[str, Any]:
    """Initial temperatures with defaults filled in [degC], and SOC [-]."""
    amb = s.ambient_temperature_c
    i = s.initial
    return {
        "section_c": list(i.section_c) if i.section_c is not None else [amb] * 4,
        "body_c": i.body_c if i.body_c is not None else amb,
        "heated_air_c": i.heated_air_c if i.heated_air_c is not None else amb,
        "coolant_c": list(i.coolant_c) if i.coolant_c is not None else [amb] * 4,
        "battery_c": i.battery_c if i.battery_c is not None else amb,
        "soc": i.soc,
    }


def scenario_to_dict(s: Scenario) -> dict:
    """JSON-able dict of the scenario (defaults resolved), for reports."""
    out = s.model_dump(mode="json")
    out["initial"] = {**out["initial"], **resolved_initial_state(s)}
    return out


# --------------------------------------------------------------------------------------------
# Loading and error conversion
# --------------------------------------------------------------------------------------------
def _packaged(name: str) -> str:
    return str(resources.files("ev_climate_plant").joinpath("config", name))


def _read_yaml(path: str) -> dict[str, Any]:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(path, "(file)", "file not found", "an existing YAML file")
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "(file)"
        raise ConfigError(path, where, f"YAML syntax error: {exc.problem or exc}", "valid YAML") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ConfigError(path, "(file)", f"cannot parse: {exc}", "valid UTF-8 YAML") from None
    if data is None:
        raise ConfigError(path, "(root)", "file is empty", "a mapping of parameters")
    if not isinstance(data, dict):
        raise ConfigError(path, "(root)", f"top level is a {type(data).__name__}", "a mapping of parameters")
    return data


def load_vehicle_params(path: str | None = None) -> VehicleParams:
    """Vehicle parameters from a YAML file; ``None`` loads the packaged ``kona_ev.yaml``."""
    path = path or _packaged("kona_ev.yaml")
    return _validate(VehicleParams, _read_yaml(path), path)


def load_scenario(path: str | None = None) -> Scenario:
    """Scenario from a YAML file; ``None`` loads the packaged ``case_study.yaml``.

    A relative ``drive_cycle.file`` is resolved against the scenario file's folder.
    """
    path = path or _packaged("case_study.yaml")
    data = _read_yaml(path)
    dc = data.get("drive_cycle")
    if isinstance(dc, dict) and isinstance(dc.get("file"), str) and not Path(dc["file"]).is_absolute():
        data = {**data, "drive_cycle": {**dc, "file": str(Path(path).parent / dc["file"])}}
    return _validate(Scenario, data, path)


def _validate(model: type[BaseModel], data: dict[str, Any], path: str) -> Any:
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise _convert(exc, model, path) from None
    except FieldProblem as exc:
        raise ConfigError(path, exc.path, exc.problem, exc.expected) from None


def _dotted(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(root)"


def _convert(exc: ValidationError, model: type[BaseModel], path: str) -> ConfigError:
    err = exc.errors(include_url=False)[0]
    loc = tuple(err["loc"])
    original = (err.get("ctx") or {}).get("error")
    if isinstance(original, FieldProblem):
        return ConfigError(path, original.path, original.problem, original.expected)
    etype = err["type"]
    dotted = _dotted(loc)
    inp = err.get("input")
    if etype == "extra_forbidden":
        parent = _model_at(model, loc[:-1])
        fields = list(parent.model_fields) if parent is not None else []
        close = difflib.get_close_matches(str(loc[-1]), fields, n=1)
        hint = f", did you mean '{close[0]}'?" if close else ""
        if len(fields) <= 16:
            allowed = "one of: " + ", ".join(fields)
        else:
            allowed = f"a field of {parent.__name__} (see its packaged YAML)" if parent is not None else "a known key"
        return ConfigError(path, dotted, f"unknown key '{loc[-1]}'{hint}", allowed)
    if etype == "missing":
        return ConfigError(path, dotted, "required field is missing", _describe_field(model, loc))
    if etype == "finite_number":
        return ConfigError(path, dotted, f"{inp!r} is not a finite number", _describe_field(model, loc))
    problem = err["msg"]
    if problem.startswith("Value error, "):
        problem = problem[len("Value error, "):]
    shown = repr(inp) if len(repr(inp)) <= 60 else type(inp).__name__
    return ConfigError(path, dotted, f"{problem} (got {shown})", _describe_field(model, loc))


def _model_at(model: type[BaseModel], loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """Model class reached by following ``loc`` from ``model`` (list indices skipped)."""
    current: Any = model
    for part in loc:
        if isinstance(part, int):
            continue
        if not (isinstance(current, type) and issubclass(current, BaseModel)) or part not in current.model_fields:
            return None
        current = _inner_model(current.model_fields[part].annotation)
    return current if isinstance(current, type) and issubclass(current, BaseModel) else None


def _inner_model(annotation: Any) -> Any:
    args = getattr(annotation, "__args__", None)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for a in args or ():
        found = _inner_model(a)
        if found is not None:
            return found
    return None


def _describe_field(model: type[BaseModel], loc: tuple[Any, ...]) -> str:
    """Allowed values of the field at ``loc``: type and numeric range from its constraints."""
    names = [p for p in loc if not isinstance(p, int)]
    parent = _model_at(model, tuple(loc[: max(len(loc) - 1, 0)]))
    while names and parent is not None and names[-1] not in parent.model_fields:
        names.pop()
    if parent is None or not names or names[-1] not in parent.model_fields:
        return "a valid value"
    info = parent.model_fields[names[-1]]
    if names[-1] in ("nominal_split", "section_air_fractions"):
        return "4 fractions in [0, 1] summing to 1"
    kind = _type_name(info.annotation)
    lo = hi = None
    lo_op, hi_op = "[", "]"
    for m in info.metadata:
        if isinstance(m, Ge):
            lo = m.ge
        elif isinstance(m, Gt):
            lo, lo_op = m.gt, "("
        elif isinstance(m, Le):
            hi = m.le
        elif isinstance(m, Lt):
            hi, hi_op = m.lt, ")"
    if lo is not None and hi is not None:
        return f"{kind} in {lo_op}{lo:g}, {hi:g}{hi_op}"
    if lo is not None:
        return f"{kind} {'>=' if lo_op == '[' else '>'} {lo:g}"
    if hi is not None:
        return f"{kind} {'<=' if hi_op == ']' else '<'} {hi:g}"
    return kind


def _type_name(annotation: Any) -> str:
    if annotation is float:
        return "a finite number"
    if annotation is int:
        return "an integer"
    if annotation is str:
        return "a string"
    text = str(annotation).replace("typing.", "")
    if "list[float]" in text:
        return "a list of 4 finite numbers"
    if "list[int]" in text:
        return "a list of 4 integers"
    if "float" in text:
        return "a finite number or null"
    if "DoorEvent" in text:
        return "a list of {time_s, duration_s, section, passengers_boarding}"
    model = _inner_model(annotation)
    if model is not None:
        return f"a mapping with keys {', '.join(model.model_fields)}"
    return text

