"""Where `vpasm serve` spends its threads: each request's work by its cost class (the table
`COST` in `vpasm.serve.app` says which route is which), on workers of that class only.

A class has its own worker threads and its own queue, so a check never waits behind a render.
The queue is bounded twice: in all (`Pool.max_waiting`) and per client (`Pool.per_client`, a
client being its address), and `Busy` (HTTP 429 with Retry-After) says so when either is full.
Waiting requests are taken round-robin over the clients that have any, so one student asking
for ten renders delays the others by one render, not ten. A job whose client has gone is
dropped before it starts (`Job.abandon`), and a running one stops at its next checkpoint
(`core.Work.check`, between the chunks of vertices and the stages of a render), where its time
limit is checked too (`core.TimeLimit`).

OpenGL runs on the heavy workers themselves: vpasm's headless context
(`vpasm.sim.backends.gl.gl_context`) is made current on whichever thread draws, under its lock.

On Linux the heavy workers (and so Mesa's rasterizer threads, which they start) run at a lower
CPU priority (`lower_priority`): when renders keep every core busy, the
event loop and the cheap workers still get the CPU at once.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any, Final, TypeVar

from . import core

T = TypeVar("T")

#: The cost classes. ``cheap``: answered in milliseconds whatever the input (check, format, the
#: listings, one exercise's vertex); ``heavy``: runs a program over a whole sphere (render, pick).
CHEAP: Final = "cheap"
HEAVY: Final = "heavy"


class Busy(Exception):
    """The queue of a cost class is full, in all or for this client (HTTP 429)."""

    def __init__(self, message: str, retry_after: int) -> None:
        super().__init__(message)
        self.retry_after = retry_after


#: How much lower (nice) the heavy threads run.
NICER: Final = 10


def lower_priority(by: int = NICER) -> None:
    """Run the calling thread ``by`` nice levels lower (Linux only: there a thread has a
    priority of its own; elsewhere setpriority would change the whole process)."""
    if sys.platform == "linux" and by:
        tid = threading.get_native_id()
        try:
            os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + by)
        except OSError:  # not allowed here: the thread keeps the process's priority
            pass


@dataclass(eq=False)
class Job(core.Work):
    """One request's work: ``fn(*args)``, or ``fn(*args, work=job)`` for a function that
    passes checkpoints. ``future`` gets its answer (or its exception)."""

    fn: Callable[..., Any]
    args: tuple[Any, ...]
    client: str
    limit: float | None
    takes_work: bool = False
    future: Future[Any] = field(default_factory=Future)
    gone: threading.Event = field(default_factory=threading.Event)
    started: float | None = None

    def drop(self) -> None:
        """Never run: its answer is `core.Abandoned`."""
        self.gone.set()
        if not self.future.done():
            self.future.set_exception(core.Abandoned("the client went away"))

    def check(self) -> None:
        if self.gone.is_set():
            raise core.Abandoned("the client went away")
        if self.limit is not None and self.started is not None \
                and time.monotonic() - self.started > self.limit:
            raise core.TimeLimit(f"this request ran for more than the server's limit of "
                                 f"{self.limit:g} s and was stopped: ask for a smaller sphere "
                                 "or picture, or a shorter program")

    def run(self) -> tuple[Any, BaseException | None]:
        """(the answer, None) or (None, the exception), for `answer`."""
        self.started = time.monotonic()
        try:
            self.check()
            return (self.fn(*self.args, work=self) if self.takes_work
                    else self.fn(*self.args)), None
        except BaseException as exc:  # handed to whoever waits for the answer
            return None, exc

    def answer(self, outcome: tuple[Any, BaseException | None]) -> None:
        result, exc = outcome
        if exc is not None:
            self.future.set_exception(exc)
        else:
            self.future.set_result(result)


class Pool:
    """The workers of one cost class and their queue (see the module's docstring)."""

    def __init__(self, name: str, workers: int, *, max_waiting: int, per_client: int,
                 limit: float | None, nicer: int = 0) -> None:
        if workers < 1:
            raise ValueError(f"{name}: at least one worker, not {workers}")
        self.name, self.workers, self.max_waiting = name, workers, max_waiting
        self.per_client, self.limit, self.nicer = per_client, limit, nicer
        self._lock = threading.Condition()
        self._queues: dict[str, deque[Job]] = {}
        self._turns: deque[str] = deque()  # clients with waiting jobs, in turn
        self._held: dict[str, int] = {}  # per client: jobs waiting or running
        self._waiting = 0
        self._threads: list[threading.Thread] = []
        self._closed = False
        self._ready = threading.Event()
        self._ready.set()
        #: done: answered; stopped: stopped at a checkpoint (client gone, or past the time
        #: limit); dropped: never started (client gone); refused: `Busy`.
        self.counts = {"done": 0, "stopped": 0, "dropped": 0, "refused": 0, "running": 0}
        self._seconds = 0.0  # time the finished jobs ran, for Retry-After

    def submit(self, client: str, fn: Callable[..., Any], *args: Any,
               takes_work: bool = False) -> Job:
        """Queue ``fn(*args)`` for ``client``; `Busy` when the queue is full."""
        job = Job(fn, args, client, self.limit, takes_work)
        with self._lock:
            if self._closed:
                raise RuntimeError(f"the {self.name} workers have stopped")
            held = self._held.get(client, 0)
            if self._waiting >= self.max_waiting or held >= self.per_client:
                self.counts["refused"] += 1
                mine = (f"you have {held} waiting or running (at most {self.per_client})"
                        if held >= self.per_client else f"{self._waiting} are waiting")
                raise Busy(f"the server is busy with {self.name} requests: {mine}; "
                           f"try again in a moment", self._retry_after())
            self._held[client] = held + 1
            if client not in self._queues:
                self._queues[client] = deque()
                self._turns.append(client)
            self._queues[client].append(job)
            self._waiting += 1
            self._start_workers()
            self._lock.notify()
        return job

    def _retry_after(self) -> int:
        ran = self.counts["done"] + self.counts["stopped"]
        mean = self._seconds / ran if ran else 1.0
        return max(1, math.ceil(mean * (self._waiting + 1) / self.workers))

    def _start_workers(self) -> None:
        while len(self._threads) < self.workers:
            t = threading.Thread(target=self._work, daemon=True,
                                 name=f"vpasm-{self.name}-{len(self._threads)}")
            self._threads.append(t)
            t.start()

    def hold(self) -> threading.Event:
        """Start no job until the event returned is set (the clocks of the jobs waiting do
        not run meanwhile): for the warm-up, whose compiling would count against the time
        limit of whatever ran beside it."""
        self._ready = threading.Event()
        return self._ready

    def _take(self) -> Job | None:
        """The next job, round-robin over the clients; None once closed."""
        self._ready.wait()
        with self._lock:
            while True:
                while not self._turns and not self._closed:
                    self._lock.wait()
                if self._closed:
                    return None
                client = self._turns.popleft()
                queue = self._queues[client]
                job = queue.popleft()
                self._waiting -= 1
                if queue:
                    self._turns.append(client)
                else:
                    del self._queues[client]
                if job.gone.is_set() or not job.future.set_running_or_notify_cancel():
                    self.counts["dropped"] += 1
                    self._release(client)
                    job.drop()
                    continue
                self.counts["running"] += 1
                return job

    def abandon(self, job: Job) -> None:
        """``job``'s client has gone: drop it if it waits; if it runs, it stops at its next
        checkpoint."""
        with self._lock:
            job.gone.set()
            queue = self._queues.get(job.client)
            if queue is None or job not in queue:
                return
            queue.remove(job)
            self._waiting -= 1
            if not queue:
                del self._queues[job.client]
                self._turns.remove(job.client)
            self.counts["dropped"] += 1
            self._release(job.client)
        job.drop()

    def _release(self, client: str) -> None:
        left = self._held[client] - 1
        if left:
            self._held[client] = left
        else:
            del self._held[client]

    def _work(self) -> None:
        lower_priority(self.nicer)
        while (job := self._take()) is not None:
            outcome = job.run()
            stopped = isinstance(outcome[1], core.Abandoned | core.TimeLimit)
            with self._lock:  # counted before anyone is answered
                self.counts["running"] -= 1
                self.counts["stopped" if stopped else "done"] += 1
                self._seconds += time.monotonic() - (job.started or time.monotonic())
                self._release(job.client)
            job.answer(outcome)

    def status(self) -> dict[str, Any]:
        with self._lock:
            return {"workers": self.workers, "waiting": self._waiting,
                    "max_waiting": self.max_waiting, "per_client": self.per_client,
                    "time_limit_s": self.limit, **self.counts}

    def close(self) -> None:
        """Stop the workers once their jobs end; waiting jobs are cancelled."""
        with self._lock:
            self._closed = True
            waiting = [job for queue in self._queues.values() for job in queue]
            self._queues.clear()
            self._turns.clear()
            self._lock.notify_all()
        for job in waiting:
            job.drop()


__all__ = ["CHEAP", "HEAVY", "NICER", "Busy", "Job", "Pool", "lower_priority"]
