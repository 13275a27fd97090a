# One attempt of a recovery episode (see RecoveryEpisode).

string action            # the action's label ("worker.restart", "respawn", "lifecycle restart", ...)
float64 started_s        # seconds from the episode's start to this attempt's start
float64 duration_s       # how long the action ran, seconds
string outcome           # one of the OUTCOME_* values of RecoveryEpisode's attempts below
string detail            # result or error detail, one line ("" when none)
