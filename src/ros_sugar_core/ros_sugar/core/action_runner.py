"""`ActionRunner`: run actions on a bounded pool of worker threads, each with a deadline.

Written once for every place that runs user code it cannot trust to return: a component's
fallbacks and ``execute_method`` calls, its lifecycle service requests, and the Monitor's
actions, restarts and generic-event checks. The rules:

- **Bounded.** ``workers`` threads take jobs from a queue of at most ``queue_size``; a
  submission to a full queue is refused at once (`RunnerFull`), never blocks the caller.
- **A deadline per job, counted from when it starts** (a job waiting in the queue cannot
  time out before it ran). A job past its deadline is reported as timed out at once: its
  `Job` completes with status ``timeout``, and a fresh worker replaces the stuck one, so the
  next job starts on a live thread. The stuck thread is counted in `hung`; if it ever
  returns, its result is discarded (the job's outcome is already told) and the thread ends.
  At most ``max_hung`` stuck threads are tolerated: once there are that many, submissions
  are refused.
- **Never blocks exit.** Every thread is a daemon; `shutdown` cancels queued jobs and does
  not wait for a hung one.
- **Inline, for what is known to be short** (`run_inline`): the job runs on the caller's thread at
  once (the Monitor's executor thread, for an action seen to return within its budget), with the
  same outcome rules; it cannot be stopped half-way, so one that overruns its deadline is reported
  as timed out when it returns, its value discarded. The caller decides what may run inline.
- **Waiting without a thread.** A job whose function returns a `Pending` (a request sent, its
  answer to come: the Monitor's ``execute_method`` calls) frees its worker at once; the job
  completes when the Pending does, or times out at its deadline like any other (then
  ``Pending.cancel`` runs, and no thread is counted as hung).

Success rule, the same for fallbacks, ``execute_method`` and event actions: a job *succeeded*
when it ran to completion within its deadline, raised nothing and did not return False.
Its value is kept: a fallback attempt additionally needs an explicit True to call the
component recovered (None is what report-only actions such as ``broadcast_status`` return).
"""

from __future__ import annotations

import collections
import enum
import functools
import heapq
import itertools
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from .._shown import shown
from ..errors import InvalidAction, InvalidConfig, SugarError

_log = logging.getLogger(__name__)


class RunnerFull(SugarError, RuntimeError):
    """A submission refused: the queue is full, too many workers hung, or the runner is shut down."""


class Status(enum.Enum):
    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"  # returned something other than False
    FAILED = "failed"  # returned False
    RAISED = "raised"
    TIMEOUT = "timeout"
    CANCELLED = "cancelled"  # still queued at shutdown


class Pending:
    """An outcome that comes later, told once from any thread: `resolve(value)` or `fail(error)`.
    `cancel`, if given, is called when the job it belongs to times out (to drop the request)."""

    __slots__ = ("_callback", "_lock", "_outcome", "cancel")

    def __init__(self, cancel: Callable[[], None] | None = None) -> None:
        self.cancel = cancel
        self._lock = threading.Lock()
        self._outcome: tuple[Any, BaseException | None] | None = None
        self._callback: Callable[[Any, BaseException | None], None] | None = None

    def resolve(self, value: Any) -> None:
        self._tell(value, None)

    def fail(self, error: BaseException) -> None:
        self._tell(None, error)

    def _tell(self, value: Any, error: BaseException | None) -> None:
        with self._lock:
            if self._outcome is not None:
                return
            self._outcome = (value, error)
            callback = self._callback
        if callback is not None:
            callback(value, error)

    def _on_outcome(self, callback: Callable[[Any, BaseException | None], None]) -> None:
        with self._lock:
            outcome = self._outcome
            if outcome is None:
                self._callback = callback
                return
        callback(*outcome)


_FINAL = frozenset({Status.SUCCEEDED, Status.FAILED, Status.RAISED, Status.TIMEOUT, Status.CANCELLED})


