# Default vehicle: Hyundai Kona Electric 64 kWh (ev_climate_plant.vehicle_params.VehicleParams).
# Units and sources per key; 'assumption' marks values without a published figure.
# Sources are collected in /work/shared/reference/model_parameters.md and the paper.

# --- Longitudinal dynamics (Rajamani 2011) ---
# curb mass [kg]; source: openpilot Hyundai car specs (Kona EV ~1685 kg)
vehicle_mass_kg: 1685.0
# driver mass added to the curb mass [kg]; assumption: 75 kg reference occupant (ISO 2416)
driver_mass_kg: 75.0
# aerodynamic drag coefficient c_d [-]; source: manufacturer figure 0.29 (model_parameters.md)
drag_coefficient: 0.29
# frontal area A [m^2]; assumption: ~0.85 x 1.80 m width x 1.55 m height of a Kona
frontal_area_m2: 2.3
# rolling resistance coefficient c_rr [-]; assumption: 0.008-0.010 for low-rolling-resistance
# tyres
rolling_resistance: 0.009
# constant road grade theta [rad]; assumption: flat road (UDDS is run on a flat dynamometer)
road_grade_rad: 0.0
# traction motor power limit [W]; source: the paper (150 kW)
motor_power_max_w: 150000.0
# battery-to-wheel efficiency when driving [-]; assumption: ~0.9 for PMSM + inverter + reduction
# gear
drivetrain_efficiency: 0.9
# wheel-to-battery efficiency when regenerating [-]; assumption: ~0.7 including friction-brake
# blending
regen_efficiency: 0.7
# regenerative power limit at the battery [W]; assumption: order of magnitude of EV regen limits
regen_power_max_w: 60000.0
# 12 V auxiliary load (controllers, lights) [W]; assumption: ~250 W
auxiliary_power_w: 250.0
# ambient air pressure [Pa]; source: ISO standard atmosphere at sea level
air_pressure_pa: 101325.0

# --- Battery (98s3p NMC, 189.6 Ah) ---
# cells in series [-]; source: the paper / batterydesign.net '2019 Hyundai Kona' (98s3p)
battery_series_cells: 98
# cells in parallel [-]; source: batterydesign.net '2019 Hyundai Kona' (98s3p)
battery_parallel_cells: 3
# cell capacity [Ah]; source: batterydesign.net (63.2 Ah, pack 189.6 Ah)
battery_cell_capacity_ah: 63.2
# cell open-circuit voltage at SOC 0 of the affine OCV fit [V]; assumption: NMC OCV fit 3.40-4.05
# V, mean ~3.7 V near the 3.63 V nominal
battery_ocv_cell_empty_v: 3.4
# cell OCV rise from SOC 0 to SOC 1 of the affine fit [V]; assumption (see
# battery_ocv_cell_empty_v)
battery_ocv_cell_slope_v: 0.65
# pack internal resistance at the reference temperature [ohm]; assumption: ~0.1 ohm class for a 64
# kWh pack
battery_resistance_ref_ohm: 0.08
# reference temperature of the pack resistance [degC]; assumption
battery_resistance_ref_temp_c: 25.0
# Arrhenius activation energy of the resistance [J/mol]; assumption: 20-50 kJ/mol reported for Li-
# ion impedance, giving R(-7 degC) ~4 x R(25 degC)
battery_activation_energy_j_mol: 30000.0
# pack mass [kg]; source: pro.autospt.com Kona spec (~453 kg)
battery_mass_kg: 453.0
# pack specific heat [J/(kg K)]; assumption within 850-1350 J/(kg K) cell ranges
# (model_parameters.md)
battery_cp_j_kg_k: 1000.0
# coolant-to-pack conductance of the cold plate [W/K]; assumption
battery_coolant_ua_w_k: 150.0
# pack-to-ambient conductance [W/K]; assumption: insulated underbody pack
battery_ambient_ua_w_k: 3.0

