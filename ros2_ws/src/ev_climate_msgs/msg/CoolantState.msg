# Coolant loop of the integrated thermal management system.
std_msgs/Header header                # stamp: simulated time of the step
float64 tc1_c                         # T_c1, after the heat-pump heat exchanger [degC]
float64 tc2_c                         # T_c2, after the cabin heat exchanger [degC]
float64 tc3_c                         # T_c3, after the battery [degC]
float64 tc4_c                         # T_c4, mix of the cabin and battery branches [degC]
float64 battery_flow_kg_s             # applied battery-side flow m_b [kg/s]
float64 cabin_flow_kg_s               # applied cabin-side flow m_c [kg/s]
float64 heat_pump_heat_w              # heat delivered to the coolant by heat pump and PTC [W]
float64 heat_pump_electric_power_w    # electric power drawn by heat pump and PTC [W]
float64 heat_pump_cop                 # coefficient of performance of the heating [-]
