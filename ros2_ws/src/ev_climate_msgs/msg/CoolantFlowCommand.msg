# Upper-layer command: the 3-way valve split of coolant flow.
std_msgs/Header header                # stamp: simulated time of the state the command answers
float64 battery_flow_kg_s             # battery-side coolant mass flow m_b [kg/s]
float64 cabin_flow_kg_s               # cabin-side coolant mass flow m_c [kg/s]
