# One recovery episode of one component: from the failure that started it to its verified end or
# its give-up. Published on sugar/recoveries (relative: /<namespace>/sugar/recoveries) each time
# the episode changes (an attempt ends, the verification window closes, it gives up); the last
# message of an episode has closed = true. Sources: a component's own fallback chain, the
# Monitor's health policy (lifecycle restarts, respawn requests), the Launcher (process respawns).

string SOURCE_FALLBACKS=fallbacks  # the component's ComponentFallbacks chain
string SOURCE_MONITOR=monitor      # the Monitor's RestartPolicy
string SOURCE_LAUNCHER=launcher    # the Launcher's RespawnPolicy (process crashes)
string SOURCE_PARTITION=partition  # the Monitor: a remote component unreachable (a network partition)

# RecoveryAttempt.outcome values
string OUTCOME_RUNNING=running     # the action is still out
string OUTCOME_VERIFYING=verifying # it returned True; the verification window is open
string OUTCOME_SUCCEEDED=succeeded # returned True where nothing is verified (a give-up action, verify_for 0)
string OUTCOME_VERIFIED=verified   # and the component stayed healthy through the window
string OUTCOME_UNVERIFIED=unverified  # returned True, but the component failed inside the window
string OUTCOME_FAILED=failed       # returned something other than True
string OUTCOME_RAISED=raised       # raised an exception
string OUTCOME_TIMED_OUT=timed_out # ran past its deadline
string OUTCOME_CANCELLED=cancelled # the episode was cancelled (the component was stopped) while it ran

# RecoveryEpisode.state values
string STATE_RECOVERING=recovering # attempts are being made (or backed off between)
string STATE_VERIFYING=verifying   # the last attempt returned True; waiting out the window
string STATE_RECOVERED=recovered   # verified: the episode is over, the chain re-armed
string STATE_GIVING_UP=giving_up   # every action spent: the give-up actions run
string STATE_GAVE_UP=gave_up       # given up: nothing more runs until the component is healthy again
string STATE_CANCELLED=cancelled   # ended by a lifecycle request from outside the recovery

std_msgs/Header header           # stamp: when this record was published
string component                 # the component (node) name
string instance_id               # the process instance the episode is about ("" when not known)
string source                    # one of SOURCE_*
uint32 episode                   # this component's episode number for this source, from 1
uint8 level                      # the failure level that started it (ComponentStatus.STATUS_*)
string trigger                   # what started it, one line (the failure message)
builtin_interfaces/Time started  # when the episode started
string state                     # one of STATE_*
bool closed                      # true on the episode's last record
string[] escalations             # one line per escalation, in order ("restart x3 spent -> shutdown", "give-up")
RecoveryAttempt[] attempts       # every attempt so far, in order
string detail                    # one line: why it is in this state (the give-up's reason, the limit hit, ...)
