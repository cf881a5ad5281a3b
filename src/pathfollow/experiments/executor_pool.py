"""A pool of worker processes that loses no case.

Each worker holds one pipe to the parent and runs its cases one at a time, in the order
sent; the parent keeps :data:`PREFETCH` cases in each worker's pipe, so that a worker
starts its next case at once instead of waiting for the parent to wake up and send it.
A forked worker inherits the list of cases and is sent each case's index only (a spawned
one is sent the case itself, pickled).
When a worker dies the parent knows exactly which case it was running (the oldest one
it has not answered): that case is retried once on a fresh worker and, if that one dies
too, its result is a :class:`WorkerDied`; the cases queued behind it go back to the
queue untouched (no attempt counted). Workers ignore SIGINT: on Ctrl-C (or when the consumer stops iterating)
the parent kills them at once instead of waiting for their cases to finish.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
from collections import deque
from multiprocessing.connection import wait
from typing import Iterator, Sequence

from pathfollow.experiments.case import Case
from pathfollow.experiments.executor_base import Outcome, Reduce, WorkerDied, run_one, transportable

MAX_ATTEMPTS = 2  # a case whose worker dies is retried once
PREFETCH = 2  # cases in flight per worker: the one running and the next
PARENT_CHECK_S = 1.0  # an idle worker checks this often that its parent is alive
PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _die_with_parent(parent_pid: int) -> None:
    """Linux: have the kernel kill this worker when the parent dies, even by SIGKILL. Elsewhere the
    idle loop's parent check does it. (A forked worker holds copies of the pipes' parent ends, its
    own and its elder siblings', so a dead parent never shows as end-of-file on its pipe.)"""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent_pid:  # died before the request took effect
        os._exit(0)


def _serve(conn, reduce: Reduce | None, registrations: dict, parent_pid: int | None = None, inherited: Sequence[Case] | None = None) -> None:
    """Worker loop: receive (index, case), or the index alone of a case in ``inherited`` (a forked
    worker's copy of the parent's list: no case is pickled), send back (index, result, wall
    seconds); None ends it. The worker ends when its parent dies (killed included)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    parent_pid = os.getppid() if parent_pid is None else parent_pid
    _die_with_parent(parent_pid)
    if registrations:  # a spawned worker: the parent's run-time controllers
        from pathfollow.experiments.executor_base import register_in_worker

        register_in_worker(registrations)
    while True:
        try:
            while not conn.poll(PARENT_CHECK_S):
                if os.getppid() != parent_pid:
                    return  # the parent is gone: nobody will read a result
            msg = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        if msg is None:
            return
        index, case = (msg, inherited[msg]) if inherited is not None else msg
        result, wall = run_one(case, reduce)
        if isinstance(result, BaseException):
            result = transportable(result)
        try:
            conn.send((index, result, wall))
        except (BrokenPipeError, EOFError, OSError):
            return
        except Exception as exc:  # the result itself does not pickle: say so as the case's error
            conn.send((index, transportable(TypeError(f"result of the case cannot be pickled: {exc}")), wall))


class _Worker:
    def __init__(self, ctx, reduce: Reduce | None, registrations: dict | None = None, cases: Sequence[Case] | None = None) -> None:
        self.conn, child = ctx.Pipe()
        # a forked worker inherits the case list as it is in memory; a spawned one gets each case pickled
        self.inherits = cases is not None and ctx.get_start_method() == "fork"
        self.process = ctx.Process(target=_serve, args=(child, reduce, registrations or {}, os.getpid(), cases if self.inherits else None), daemon=True)
        self.process.start()
        child.close()
        self.tasks: deque[int] = deque()  # case indices sent and not answered, oldest (running) first

    def stop(self, *, now: bool) -> None:
        if now:
            self.process.kill()
        else:
            try:
                self.conn.send(None)
            except OSError:
                pass
        self.process.join(timeout=2.0)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout=1.0)
        self.conn.close()


def _context(start_method: str | None = None):
    methods = mp.get_all_start_methods()
    return mp.get_context(start_method or ("fork" if "fork" in methods else "spawn"))


def _dispatch(pool: list[_Worker], queue: deque[int], cases: Sequence[Case], attempts: list[int]) -> None:
    """Keep every worker's pipe at PREFETCH cases while the queue lasts."""
    for w in pool:
        while len(w.tasks) < PREFETCH and queue:
            i = queue.popleft()
            attempts[i] += 1
            w.tasks.append(i)
            try:
                w.conn.send(i if w.inherits else (i, cases[i]))
            except OSError:  # died between cases: found dead by the next wait
                break


def iter_pool(cases: Sequence[Case], *, workers: int, reduce: Reduce | None = None, start_method: str | None = None,
              registrations: dict | None = None) -> Iterator[Outcome]:
    ctx = _context(start_method)
    queue: deque[int] = deque(range(len(cases)))
    attempts = [0] * len(cases)
    pending = len(cases)
    pool = [_Worker(ctx, reduce, registrations, cases) for _ in range(min(workers, len(cases)))]
    clean = False
    try:
        while pending:
            _dispatch(pool, queue, cases, attempts)
            busy = [w for w in pool if w.tasks]
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            finished = []
            for k, w in enumerate(pool):
                if not w.tasks or (w.conn not in ready and w.process.sentinel not in ready):
                    continue
                if w.conn in ready:
                    try:
                        while w.tasks and w.conn.poll():  # every answer already there
                            message = w.conn.recv()
                            i = w.tasks.popleft()  # answers come in the order the cases were sent
                            finished.append(Outcome(i, message[1], message[2], attempts[i]))
                        continue
                    except (EOFError, OSError):
                        pass
                    if w.process.is_alive() or not w.tasks:
                        continue
                # the worker died running its oldest case: replace it, retry that case once;
                # the ones queued behind it never started and go back as they were
                i = w.tasks.popleft()
                for j in reversed(w.tasks):
                    attempts[j] -= 1
                    queue.appendleft(j)
                w.tasks.clear()
                code = w.process.exitcode
                w.stop(now=True)
                pool[k] = _Worker(ctx, reduce, registrations, cases)
                if attempts[i] < MAX_ATTEMPTS:
                    queue.appendleft(i)
                else:
                    finished.append(Outcome(i, WorkerDied(attempts[i], f"exit code {code}"), 0.0, attempts[i]))
            _dispatch(pool, queue, cases, attempts)  # workers compute while the consumer commits what finished
            for outcome in finished:
                pending -= 1
                yield outcome
        clean = True
    finally:  # normal end: ask workers to leave; Ctrl-C or an abandoned iteration: kill them now
        for w in pool:
            w.stop(now=not clean)
