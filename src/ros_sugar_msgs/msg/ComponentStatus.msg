# Health of one Sugar component, published on <component>/status at a steady rate (a heartbeat)
# and at once on every change.

# The component works as configured.
uint8 STATUS_HEALTHY=0
# One of the component's algorithms failed (src_algorithms names which).
uint8 STATUS_FAILURE_ALGORITHM_LEVEL=1
# The component itself, or a component it depends on, failed (src_components names which).
uint8 STATUS_FAILURE_COMPONENT_LEVEL=2
# Something outside the component failed: missing inputs or another system (src_topics names which).
uint8 STATUS_FAILURE_SYSTEM_LEVEL=3
# A failure of no specific level.
uint8 STATUS_GENERAL_FAILURE=4

std_msgs/Header header   # stamp: when this status was published
uint8 status             # one of the STATUS_* levels above
string msg               # human-readable detail, empty when healthy
string[] src_topics      # topics at the source of a system-level failure
string[] src_components  # components at the source of a component- or system-level failure
string[] src_algorithms  # algorithms at the source of an algorithm-level failure
string instance_id       # the process instance publishing it (set by the Launcher, or "<pid>-<start ns>");
                         # a watcher counts only the instance it expects
string lifecycle_state  # the publisher's lifecycle state (unconfigured, inactive, active, finalized; "": not said);
                        # the health shown is this and the status together: HEALTHY but not active is not healthy