class Job:
    """One submitted call: its label, status, value or error, and a way to wait for it."""

    __slots__ = ("_callbacks", "_done", "_fn", "cpu_for", "deadline", "error", "label", "pending", "queued_at",
                 "ran_for", "started", "status", "timeout", "value")

    def __init__(self, fn: Callable[[], Any], label: str, timeout: float) -> None:
        self._fn = fn
        self.label = label
        self.timeout = timeout
        self.status = Status.QUEUED
        self.value: Any = None
        self.error: BaseException | None = None
        self.queued_at = time.monotonic()
        self.started: float | None = None
        self.ran_for: float | None = None  # seconds in its function (None: not returned); a Pending's wait not in it
        self.cpu_for: float | None = None  # CPU seconds of its thread in its function (ran_for - cpu_for: it waited)
        self.deadline = float("inf")
        self.pending: Pending | None = None  # its function returned a Pending: no thread waits for it
        self._done = threading.Event()
        self._callbacks: list[Callable[[Job], None]] = []

    @property
    def done(self) -> bool:
        return self._done.is_set()

    @property
    def succeeded(self) -> bool:
        return self.status is Status.SUCCEEDED

    def wait(self, timeout: float | None = None) -> bool:
        """Wait until the job has an outcome (at most `timeout` seconds); True if it has."""
        return self._done.wait(timeout)

    def add_done_callback(self, callback: Callable[[Job], None]) -> None:
        """Call `callback(job)` once the job has its outcome (at once if it has; on the thread that told it)."""
        with _CALLBACK_LOCK:
            if not self._done.is_set():
                self._callbacks.append(callback)
                return
        callback(self)

    def describe(self) -> str:
        """``'navigator.stop' succeeded (True) in 0.002s`` and the like, for logs and responses."""
        if self.status is Status.RAISED:
            return f"'{self.label}' raised {type(self.error).__name__}: {shown(self.error, str)}"
        if self.status is Status.TIMEOUT:
            return f"'{self.label}' timed out after {self.timeout:g}s"
        if self.status is Status.CANCELLED:
            return f"'{self.label}' was cancelled before it started"
        return f"'{self.label}' {self.status.value} ({shown(self.value)})"

    def _finish(self, status: Status, value: Any = None, error: BaseException | None = None) -> bool:
        """Record the outcome once; False if the job already had one (a late answer)."""
        with _CALLBACK_LOCK:
            if self._done.is_set():
                return False
            self.status, self.value, self.error = status, value, error
            self._done.set()
            callbacks, self._callbacks = self._callbacks, []
        for callback in callbacks:
            try:
                callback(self)
            except Exception:  # a broken callback must not kill the thread that told the outcome
                _log.exception("done callback of action '%s' raised", self.label)
        return True

    def __repr__(self) -> str:
        return f"Job({self.label!r}, {self.status.value})"


_CALLBACK_LOCK = threading.Lock()


