# Default scenario: the paper's case study (section IV) - a taxi in winter city traffic.
# ev_climate_plant.scenario.Scenario; units: degC, s, kg/s, W/m^2.
name: case_study_minus7c_udds_door4

# Ambient and cold start: the paper's validation and case study run at -7 degC.
ambient_temperature_c: -7.0
initial:
  # Every temperature left out starts at ambient (cold soak overnight).
  soc: 0.8                     # assumption: a taxi starting its shift mostly charged

setpoints:
  cabin_c: 23.0                # the paper
  battery_c: 20.0              # assumption: low end of the usual 15-35 degC operating window

# Two EPA UDDS repetitions = 2738 s: the cabin warms up (the upper NMPC also heats the battery)
# and is near its set point by ~2100 s; the door opens after that, and 300 s of recovery follow.
drive_cycle:
  name: udds
  repetitions: 2
# duration_s: defaults to cycle duration x repetitions (2738 s)

# One passenger boards at the rear right (section 4) during the UDDS stop 1023-1052 s of the
# second repetition (t = 2392-2421 s, vehicle at standstill for the whole opening).
door_events:
  - time_s: 2394.0
    duration_s: 25.0
    section: 4
    passengers_boarding: 1

occupants: [1, 0, 0, 0]        # driver only
solar_flux_w_m2: 0.0           # assumption: winter morning, overcast

step_s: 1.0                    # control / publish step
substep_s: 0.1                 # RK4 integration step (<= 0.1 s)
blower_flow_kg_s: 0.10         # fixed for every controller; range 0.02-0.12 kg/s (fourZoneVehicleCab)
# nominal_split: left out = each section's share of the cabin's steady heat loss (derived from
# the vehicle, ev_climate_plant.air_distribution): the sections sit at one temperature with
# the door closed. The old front-heavy [0.3, 0.3, 0.2, 0.2] left a 1.5 K gap before the door.
