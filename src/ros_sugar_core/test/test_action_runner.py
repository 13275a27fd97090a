"""ActionRunner: bounded, a deadline per job counted from its start, hung workers replaced, never blocks exit."""

from __future__ import annotations

import functools
import subprocess
import sys
import threading
from collections.abc import Iterator

import pytest

from ros_sugar.core.action_runner import ActionRunner, Pending, RunnerFull, Status
from ros_sugar.testing import wait_for


@pytest.fixture
def gates() -> Iterator[list[threading.Event]]:
    """Events that hanging jobs wait on; all set at the end so no thread outlives the test for long."""
    made: list[threading.Event] = []
    yield made
    for gate in made:
        gate.set()


def _gate(gates: list[threading.Event]) -> threading.Event:
    gate = threading.Event()
    gates.append(gate)
    return gate


def _runner_threads(name: str) -> list[str]:
    return [t.name for t in threading.enumerate() if t.name.startswith(f"{name}-") and t.is_alive()]


@pytest.mark.parametrize(("fn", "status", "value"), [
    (lambda: True, Status.SUCCEEDED, True),
    (lambda: None, Status.SUCCEEDED, None),
    (lambda: {"a": 1}, Status.SUCCEEDED, {"a": 1}),
    (lambda: 0, Status.SUCCEEDED, 0),
    (lambda: False, Status.FAILED, False),
])
def test_outcome_follows_the_success_rule(fn: object, status: Status, value: object) -> None:
    """Succeeded: ran, raised nothing, did not return False (0 and None are not False); the value is kept."""
    runner = ActionRunner("rule")
    job = runner.submit(fn, label="x", timeout=5.0)  # type: ignore[arg-type]
    assert job.wait(5.0)
    assert (job.status, job.value, job.succeeded) == (status, value, status is Status.SUCCEEDED)
    runner.shutdown()


def test_an_exception_is_an_outcome_not_a_crash() -> None:
    """A raising job is RAISED with its error; the worker lives on and runs the next job."""
    runner = ActionRunner("raises", workers=1)

    def boom() -> None:
        raise RuntimeError("boom")

    failed = runner.submit(boom, label="boom", timeout=5.0)
    after = runner.submit(lambda: 7, label="after", timeout=5.0)
    assert after.wait(5.0) and after.value == 7
    assert failed.status is Status.RAISED and str(failed.error) == "boom"
    assert "'boom' raised RuntimeError: boom" == failed.describe()
    runner.shutdown()


def test_the_deadline_starts_when_the_job_starts(gates: list[threading.Event]) -> None:
    """A job that waited in the queue longer than its timeout still runs, and succeeds."""
    runner = ActionRunner("queued", workers=1)
    gate = _gate(gates)
    first = runner.submit(lambda: gate.wait(10.0), label="slow", timeout=10.0)
    second = runner.submit(lambda: "ran", label="quick", timeout=0.2)
    wait_for(lambda: first.status is Status.RUNNING, 5.0, what="the slow job to start")
    assert not second.wait(0.4)  # queued past its own timeout, not timed out
    assert second.status is Status.QUEUED
    gate.set()
    assert second.wait(5.0) and (second.status, second.value) == (Status.SUCCEEDED, "ran")
    runner.shutdown()


def test_a_time_out_frees_the_caller_and_the_next_job_runs_on_a_live_worker(gates: list[threading.Event]) -> None:
    """With every worker hung, the time-outs are told at once and the next job still runs; hung is counted."""
    runner = ActionRunner("hangs", workers=2)
    gate = _gate(gates)
    hangs = [runner.submit(lambda: gate.wait(30.0), label=f"hang{i}", timeout=0.2) for i in (1, 2)]
    reload = runner.submit(lambda: True, label="reload", timeout=0.2)
    assert reload.wait(5.0) and reload.status is Status.SUCCEEDED
    # the second time-out may be told just after the reload ran on the first one's fresh worker
    assert all(h.wait(5.0) and h.status is Status.TIMEOUT for h in hangs)
    assert runner.hung == 2
    assert hangs[0].describe() == "'hang1' timed out after 0.2s"
    runner.shutdown()


