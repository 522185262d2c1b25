# The upcoming stops a V2X / dispatch feed announces (latched, transient-local QoS).
# Published by the plant from the scenario's door events bent by its door_forecast errors.
std_msgs/Header header                # stamp: simulated time of the announcement
PlannedStop[] stops                   # upcoming stops, sorted by expected opening time [-]
