# One firing of an event, published by the Monitor on /sugar/events.

std_msgs/Header header                   # stamp: when the action finished
string event_name                        # the event's name
string event_id                          # the event's id (stable across processes)
builtin_interfaces/Time trigger_stamp    # header stamp of the triggering message (receive time if it has none)
string values_json                       # the values the condition read, as a JSON object {"/topic.path": value}
string action_name                       # the action that ran
bool success                             # the action's outcome
string outcome                           # result or error detail, one line
float64 latency_s                        # trigger-message reception to action completion, seconds
