"""EV climate NMPC: pure controller core (upper/lower OCPs, baselines, closed loop), no ROS imports."""