def test_a_late_result_after_a_time_out_is_discarded(gates: list[threading.Event]) -> None:
    """The outcome of a timed-out job stays TIMEOUT and its callbacks run once, even when it returns later."""
    runner = ActionRunner("late", workers=1)
    gate = _gate(gates)
    told: list[Status] = []
    job = runner.submit(lambda: gate.wait(30.0), label="late", timeout=0.1)
    job.add_done_callback(lambda j: told.append(j.status))
    assert job.wait(5.0) and job.status is Status.TIMEOUT
    gate.set()
    wait_for(lambda: runner.hung == 0, 5.0, what="the hung thread to return")
    assert (job.status, job.value, told) == (Status.TIMEOUT, None, [Status.TIMEOUT])


def test_the_queue_is_bounded_and_a_full_queue_refuses_without_running(gates: list[threading.Event]) -> None:
    """Past queue_size waiting jobs, submit raises RunnerFull at once and the refused job never runs."""
    runner = ActionRunner("bounded", workers=1, queue_size=2)
    gate = _gate(gates)
    ran: list[str] = []
    busy = runner.submit(lambda: gate.wait(10.0), label="busy", timeout=10.0)
    wait_for(lambda: busy.status is Status.RUNNING, 5.0, what="the worker to be busy")
    queued = [runner.submit(functools.partial(ran.append, f"q{i}"), label=f"q{i}", timeout=5.0) for i in (1, 2)]
    with pytest.raises(RunnerFull, match=r"queue full \(2 waiting\): 'q3' not run"):
        runner.submit(lambda: ran.append("q3"), label="q3", timeout=5.0)
    gate.set()
    assert all(q.wait(5.0) for q in queued)
    assert ran == ["q1", "q2"]
    runner.shutdown()


def test_too_many_hung_workers_refuse_new_jobs(gates: list[threading.Event]) -> None:
    """With max_hung stuck threads the runner refuses work instead of growing without bound."""
    runner = ActionRunner("capped", workers=1, max_hung=2)
    gate = _gate(gates)
    for i in range(2):
        job = runner.submit(lambda: gate.wait(30.0), label=f"hang{i}", timeout=0.1)
        assert job.wait(5.0) and job.status is Status.TIMEOUT
    assert runner.hung == 2
    with pytest.raises(RunnerFull, match="2 actions hung"):
        runner.submit(lambda: True, label="more", timeout=1.0)
    runner.shutdown()


def test_shutdown_cancels_queued_jobs_refuses_new_ones_and_idle_workers_end(gates: list[threading.Event]) -> None:
    """After shutdown: queued jobs are CANCELLED and never run, submit is refused, idle threads exit."""
    runner = ActionRunner("closing", workers=1)
    gate = _gate(gates)
    ran: list[str] = []
    busy = runner.submit(lambda: gate.wait(10.0), label="busy", timeout=10.0)
    wait_for(lambda: busy.status is Status.RUNNING, 5.0, what="the worker to be busy")
    queued = runner.submit(lambda: ran.append("queued"), label="queued", timeout=5.0)
    runner.shutdown()
    assert queued.status is Status.CANCELLED and queued.done
    with pytest.raises(RunnerFull, match="shut down"):
        runner.submit(lambda: True, label="late", timeout=1.0)
    gate.set()
    assert busy.wait(5.0) and busy.status is Status.SUCCEEDED
    wait_for(lambda: not _runner_threads("closing"), 5.0, what="the runner's threads to end")
    assert ran == []


