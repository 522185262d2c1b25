"""EV integrated thermal management plant: pure physics core and its ROS 2 node."""