# --- Cabin (paper eq. 1-3) ---
# cabin air mass m_a [kg]; source: ~3.0 m^3 cabin (fourZoneVehicleCab) ~3.6 kg
cabin_air_mass_kg: 3.6
# specific heat of air c_a [J/(kg K)]; source: dry air at ~0-30 degC
air_cp_j_kg_k: 1005.0
# share of the cabin air (and of the air-coupled interior) in sections 1..4 [-]; assumption: front
# row slightly larger
section_air_fractions: [0.27, 0.27, 0.23, 0.23]
# heat capacity of seats/trim coupled to the section air, split like the air [J/K]; assumption:
# ~20 % of the 250 kJ/K interior mass (fourZoneVehicleCab, FASTSim)
interior_capacity_j_k: 48000.0
# cabin body (shell, glazing, rest of the interior) mass m_cb [kg]; assumption: with
# interior_capacity the total is ~250 kJ/K (FASTSim lumped cabin)
body_mass_kg: 200.0
# cabin body specific heat c_cb [J/(kg K)]; assumption (steel/glass/polymer mix),
# fourZoneVehicleCab uses 1000
body_cp_j_kg_k: 1000.0
# inner body surface facing sections 1..4 A_cb,i [m^2]; assumption: ~10 m^2 total, front row
# larger (windshield, dashboard)
body_inner_area_m2: [2.8, 2.8, 2.1, 2.1]
# inner convection coefficient, ONE value for both sides of the air/body interface [W/(m^2 K)];
# assumption: 5-10 typical mixed convection (deviates from the paper's alpha_cab/alpha_cb to
# conserve energy)
inner_htc_w_m2k: 6.0
# outer body surface exposed to the airflow A_out [m^2]; assumption
body_outer_area_m2: 12.0
# air exchange between side-by-side sections 1<->2, 3<->4 [kg/s]; assumption: order of 19-29
# W/(m^2 K) zone coefficients (fourZoneVehicleCab), stronger than front-back because seats hinder
# front-back flow (paper)
exchange_side_kg_s: 0.03
# air exchange between front and rear sections 1<->3, 2<->4 [kg/s]; assumption (see
# exchange_side_kg_s)
exchange_front_back_kg_s: 0.012
# air exchange between diagonal sections 1<->4, 2<->3 [kg/s]; assumption: weakest
exchange_diagonal_kg_s: 0.004
# cabin heat exchanger conductance Gamma_HX between coolant and heated air [W/K]; assumption
# (effectiveness ~0.98 at 0.1 kg/s air)
hx_conductance_w_k: 400.0
# sensible heat per occupant [W]; source: 70-100 W (Simscape EV thermal example, ASHRAE-type
# figures)
occupant_heat_w: 80.0
# glazing area for the solar load [m^2]; source: fourZoneVehicleCab (~2.5 m^2)
window_area_m2: 2.5
# solar transmissivity of the glazing [-]; source: fourZoneVehicleCab (~0.6)
window_transmissivity: 0.6

# --- Door opening (Brown & Solvason 1962, ASHRAE) ---
# door opening width W [m]; assumption: Kona rear door ~0.9 m
door_width_m: 0.9
# door opening height H [m]; assumption: ~1.0 m
door_height_m: 1.0
# discharge coefficient C_d of the doorway [-]; source: Brown & Solvason 1962 (~0.6)
door_discharge_coefficient: 0.6
# effective open fraction of the doorway [-]; assumption: a person in the doorway and a partly
# swung door (cf. ASHRAE doorway flow factor D_f 0.8 for traffic)
door_flow_factor: 0.5
# share of the door plume reaching the side neighbour (same row) [-]; assumption: the paper's
# section 3 is hit harder than 1 and 2
door_spill_side: 0.25
# share of the door plume reaching the same-side section of the other row [-]; assumption
door_spill_front_back: 0.06
# share of the door plume reaching the diagonal section [-]; assumption
door_spill_diagonal: 0.04
# delay before the chill reaches the other sections [s]; source: the paper (~3 s)
door_transport_delay_s: 3.0

# --- Coolant loop, pump, blower ---
# glycol-water specific heat [J/(kg K)]; assumption: 50/50 glycol-water ~3300-3500
coolant_cp_j_kg_k: 3500.0
# coolant mass lumped at nodes Tc1..Tc4 (incl. heat-exchanger metal) [kg]; assumption: ~1 L per
# node
coolant_node_mass_kg: [1.2, 1.0, 1.0, 0.8]
# loss conductance of each coolant node to ambient [W/K]; assumption: insulated hoses
coolant_loss_ua_w_k: 1.5
# max flow of each 3-way-valve branch m_b, m_c [kg/s]; assumption below the pump limit
branch_flow_max_kg_s: 0.3
# max total coolant flow m_b + m_c [kg/s]; source: Simscape EV thermal parameters, 20-24 L/min
# ~0.35-0.45 kg/s
pump_flow_max_kg_s: 0.4
# pump electric power at the max total flow, proportional to flow [W]; assumption ~50 W
pump_power_w: 50.0
# max inflow air per section m_a,i [kg/s]; assumption: half of the 0.12 kg/s blower maximum
section_air_flow_max_kg_s: 0.06
# blower electric power at blower_nominal_flow_kg_s, proportional to flow [W]; assumption ~150 W
blower_power_w: 150.0
# air flow at which the blower draws blower_power_w [kg/s]; assumption
blower_nominal_flow_kg_s: 0.1

# --- Heat pump + PTC and the heater operating rule ---
# heat pump heating capacity at hp_ref_ambient_c [W]; source: EV heat-pump study ~3.1 kW at -10
# degC (model_parameters.md)
hp_capacity_ref_w: 3100.0
# heat pump COP at hp_ref_ambient_c [-]; source: ~3.3 at -10 degC (model_parameters.md)
hp_cop_ref: 3.3
# reference ambient temperature of the heat pump figures [degC]; source: -10 degC
hp_ref_ambient_c: -10.0
# heating-capacity change per K of ambient [W/K]; assumption
hp_capacity_slope_w_k: 40.0
# COP change per K of ambient [1/K]; assumption
hp_cop_slope_per_k: 0.04
# PTC heater capacity [W]; source: owner forums/press ~5.5 kW, Simscape reference 4 kW heater;
# order of magnitude
ptc_capacity_w: 4000.0
# PTC heat per electric power [-]; assumption: resistive, ~1
ptc_efficiency: 1.0
# Tc1 target of the heater operating rule [degC]; assumption: 55 degC supply
coolant_supply_target_c: 55.0
# proportional gain of the heater rule [W/K]; assumption
heater_gain_w_k: 1500.0
# width of the smooth saturations of the heater rule [W]; assumption (numerics)
heater_smoothing_w: 20.0
