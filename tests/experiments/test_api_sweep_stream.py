"""pf.sweep streams a large plan as ``pathfollow sweep`` does (issue 26): its first case runs after one batch of cases
is built, not after all of them. The probe is a controller that stops the sweep (KeyboardInterrupt) in its
first ``reset``: by then a 20,000-case grid (above STREAM_ABOVE) must have built at most one batch of cases,
and the traced memory must be that of a batch (building the whole grid took 20,000 cases of ~4 kB)."""

from __future__ import annotations

import time
import tracemalloc

import pytest

import pathfollow as pf
from pathfollow.experiments import sweep as sweep_module
from pathfollow.experiments.sweep_stream import BATCH_SIZES, STREAM_ABOVE

AXES = {"sim.initial_offset": [round(0.001 * i, 3) for i in range(200)], "sim.seed": list(range(100))}  # 20,000 cases
SIM = {"duration": 0.5}


class Reached(pf.Controller):
    """Holds the wheels straight; stops the sweep when the first case starts."""

    name = "api-stream-probe"
    at: dict = {}

    def reset(self, context):
        super().reset(context)
        Reached.at.setdefault("first", (time.perf_counter(), tracemalloc.get_traced_memory()[1], built[0]))
        raise KeyboardInterrupt

    def compute(self, m):
        return 0.0


built = [0]


def test_a_large_plan_runs_its_first_case_after_one_batch(monkeypatch, tmp_path):
    assert len(AXES["sim.initial_offset"]) * len(AXES["sim.seed"]) > STREAM_ABOVE
    small = pf.sweep({"sim.seed": [0, 1]}, "straight", "stanley", sim=SIM)  # imports and compiled kernels ready before the measure
    assert list(small["status"]) == ["completed", "completed"]
    make_point = sweep_module.make_point

    def counted(*args, **kwargs):
        built[0] += 1
        return make_point(*args, **kwargs)

    monkeypatch.setattr(sweep_module, "make_point", counted)
    tracemalloc.start()
    try:
        t0 = time.perf_counter()
        with pytest.raises(KeyboardInterrupt):
            pf.sweep(AXES, "straight", Reached, sim=SIM, out=tmp_path / "big")
    finally:
        tracemalloc.stop()
    first, peak, cases_built = Reached.at["first"]
    print(f"first case after {first - t0:.2f} s, {cases_built} cases built, traced peak {peak / 1e6:.1f} MB")
    assert cases_built <= BATCH_SIZES[0]  # one batch, not 20,000
    assert peak < 40e6
    assert first - t0 < 20.0
