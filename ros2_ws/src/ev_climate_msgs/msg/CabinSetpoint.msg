# The cabin set temperature every controller follows (transient local: late joiners get it).
std_msgs/Header header          # stamp: simulated time from which it holds
float64 cabin_c                 # cabin set temperature T_set,c [degC]
