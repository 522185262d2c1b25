# A call of one of the plant's services, accepted or refused (recorded like scenario events).
std_msgs/Header header          # stamp: simulated time of the call
string service                  # the service called, e.g. /plant/pause [-]
string request                  # the request's fields, as YAML [-]
bool accepted                   # whether the plant applied it [-]
string message                  # what changed, or why it was refused [-]
