"""The kernel's observation vector and Measurement share one layout, bound by name."""

import math

import numpy as np
import pytest

from pathfollow.controllers.base import Measurement
from pathfollow.models.registry import get_model, model_names
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim import kernel as K
from pathfollow.sim.simulator import TRACE_COLUMNS, PlantSetup
from pathfollow.sim.trace_buffer import _OBS_COLUMNS


def test_measurement_is_the_head_of_the_observation_vector():
    assert K.OBS_FIELDS[:K.N_MEASUREMENT] == Measurement._fields
    assert len(set(K.OBS_FIELDS)) == K.N_OBS
    for name, index in (("t", K.O_T), ("beta", K.O_BETA), ("s", K.O_S), ("lateral_error", K.O_E), ("s_front", K.O_S_FRONT), ("ax", K.O_AX)):
        assert K.OBS_FIELDS[index] == name
    # every observed trace column reads the slot of its own name
    assert all(K.OBS_FIELDS[i] == name for name, i in _OBS_COLUMNS.items())
    assert set(TRACE_COLUMNS) - set(_OBS_COLUMNS) == {"beta_est", "steer_cmd", "step_time_us", "yaw_rate_ref"}


@pytest.mark.parametrize("name", model_names())
def test_observe_fills_every_slot_with_the_named_quantity(name):
    """Each slot is written by observe (none left at its NaN fill) and holds what its name says."""
    model = get_model(name)
    p = PlantSetup(model=name).pack()
    path = ReferencePath.from_curvature(np.array([0.0, 200.0]), np.array([0.0, 0.0]), 20.0)
    observe, _ = K.make_kernel(model)
    x = model.initial_state(-50.0, 0.7, 0.05, 20.0, p).astype(float)
    cfg = np.zeros(K.N_CFG)
    cfg[K.C_DS], cfg[K.C_LENGTH], cfg[K.C_WINDOW], cfg[K.C_LF], cfg[K.C_SPEED_TARGET] = path.ds, path.length, -1.0, 1.2, 20.0
    obs = np.full(K.N_OBS, np.nan)
    obs[K.O_T], obs[K.O_STEER], obs[K.O_INDEX], obs[K.O_INDEX_FRONT] = 0.0, 0.0, -1.0, -1.0
    observe(x, p, K.pack_path(path), cfg, obs)
    assert np.all(np.isfinite(obs)), [K.OBS_FIELDS[i] for i in np.flatnonzero(~np.isfinite(obs))]
    m = Measurement(*obs[:K.N_MEASUREMENT].tolist())
    # the straight path runs along +x from x = 0 (extended backwards): the car is 0.7 m left
    assert m.x == -50.0 and m.y == 0.7 and m.yaw == 0.05
    assert m.lateral_error == pytest.approx(0.7)
    assert m.heading_error == pytest.approx(0.05)
    assert m.s == pytest.approx(-50.0)
    assert m.s_front == pytest.approx(-50.0 + 1.2 * math.cos(0.05))
    assert m.lateral_error_front == pytest.approx(0.7 + 1.2 * math.sin(0.05))
    assert m.vx == pytest.approx(20.0) and m.speed_ref == pytest.approx(20.0)
    assert m.lateral_error_rate == pytest.approx(20.0 * math.sin(0.05))


def test_trace_csv_text_is_what_write_frame_csv_writes(tmp_path):
    """The pandas-free trace writer gives the bytes of io.write_frame_csv(to_frame())."""
    from pathfollow.io import write_frame_csv
    from pathfollow.sim.simulator import SimResult

    columns = {"t": np.array([0.0, 0.01, 0.02, 0.03]), "x": np.array([-0.0, 1e-300, 123456789.123456, np.nan]),
               "y": np.array([np.inf, -np.inf, 1.0 / 3.0, -2.5e-12])}
    result = SimResult("completed", columns, 0.03, 0.0, "c", {}, ())
    write_frame_csv(tmp_path / "trace.csv", result.to_frame())
    assert result.to_csv_text() == (tmp_path / "trace.csv").read_text()
    empty = SimResult("diverged", {k: v[:0] for k, v in columns.items()}, 0.0, 0.0, "c", {}, ())
    write_frame_csv(tmp_path / "empty.csv", empty.to_frame())
    assert empty.to_csv_text() == (tmp_path / "empty.csv").read_text()