class ActionRunner:
    """``ActionRunner(name, workers=2)``; ``runner.submit(fn, label=..., timeout=...)`` -> `Job`."""

    def __init__(self, name: str, *, workers: int = 2, queue_size: int = 32, max_hung: int = 8,
                 logger: Any = None, clock: Callable[[], float] = time.monotonic) -> None:
        for what, value, least in (("workers", workers, 1), ("queue_size", queue_size, 1), ("max_hung", max_hung, 1)):
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                raise InvalidConfig(f"action runner '{name}': {what} must be an int >= {least}, got {value!r}")
        self.name = name
        self.workers = workers
        self.queue_size = queue_size
        self.max_hung = max_hung
        self._logger = logger or _log
        self._clock = clock
        self._lock = threading.Condition()
        self._queue: collections.deque[Job] = collections.deque()
        self._running: list[tuple[float, int, Job]] = []  # heap of (deadline, seq, job) of running jobs
        self._seq = itertools.count()
        self._threads = itertools.count(1)
        self._hung: set[Job] = set()
        self._closed = False
        for _ in range(workers):
            self._spawn()
        threading.Thread(target=self._watch, name=f"{name}-watchdog", daemon=True).start()

    # --- public ---------------------------------------------------------------------------------
    @property
    def hung(self) -> int:
        """Threads stuck in a job that timed out (they never block exit)."""
        with self._lock:
            return len(self._hung)

    @property
    def queued(self) -> int:
        with self._lock:
            return len(self._queue)

    def oldest_wait(self, now: float | None = None) -> float:
        """Seconds the oldest queued job has waited for a worker (0.0: none waits): the lag."""
        with self._lock:
            first = self._queue[0] if self._queue else None
        return 0.0 if first is None else max(0.0, (time.monotonic() if now is None else now) - first.queued_at)

    def submit(self, fn: Callable[[], Any], *, label: str, timeout: float) -> Job:
        """Queue `fn()`; it gets `timeout` seconds once it starts (``math.inf``: no deadline, for work that
        cannot be abandoned half-way, such as a lifecycle transition). Raises `RunnerFull` instead of blocking."""
        if isinstance(timeout, bool) or not (isinstance(timeout, (int, float)) and timeout > 0):
            raise InvalidAction(f"action '{label}': timeout must be a number of seconds > 0, got {timeout!r}")
        job = Job(fn, label, float(timeout))
        with self._lock:
            if self._closed:
                raise RunnerFull(f"action runner '{self.name}' is shut down: '{label}' not run")
            if len(self._hung) >= self.max_hung:
                raise RunnerFull(f"action runner '{self.name}': {len(self._hung)} actions hung "
                                 f"(limit {self.max_hung}): '{label}' not run")
            if len(self._queue) >= self.queue_size:
                raise RunnerFull(f"action runner '{self.name}': queue full ({self.queue_size} waiting): "
                                 f"'{label}' not run")
            self._queue.append(job)
            self._lock.notify_all()
        return job

    def run_inline(self, fn: Callable[[], Any], *, label: str, timeout: float) -> Job:
        """Run `fn()` on this thread now, as a job with `timeout` seconds: its `Job` has its outcome on return,
        unless `fn` returned a `Pending` (then the watchdog times it out at its deadline, as for `submit`).
        ``job.started``, ``job.ran_for`` (seconds in `fn`) and ``job.cpu_for`` (this thread's CPU seconds in it)
        tell the caller how long it took, and how long of that it waited."""
        job = Job(fn, label, float(timeout))
        with self._lock:
            if self._closed:
                raise RunnerFull(f"action runner '{self.name}' is shut down: '{label}' not run")
        job.started = self._clock()
        job.deadline = job.started + job.timeout
        job.status = Status.RUNNING
        error: Exception | None = None
        cpu = time.thread_time()
        try:
            value = fn()
        except Exception as exc:
            status, value, error = Status.RAISED, None, exc
        else:
            status = Status.FAILED if value is False else Status.SUCCEEDED
        job.ran_for, job.cpu_for = self._clock() - job.started, time.thread_time() - cpu
        if isinstance(value, Pending):
            with self._lock:
                job.pending = value
                heapq.heappush(self._running, (job.deadline, next(self._seq), job))
                self._lock.notify_all()
            value._on_outcome(functools.partial(self._settle, job))
        elif job.ran_for > job.timeout:
            self._logger.error(f"action '{label}' timed out after {job.timeout:g}s (it ran for {job.ran_for:.3f}s on "
                               f"the caller's thread; result discarded)")
            job._finish(Status.TIMEOUT)
        else:
            job._finish(status, value, error)
        return job

    def shutdown(self) -> None:
        """Refuse new jobs, cancel queued ones, let idle workers end; a hung worker is not waited for."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            cancelled = list(self._queue)
            self._queue.clear()
            self._lock.notify_all()
        for job in cancelled:
            job._finish(Status.CANCELLED)

    # --- workers --------------------------------------------------------------------------------
    def _spawn(self) -> None:
        threading.Thread(target=self._work, name=f"{self.name}-{next(self._threads)}", daemon=True).start()

    def _work(self) -> None:
        while True:
            with self._lock:
                while not self._queue and not self._closed:
                    self._lock.wait()
                if not self._queue:  # closed and nothing left
                    return
                job = self._queue.popleft()
                job.started = self._clock()
                job.deadline = job.started + job.timeout
                job.status = Status.RUNNING
                heapq.heappush(self._running, (job.deadline, next(self._seq), job))
                self._lock.notify_all()  # the watchdog has a new deadline
            error: Exception | None = None
            cpu = time.thread_time()
            try:
                value = job._fn()
            except Exception as exc:
                status, value, error = Status.RAISED, None, exc
                job.ran_for, job.cpu_for = self._clock() - job.started, time.thread_time() - cpu
            else:
                job.ran_for, job.cpu_for = self._clock() - job.started, time.thread_time() - cpu
                if isinstance(value, Pending):
                    with self._lock:
                        if job in self._hung:  # it timed out before it even returned its Pending
                            self._hung.discard(job)
                            if value.cancel is not None:
                                value.cancel()
                            return
                        job.pending = value
                    value._on_outcome(functools.partial(self._settle, job))
                    continue
                status = Status.FAILED if value is False else Status.SUCCEEDED
            with self._lock:
                replaced = job in self._hung  # timed out: a new worker took this thread's place
                self._hung.discard(job)
            if not job._finish(status, value, error):
                self._logger.warning(f"action '{job.label}' returned after its time-out "
                                     f"({status.value}, {shown(value)}); result discarded")
            if replaced:
                return

    def _settle(self, job: Job, value: Any, error: BaseException | None) -> None:
        """The outcome of a job that returned a Pending."""
        if error is not None:
            status, value = Status.RAISED, None
        else:
            status = Status.FAILED if value is False else Status.SUCCEEDED
        if not job._finish(status, value, error):
            self._logger.warning(f"action '{job.label}' answered after its time-out ({status.value}, {shown(value)}); "
                                 "result discarded")

    def _watch(self) -> None:
        """Time out running jobs at their deadline and replace their threads."""
        while True:
            expired: list[Job] = []
            with self._lock:
                now = self._clock()
                while self._running and (self._running[0][2].done or self._running[0][0] <= now):
                    _, _, job = heapq.heappop(self._running)
                    if not job.done:
                        expired.append(job)
                        if job.pending is None:
                            self._hung.add(job)
                if not expired:
                    if self._closed and not self._running:
                        return
                    wait = self._running[0][0] - now if self._running else None
                    self._lock.wait(wait if wait is None else min(wait, 1.0))
                    continue
            for job in expired:  # told before a replacement can start the next job
                if job.pending is not None:
                    self._logger.error(f"action '{job.label}' timed out after {job.timeout:g}s (no answer)")
                    if job.pending.cancel is not None:
                        job.pending.cancel()
                else:
                    self._logger.error(f"action '{job.label}' timed out after {job.timeout:g}s; its thread is left "
                                       f"running ({self.hung} hung in '{self.name}')")
                job._finish(Status.TIMEOUT)
            with self._lock:
                if not self._closed:
                    for job in expired:
                        if job.pending is None:
                            self._spawn()
