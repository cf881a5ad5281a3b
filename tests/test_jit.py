"""Per-model compiled code is cacheable on disk, and only where its name identifies its code."""

from pathlib import Path

import numpy as np
from numba import njit

from pathfollow.models.registry import get_model, model_names
from pathfollow import jit as jitcache
from pathfollow.sim.integrators import make_rk4
from pathfollow.sim.kernel import make_kernel


@njit
def _decay(t, x, u, p):
    return -p[0] * x


def _closure_rhs(rate):
    @njit
    def rhs(t, x, u, p):
        return -rate * x

    return rhs


def test_every_registered_kernel_is_cached_on_disk_under_its_own_name():
    names = set()
    for name in model_names():
        observe, step = make_kernel(get_model(name))
        assert observe._pathfollow_cached and step._pathfollow_cached
        names.add(step.py_func.__qualname__)
        assert jitcache._source_tag([]) in step.py_func.__qualname__
    assert len(names) == len(model_names())


def test_a_closure_is_compiled_per_process_and_still_right():
    two, three = make_rk4(_closure_rhs(2.0)), make_rk4(_closure_rhs(3.0))
    assert not two._pathfollow_cached and not three._pathfollow_cached
    x = np.array([1.0])
    assert two(0.0, x, x, x, 0.1)[0] != three(0.0, x, x, x, 0.1)[0]
    module_level = make_rk4(_decay)
    assert module_level._pathfollow_cached
    assert module_level(0.0, x, x, np.array([2.0]), 0.1)[0] == two(0.0, x, x, x, 0.1)[0]


def test_the_source_tag_covers_the_layers_the_kernel_is_built_from():
    # relative to the package folder itself: the checkout may sit in a folder named pathfollow too
    files = {Path(f).relative_to(jitcache._PACKAGE).as_posix() for f in jitcache._package_files()}
    assert {"models/tyres.py", "models/dual_track.py", "paths/reference_path.py", "controllers/base.py", "sim/kernel.py", "params/tyres.py"} <= files
    assert not any(f.startswith(("metrics/", "experiments/", "reports/")) for f in files)
