"""The lanes plant's observation (sim/kernel_lanes.observe_lanes): its outputs come from one more vectorised
right-hand side at the period's end (gather_advance), not from ``dual_track.outputs`` per car. At random
states of many cars it equals the scalar kernel's observation: ax and ay to rounding against
``dual_track.outputs`` (the independent formula), every other entry bit for bit (the same geometry)."""

from __future__ import annotations

import numpy as np
import pytest

from pathfollow.models import dual_track as D
from pathfollow.models.registry import get_model
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim import kernel as K
from pathfollow.sim import integrators_lanes as IL
from pathfollow.sim import loop as L
from pathfollow.sim.config import SimConfig
from pathfollow.sim.integrators import EXACT_ACTUATOR
from pathfollow.sim.kernel_lanes import LanesWork, gather_advance, observe_lanes
from pathfollow.sim.plant import PlantSetup

AX, AY = K.O_AX, K.O_AY

pytestmark = pytest.mark.slow  # gather_advance is compiled per process (not cached on its own): ~60 s cold


def _cars(n: int, seed: int):
    """``n`` cars near a curving path: the start state perturbed (speeds from reversing to 40 m/s, slips,
    wheel speeds, yaw, load transfer), one kernel configuration each with zero plant steps (the outputs at
    the state)."""
    s = np.linspace(0.0, 300.0, 301)
    path = ReferencePath.from_waypoints(s, 8.0 * np.sin(s / 40.0), np.full_like(s, 20.0))
    run = L.start(path, PlantSetup(), SimConfig(plant_kernel="lanes"))
    rng = np.random.default_rng(seed)
    X = np.repeat(run.x[None], n, 0)
    X[:, D.S_X] += rng.uniform(0.0, 250.0, n)
    X[:, D.S_Y] += rng.normal(0.0, 0.5, n)
    X[:, D.S_YAW] += rng.normal(0.0, 0.2, n)
    X[:, D.S_VX] = rng.uniform(-1.0, 40.0, n)
    X[:, D.S_VY] = rng.normal(0.0, 1.0, n)
    X[:, D.S_R] = rng.normal(0.0, 0.5, n)
    X[:, 6:10] *= rng.uniform(0.5, 1.5, (n, 4))  # wheel speeds
    X[:, 10:18] = rng.normal(0.0, 0.05, (n, 8))  # longitudinal and lateral slips (the tyre forces)
    X[:, 18:] = rng.normal(0.0, 2.0, (n, D.N_STATES - 18))  # filtered accelerations (load transfer), speed integral
    P = np.repeat(run.p[None], n, 0)
    CFG = np.repeat(run.cfg[None], n, 0)
    CFG[:, K.C_N_SUB] = 0.0  # no plant step: the outputs at the state itself
    CFG[:, K.C_SPEED_TARGET] = rng.uniform(5.0, 35.0, n)
    OBS = np.repeat(run.obs[None], n, 0)
    OBS[:, K.O_STEER] = rng.uniform(-0.3, 0.3, n)
    OBS[:, K.O_INDEX] = OBS[:, K.O_INDEX_FRONT] = -1  # a global search: the cars are anywhere along the path
    return run, X, P, CFG, OBS


def test_the_vectorised_outputs_equal_the_scalar_observation():
    n = 21  # three blocks, the last one padded
    run, X, P, CFG, OBS = _cars(n, seed=7)
    lanes_obs = OBS.copy()
    go, *work = LanesWork(n).arrays
    go[:] = np.arange(n)
    gather_advance(n, go, X, P, CFG, lanes_obs, *work)
    ctrl = work[2]
    _, scalar_step = K.make_kernel(get_model("dual-track"), EXACT_ACTUATOR)
    observe_finite, _ = K.kernel_parts(scalar_step)
    for b in range(n):
        assert observe_lanes(X[b], run.path2d, CFG[b], lanes_obs[b], ctrl[b])
        scalar_obs = OBS[b].copy()
        assert observe_finite(X[b], P[b], run.path2d, CFG[b], scalar_obs)
        truth = D.outputs(0.0, X[b], np.array([OBS[b, K.O_STEER], CFG[b, K.C_SPEED_TARGET]]), P[b])
        for slot, out in ((AX, 5), (AY, 4)):
            assert abs(lanes_obs[b, slot] - truth[out]) <= 1e-12 * (1.0 + abs(truth[out])), (b, slot)
        others = [k for k in range(K.N_OBS) if k not in (AX, AY)]
        np.testing.assert_array_equal(lanes_obs[b, others], scalar_obs[others])
    assert np.ptp(lanes_obs[:, AY]) > 1.0  # the cars differ (a test over one state would prove little)


def test_a_failed_period_is_not_observed():
    run, X, P, CFG, OBS = _cars(8, seed=1)
    go, *work = LanesWork(8).arrays
    go[:] = np.arange(8)
    gather_advance(8, go, X, P, CFG, OBS, *work)
    row = work[2][3].copy()
    row[IL.A_GO] = 0.0  # the period failed
    before = OBS[3].copy()
    assert not observe_lanes(X[3], run.path2d, CFG[3], OBS[3], row)
    np.testing.assert_array_equal(OBS[3], before)
    X[4, D.S_VY] = np.nan  # a non-finite state observed: not finite
    assert not observe_lanes(X[4], run.path2d, CFG[4], OBS[4], work[2][4])
