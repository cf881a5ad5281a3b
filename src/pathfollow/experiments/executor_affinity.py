"""Which worker of the local pool runs which case: cases that share a set-up go to one worker (issue 27).

Why. A controller's reset can compute something costly that depends only on the path and the controller's
own set-up, never on the plant: ``sta-rate``'s reference plan (0.3-0.6 s per path and speed on ``dlc-120``),
remembered per process and on disk (:mod:`pathfollow.cache`). A sweep over mass x tyre x friction x speed
lists its cases with the speed varying fastest; sent in that order, every worker met every speed in its
first block and planned each one itself (1,000 ``dlc-120`` cases on 2 workers: 9 plans in each worker, the
same 9; 11.5-12 s cold against 6.0-6.5 s with the plans on disk).

What. Cases are grouped by their set-up key (every :class:`~pathfollow.experiments.case.Case` field but the
plant's: ``plant``, ``vehicle``, ``tire``, ``faults``, ``label`` and ``sim`` beside its ``control_dt``), groups in
the order they first appear, and the grouped list is cut into one contiguous run per worker, of equal
length. A worker takes its next cases from the front of its own run; one whose run is empty takes from the
back of the longest other run (work stealing), so the load stays balanced and a group is split across
workers at most at a run's cut and in the last steals. Only the order in which cases run changes: a case's
result never depends on its batch or its neighbours (tests/sim/test_lockstep.py), and each result is
answered under its own index.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from typing import Sequence

from pathfollow.experiments.case import Case

PLANT_FIELDS = frozenset({"plant", "vehicle", "tire", "faults", "label", "sim"})  # not part of what a reset sees


def setup_key(case: Case) -> str:
    """What the case's path and controller are set up from: its fields but the plant's, and the control period.
    Equal cases give equal keys; a key that differs only splits a group (never a result)."""
    shared = tuple((f.name, getattr(case, f.name)) for f in dataclasses.fields(case) if f.name not in PLANT_FIELDS)
    return repr((shared, case.sim.control_dt))


def affinity_queues(cases: Sequence[Case], workers: int) -> list[deque[int]]:
    """One queue of case indices per worker: the cases grouped by :func:`setup_key` (groups in order of first
    appearance, cases in their order within a group), cut into ``workers`` contiguous runs of equal length."""
    groups: dict[str, list[int]] = {}
    for i, case in enumerate(cases):
        groups.setdefault(setup_key(case), []).append(i)
    order = [i for members in groups.values() for i in members]
    workers = max(1, workers)
    cuts = [len(order) * k // workers for k in range(workers + 1)]
    return [deque(order[cuts[k]:cuts[k + 1]]) for k in range(workers)]


def take(queues: list[deque[int]], worker: int, limit: int, fits=lambda i: True) -> list[int]:
    """The next cases for ``worker``: up to ``limit`` from the front of its own queue, else from the back of the
    longest other queue; a run of consecutive cases for which ``fits`` holds (a block), or one case alone
    (the first does not fit). Empty when every queue is."""
    own = queues[worker]
    if own:
        source, pop = own, own.popleft
        peek = lambda: source[0]  # noqa: E731
    else:
        source = max(queues, key=len)
        if not source:
            return []
        pop = source.pop
        peek = lambda: source[-1]  # noqa: E731
    block = [pop()]
    while fits(block[0]) and source and fits(peek()) and len(block) < limit:
        block.append(pop())
    return block
