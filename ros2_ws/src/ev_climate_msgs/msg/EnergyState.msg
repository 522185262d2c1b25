# Electric power of the HVAC by consumer, and the heat of the two heaters, per plant step.
# The four electric powers sum to VehicleState.hvac_power_w; the two heats to
# CoolantState.heat_pump_heat_w.
std_msgs/Header header                # stamp: simulated time of the step
float64 heat_pump_electric_power_w    # heat-pump compressor electric power [W]
float64 ptc_electric_power_w          # PTC heater electric power [W]
float64 blower_electric_power_w       # cabin blower electric power [W]
float64 pump_electric_power_w         # coolant pump electric power [W]
float64 heat_pump_heat_w              # heat-pump heat into the coolant [W]
float64 ptc_heat_w                    # PTC heat into the coolant [W]
float64 door_heat_loss_energy_j       # cumulative heat carried out through open doors since start [J]
