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

Blocks (issue 27): cases the compiled loop takes (:func:`executor_lockstep.lockstep_case`) are sent
as blocks of up to ``BLOCK_MAX`` in one message and run in lockstep, ``lanes`` at a time; the worker
answers each case as it finishes (any order within its block). When a worker dies running a block,
every case of that block it had not answered was running: each is retried once alone (a one-case
message), so the case that killed it is found and the others are not blamed.

Which worker runs which case (:mod:`executor_affinity`): each worker has its own queue, a contiguous run of the
cases grouped by their set-up (path and controller), and takes from the back of the longest other queue once
its own is empty; a dead worker's unsent messages go back to the front of its queue. Each worker's BLAS runs
on one thread (one worker per core).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
from collections import deque
from multiprocessing.connection import wait
from typing import Any, Iterator, Sequence

from pathfollow import interrupts
from pathfollow.experiments.case import Case
from pathfollow.experiments.executor_affinity import affinity_queues, take
from pathfollow.experiments.executor_base import Outcome, Reduce, WorkerDied, run_one, transportable
from pathfollow.experiments.executor_lockstep import LANES, block_size, lockstep_case, run_block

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


def _serve(conn, reduce: Reduce | None, registrations: dict, parent_pid: int | None = None, inherited: Sequence[Case] | None = None,
           lanes: int = LANES) -> None:
    """Worker loop: receive (index, case), or the index alone of a case in ``inherited`` (a forked
    worker's copy of the parent's list: no case is pickled), or a list of those (a block, run in
    lockstep), send back (index, result, wall seconds) per case; None ends it. The worker ends when
    its parent dies (killed included)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    interrupts.default_sigterm()  # the parent's terminate() must end a forked worker, not raise in it
    interrupts.forget()  # a forked copy of an interrupt the parent recorded is the parent's: else the first
    # case's sample check raised it here, a KeyboardInterrupt traceback per worker (SIGINT 0.7 s into a sweep)
    parent_pid = os.getppid() if parent_pid is None else parent_pid
    _die_with_parent(parent_pid)
    _one_blas_thread()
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
        if isinstance(msg, list):  # a block
            block = [(m, inherited[m]) if inherited is not None else m for m in msg]
            answers = run_block(block, reduce, lanes=lanes)
        else:
            index, case = (msg, inherited[msg]) if inherited is not None else msg
            answers = iter([(index, *run_one(case, reduce))])
        for index, result, wall in answers:
            if not _answer(conn, index, result, wall):
                return


def _one_blas_thread() -> None:
    """The worker's BLAS on one thread. A forked worker inherits OpenBLAS with a thread per core, and the pool
    runs a worker per core: a worker's matrix products (sta-rate's reference plan at a reset) took the other
    worker's core. 1,000 dlc-120 cases with no plan on disk: 9.2-9.7 s, 6.6-7.8 s on one thread."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # an install without it: the pool still runs, oversubscribed where it multiplies matrices
        return
    threadpool_limits(limits=1, user_api="blas")


def _answer(conn, index: int, result, wall: float) -> bool:
    """Send one case's result; False where the parent is gone."""
    if isinstance(result, BaseException):
        result = transportable(result)
    try:
        conn.send((index, result, wall))
    except (BrokenPipeError, EOFError, OSError):
        return False
    except Exception as exc:  # the result itself does not pickle: say so as the case's error
        conn.send((index, transportable(TypeError(f"result of the case cannot be pickled: {exc}")), wall))
    return True


class _Worker:
    def __init__(self, ctx, reduce: Reduce | None, registrations: dict | None = None, cases: Sequence[Case] | None = None,
                 lanes: int = LANES) -> None:
        self.conn, child = ctx.Pipe()
        # a forked worker inherits the case list as it is in memory; a spawned one gets each case pickled
        self.inherits = cases is not None and ctx.get_start_method() == "fork"
        self.process = ctx.Process(target=_serve, args=(child, reduce, registrations or {}, os.getpid(), cases if self.inherits else None, lanes),
                                   daemon=True)
        self.process.start()
        child.close()
        # the messages sent and not wholly answered, oldest (running) first: each the case indices not yet answered
        self.blocks: deque[list[int]] = deque()

    @property
    def tasks(self) -> int:
        return len(self.blocks)

    def answered(self, index: int) -> None:
        for block in self.blocks:
            if index in block:
                block.remove(index)
                break
        while self.blocks and not self.blocks[0]:
            self.blocks.popleft()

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


