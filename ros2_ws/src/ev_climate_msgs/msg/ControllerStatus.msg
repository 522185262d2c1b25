# Health and solver statistics of one controller layer, published every control step.
std_msgs/Header header                # stamp: simulated time of the state the step answered
string controller                     # hierarchical | single_layer | rule_based
string layer                          # upper | lower | rule
bool active                           # false while the layer idles (no optimisation) [-]
string solver_status                  # solver return status, or idle | rule
uint32 iterations                     # solver iterations of the last solve [-]
float64 solve_time_s                  # wall time of the last solve [s]
float64 cost                          # optimal cost of the last solve [-]
float64 constraint_violation          # soft-constraint slack used by the last solve [K]
uint64 solve_count                    # solves since start [-]
string fallback                       # none | shifted_plan | safe_rule
uint64 fallback_count                 # steps served by a fallback since start [-]
uint64 rejected_inputs                # rejected (non-finite, out-of-range, stale) inputs since start [-]
