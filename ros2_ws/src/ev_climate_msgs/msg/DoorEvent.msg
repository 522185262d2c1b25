# A door opened or closed (published on every change; transient-local QoS).
std_msgs/Header header                # stamp: simulated time of the change
uint8 section                         # section whose door changed, 1..4 [-]
bool open                             # true = door now open, false = closed [-]
uint8 passengers_boarding             # persons who board through this door on closing [-]
uint8[4] occupants                    # persons seated per section after the change [-]
