# Lower-layer command: distribution of inflow air between the four sections.
std_msgs/Header header                # stamp: simulated time of the state the command answers
float64[4] airflow_kg_s               # inflow air m_a,1..4 to sections 1..4 [kg/s]