def _dispatch(pool: list[_Worker], queues: list[deque[int]], solo: deque[int], cases: Sequence[Case], attempts: list[int],
              blockable: list[bool], size: int) -> None:
    """Keep every worker's pipe at PREFETCH messages while the queues last: a retry alone, else a block of
    the next cases that go to lockstep (up to ``size``, from the worker's own queue, else the back of the
    longest: executor_affinity), else the next case alone."""
    for k, w in enumerate(pool):
        while w.tasks < PREFETCH and (solo or any(queues)):
            block = [solo.popleft()] if solo else take(queues, k, size, blockable.__getitem__)
            for i in block:
                attempts[i] += 1
            w.blocks.append(list(block))
            message: Any
            if len(block) > 1:
                message = block if w.inherits else [(i, cases[i]) for i in block]
            else:
                message = block[0] if w.inherits else (block[0], cases[block[0]])
            try:
                w.conn.send(message)
            except OSError:  # died between cases: found dead by the next wait
                break


def iter_pool(cases: Sequence[Case], *, workers: int, reduce: Reduce | None = None, start_method: str | None = None,
              registrations: dict | None = None, lanes: int = LANES) -> Iterator[Outcome]:
    ctx = _context(start_method)
    n_workers = min(workers, len(cases))
    queues = affinity_queues(cases, n_workers)  # cases that share a set-up, to one worker (executor_affinity)
    solo: deque[int] = deque()  # cases retried alone after their worker died
    attempts = [0] * len(cases)
    blockable = [lanes > 1 and lockstep_case(c) for c in cases]
    size = block_size(sum(blockable), workers)
    pending = len(cases)
    pool = [_Worker(ctx, reduce, registrations, cases, lanes) for _ in range(n_workers)]
    clean = False
    try:
        while pending:
            _dispatch(pool, queues, solo, cases, attempts, blockable, size)
            busy = [w for w in pool if w.tasks]
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            finished = []
            for k, w in enumerate(pool):
                if not w.tasks or (w.conn not in ready and w.process.sentinel not in ready):
                    continue
                if w.conn in ready:
                    try:
                        while w.tasks and w.conn.poll():  # every answer already there
                            i, result, wall = w.conn.recv()
                            w.answered(i)  # (a block's answers come in the order its cases finish)
                            finished.append(Outcome(i, result, wall, attempts[i]))
                        continue
                    except (EOFError, OSError):
                        pass
                    if w.process.is_alive() or not w.tasks:
                        continue
                # the worker died running its oldest message: replace it, retry each of its unanswered
                # cases once, alone; the messages queued behind it never started and go back as they were
                running = w.blocks.popleft()
                for block in reversed(w.blocks):
                    for j in reversed(block):
                        attempts[j] -= 1
                        queues[k].appendleft(j)
                w.blocks.clear()
                code = w.process.exitcode
                w.stop(now=True)
                pool[k] = _Worker(ctx, reduce, registrations, cases, lanes)
                for i in running:
                    if attempts[i] < MAX_ATTEMPTS:
                        solo.append(i)
                    else:
                        finished.append(Outcome(i, WorkerDied(attempts[i], f"exit code {code}"), 0.0, attempts[i]))
            _dispatch(pool, queues, solo, cases, attempts, blockable, size)  # workers compute while the consumer commits what finished
            for outcome in finished:
                pending -= 1
                yield outcome
        clean = True
    finally:  # normal end: ask workers to leave; Ctrl-C or an abandoned iteration: kill them now
        for w in pool:
            w.stop(now=not clean)
