# Traction battery (lumped thermal mass, equivalent-circuit electrical model).
std_msgs/Header header                # stamp: simulated time of the step
float64 temperature_c                 # T_bat [degC]
float64 soc                           # state of charge [-], 0..1
float64 current_a                     # pack current [A], positive = discharge
float64 voltage_v                     # terminal voltage [V]
float64 power_w                       # terminal power [W], positive = discharge
float64 joule_heat_w                  # internal resistive heat [W]