def test_a_hung_job_never_blocks_the_interpreter_from_exiting() -> None:
    """A process whose action hangs forever still exits (a ThreadPoolExecutor would join it at exit)."""
    code = (
        "import threading\n"
        "from ros_sugar.core.action_runner import ActionRunner, Status\n"
        "r = ActionRunner('exit', workers=1)\n"
        "job = r.submit(lambda: threading.Event().wait(), label='forever', timeout=100.0)\n"
        "while job.status is not Status.RUNNING: pass\n"
        "print('started', flush=True)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=30.0)
    assert (done.returncode, done.stdout.strip()) == (0, "started"), done.stderr


def test_a_raising_done_callback_does_not_kill_the_worker() -> None:
    """A broken done-callback is logged; the job keeps its outcome and the worker runs the next job."""
    runner = ActionRunner("callbacks", workers=1)
    first = runner.submit(lambda: 1, label="first", timeout=5.0)

    def broken(_job: object) -> None:
        raise RuntimeError("callback bug")

    first.add_done_callback(broken)
    second = runner.submit(lambda: 2, label="second", timeout=5.0)
    assert second.wait(5.0) and second.value == 2 and first.value == 1
    runner.shutdown()


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"workers": 0}, "workers must be an int >= 1"),
    ({"queue_size": True}, "queue_size must be an int >= 1"),
    ({"max_hung": 0}, "max_hung must be an int >= 1"),
])
def test_bad_runner_options_are_named(kwargs: dict[str, object], fragment: str) -> None:
    """A runner option out of its domain is refused with its name."""
    with pytest.raises(ValueError, match=fragment):
        ActionRunner("bad", **kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize("timeout", [0, -1.0, float("nan"), "5", True])
def test_a_bad_timeout_is_refused_and_nothing_runs(timeout: object) -> None:
    """A job timeout that is not a positive number is refused before the job is queued."""
    runner = ActionRunner("timeouts")
    ran: list[int] = []
    with pytest.raises(ValueError, match="timeout must be a number of seconds > 0"):
        runner.submit(lambda: ran.append(1), label="x", timeout=timeout)  # type: ignore[arg-type]
    assert runner.queued == 0 and ran == []
    runner.shutdown()


def test_a_pending_frees_its_worker_and_completes_when_told() -> None:
    """Jobs returning a Pending hold no worker: one worker starts ten of them, and each completes with the
    outcome it is told later (a value, False, an error), under the same success rule."""
    runner = ActionRunner("pending", workers=1)
    pendings = [Pending() for _ in range(10)]
    jobs = [runner.submit(functools.partial(lambda p: p, p), label=f"p{i}", timeout=30.0)
            for i, p in enumerate(pendings)]
    wait_for(lambda: all(j.status is Status.RUNNING for j in jobs), 5.0, what="all ten started on one worker")
    assert runner.submit(lambda: 5, label="after", timeout=5.0).wait(5.0)  # the worker is free
    pendings[0].resolve({"a": 1})
    pendings[1].resolve(False)
    pendings[2].fail(RuntimeError("no"))
    for p in pendings[3:]:
        p.resolve(None)
    assert all(j.wait(5.0) for j in jobs)
    assert [(j.status, j.value) for j in jobs[:2]] == [(Status.SUCCEEDED, {"a": 1}), (Status.FAILED, False)]
    assert jobs[2].status is Status.RAISED and str(jobs[2].error) == "no"
    assert all(j.succeeded for j in jobs[3:]) and runner.hung == 0
    runner.shutdown()


def test_an_unanswered_pending_times_out_cancels_and_counts_no_hung_thread() -> None:
    """A Pending never told: the job times out at its deadline, its cancel runs, no thread is hung or
    replaced, and a later answer is discarded."""
    cancelled = threading.Event()
    runner = ActionRunner("silent", workers=1)
    pending = Pending(cancel=cancelled.set)
    job = runner.submit(lambda: pending, label="silent", timeout=0.2)
    assert job.wait(5.0) and job.status is Status.TIMEOUT and cancelled.is_set()
    assert runner.hung == 0 and len(_runner_threads("silent")) == 2  # one worker and the watchdog
    pending.resolve(True)
    assert job.status is Status.TIMEOUT
    runner.shutdown()


class _Unprintable(Exception):
    def __str__(self) -> str:
        raise RuntimeError("no text")


def _deep(levels: int) -> list[object]:
    value: list[object] = []
    for _ in range(levels):
        value = [value]
    return value


@pytest.mark.parametrize(("fn", "fragment"), [
    (lambda: _deep(5000), "[[[[...]]]]"),
    (functools.partial(_deep, 5000), "[[[[...]]]]"),
    (lambda: "x" * 100000, "..."),
])
def test_describe_bounds_any_value(fn: object, fragment: str) -> None:
    """A value nested 5000 deep or 100 kB long is described in a bounded line (repr would raise or flood)."""
    runner = ActionRunner("shown")
    job = runner.submit(fn, label="v", timeout=5.0)  # type: ignore[arg-type]
    assert job.wait(5.0)
    text = job.describe()
    assert fragment in text and len(text) < 500, text[:600]
    runner.shutdown()


def test_a_job_raising_an_unprintable_error_is_described_and_its_callbacks_run() -> None:
    """An exception whose __str__ raises is still a RAISED outcome with a describable line."""
    runner = ActionRunner("unprintable", workers=1)

    def boom() -> None:
        raise _Unprintable

    job = runner.submit(boom, label="boom", timeout=5.0)
    assert job.wait(5.0) and job.status is Status.RAISED
    assert job.describe() == "'boom' raised _Unprintable: <_Unprintable that cannot be shown: RuntimeError>"
    assert runner.submit(lambda: 7, label="after", timeout=5.0).wait(5.0)
    runner.shutdown()


# --- run_inline: the caller's thread, the same outcome rules -----------------------------------------
def test_run_inline_runs_on_the_callers_thread_with_the_same_outcomes() -> None:
    runner = ActionRunner("inline", workers=1)
    try:
        here = threading.current_thread().name
        job = runner.run_inline(lambda: threading.current_thread().name, label="where", timeout=5.0)
        assert job.done and job.status is Status.SUCCEEDED and job.value == here
        assert job.ran_for is not None and 0 <= job.ran_for < 5.0
        assert runner.run_inline(lambda: False, label="no", timeout=5.0).status is Status.FAILED
        raised = runner.run_inline(lambda: 1 / 0, label="boom", timeout=5.0)
        assert raised.status is Status.RAISED and isinstance(raised.error, ZeroDivisionError)
    finally:
        runner.shutdown()
    with pytest.raises(RunnerFull, match="shut down"):
        runner.run_inline(lambda: True, label="late", timeout=5.0)


def test_run_inline_past_its_deadline_is_a_timeout_and_its_value_discarded() -> None:
    now = [0.0]

    def slow() -> bool:
        now[0] = 10.0  # started at 0, returns at 10: over its 5 s deadline
        return True

    runner = ActionRunner("inline", workers=1, clock=lambda: now[0])
    try:
        job = runner.run_inline(slow, label="slow", timeout=5.0)
        assert job.status is Status.TIMEOUT and job.value is None and job.ran_for == 10.0
    finally:
        runner.shutdown()


def test_run_inline_of_a_pending_is_timed_out_by_the_watchdog() -> None:
    runner = ActionRunner("inline", workers=1)
    cancelled = threading.Event()
    try:
        job = runner.run_inline(lambda: Pending(cancel=cancelled.set), label="asked", timeout=0.2)
        assert not job.done  # no thread waits for the answer
        assert job.wait(5.0) and job.status is Status.TIMEOUT and cancelled.is_set() and runner.hung == 0
        answered = Pending()
        job = runner.run_inline(lambda: answered, label="answered", timeout=5.0)
        answered.resolve(7)
        assert job.wait(5.0) and job.status is Status.SUCCEEDED and job.value == 7
    finally:
        runner.shutdown()
