"""`EpisodeRecord`: what one recovery episode did, kept as it goes and sent as ``RecoveryEpisode``.

One record per episode of one component and one source (its own fallback chain, the Monitor's
health policy, the Launcher's respawn policy), on ``sugar/recoveries``. Pure: times are passed
in (monotonic seconds; `started_wall` is the wall-clock start, for the message's stamp). Only
`to_msg` needs the generated message, imported when called.
"""

from __future__ import annotations

from typing import Any

import attrs

from .._shown import shown

RECOVERIES_TOPIC = "sugar/recoveries"  # relative: /<namespace>/sugar/recoveries
RECOVERIES_DEPTH = 20  # records a late subscriber (``sugar status``) still gets: the topic is TRANSIENT_LOCAL

SOURCES = ("fallbacks", "monitor", "launcher", "partition")
STATES = ("recovering", "verifying", "recovered", "giving_up", "gave_up", "cancelled")
FINAL_STATES = ("recovered", "gave_up", "cancelled")
OUTCOMES = ("running", "verifying", "succeeded", "verified", "unverified", "failed", "raised", "timed_out", "cancelled")
MAX_DETAIL = 300  # characters of one detail or trigger line
MAX_ATTEMPTS = 100  # attempts kept in one record (the first ones and the last ones); the rest are counted


def _line(text: Any) -> str:
    value = text if isinstance(text, str) else shown(text, str)
    value = " ".join(value.split())
    return value if len(value) <= MAX_DETAIL else value[: MAX_DETAIL - 3] + "..."


@attrs.define
class AttemptRecord:
    action: str
    started: float          # monotonic seconds
    duration: float = 0.0
    outcome: str = "running"
    detail: str = ""


@attrs.define
class EpisodeRecord:
    """One episode; `begin`/`end` an attempt, `move` the state, `close` it. The caller publishes."""

    component: str
    source: str
    episode: int
    level: int
    trigger: str = attrs.field(converter=_line)
    started: float          # monotonic seconds
    started_wall: float     # time.time() at the start
    instance_id: str = ""
    state: str = "recovering"
    closed: bool = False
    detail: str = ""
    escalations: list[str] = attrs.Factory(list)
    attempts: list[AttemptRecord] = attrs.Factory(list)
    dropped: int = 0        # attempts left out of `attempts` (past MAX_ATTEMPTS)

    def __attrs_post_init__(self) -> None:
        if self.source not in SOURCES:
            raise ValueError(f"EpisodeRecord source must be one of {', '.join(SOURCES)}, got {shown(self.source)}")

    @property
    def last(self) -> AttemptRecord | None:
        return self.attempts[-1] if self.attempts else None

    def begin(self, action: str, now: float) -> AttemptRecord:
        if len(self.attempts) >= MAX_ATTEMPTS:  # keep the first half and the latest: a long loop stays bounded
            del self.attempts[MAX_ATTEMPTS // 2]
            self.dropped += 1
        attempt = AttemptRecord(_line(action), now)
        self.attempts.append(attempt)
        return attempt

    def end(self, outcome: str, now: float, detail: Any = "") -> None:
        """The last attempt ended with `outcome` (one of OUTCOMES), unless it has a final one already:
        only a ``running`` or ``verifying`` attempt changes (a failed attempt stays failed)."""
        if outcome not in OUTCOMES:
            raise ValueError(f"attempt outcome must be one of {', '.join(OUTCOMES)}, got {shown(outcome)}")
        attempt = self.last
        if attempt is None:
            return
        if attempt.outcome in ("running", "verifying"):
            if attempt.outcome == "running":
                attempt.duration = max(0.0, now - attempt.started)
            attempt.outcome = outcome
            if detail:
                attempt.detail = _line(detail)

    def escalate(self, line: str) -> None:
        if self.closed or len(self.escalations) >= MAX_ATTEMPTS:  # bounded, and a closed record stays as sent
            return
        self.escalations.append(_line(line))

    def move(self, state: str, detail: Any = "") -> None:
        if state not in STATES:
            raise ValueError(f"episode state must be one of {', '.join(STATES)}, got {shown(state)}")
        self.state = state
        self.closed = state in FINAL_STATES
        if detail:
            self.detail = _line(detail)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: times relative to the episode's start."""
        return {
            "component": self.component, "instance_id": self.instance_id, "source": self.source,
            "episode": self.episode, "level": self.level, "trigger": self.trigger, "state": self.state,
            "closed": self.closed, "detail": self.detail, "escalations": list(self.escalations),
            "dropped_attempts": self.dropped,
            "attempts": [{"action": a.action, "started_s": round(a.started - self.started, 6),
                          "duration_s": round(a.duration, 6), "outcome": a.outcome, "detail": a.detail}
                         for a in self.attempts],
        }

    def to_msg(self, stamp: Any = None) -> Any:
        """A ``ros_sugar_msgs/RecoveryEpisode`` (`stamp`: a builtin_interfaces Time for the header)."""
        from builtin_interfaces.msg import Time

        from ros_sugar_msgs.msg import RecoveryAttempt, RecoveryEpisode

        msg = RecoveryEpisode(component=self.component, instance_id=self.instance_id, source=self.source,
                              episode=min(self.episode, 2**32 - 1), level=max(0, min(int(self.level), 255)),
                              trigger=self.trigger, state=self.state, closed=self.closed,
                              escalations=list(self.escalations), detail=self.detail)
        seconds = int(self.started_wall)
        msg.started = Time(sec=seconds, nanosec=int((self.started_wall - seconds) * 1e9))
        if stamp is not None:
            msg.header.stamp = stamp
        msg.attempts = [RecoveryAttempt(action=a.action, started_s=a.started - self.started,
                                        duration_s=a.duration, outcome=a.outcome, detail=a.detail)
                        for a in self.attempts]
        return msg
