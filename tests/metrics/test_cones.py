"""Cone hits from the car footprint on crafted trajectories."""

import numpy as np

from pathfollow.metrics.cones import cones_hit, count_cone_hits, resample_poses
from pathfollow.params.vehicle import C_CLASS


def _straight(y=0.0, v=33.0, dt=0.01, x0=-20.0, x1=40.0):
    x = np.arange(x0, x1, v * dt)
    return x, np.full_like(x, y), np.zeros_like(x)


def _gate(width, x=10.0):
    return np.array([x, x]), np.array([0.5 * width, -0.5 * width])


def test_gate_wider_than_car_no_hits():
    x, y, yaw = _straight()
    assert count_cone_hits(x, y, yaw, *_gate(C_CLASS.width + 0.1), C_CLASS) == 0


def test_gate_narrower_than_car_both_hit_once():
    x, y, yaw = _straight()
    assert count_cone_hits(x, y, yaw, *_gate(C_CLASS.width - 0.1), C_CLASS) == 2


def test_fast_car_cannot_jump_a_cone():
    # 33 m/s with 0.5 s samples: 16.5 m between poses, still caught
    x = np.array([0.0, 16.5, 33.0])
    cx, cy = np.array([8.0]), np.array([0.0])
    assert count_cone_hits(x, np.zeros(3), np.zeros(3), cx, cy, C_CLASS) == 1
    px, _, _ = resample_poses(x, np.zeros(3), np.zeros(3))
    assert np.max(np.diff(px)) <= 0.1 + 1e-12


def test_clip_one_cone_counts_once():
    x, y, yaw = _straight(y=0.0)
    # one cone just inside the left flank, one just outside the right
    cx = np.array([5.0, 15.0])
    cy = np.array([0.5 * C_CLASS.width - 0.02, -0.5 * C_CLASS.width - 0.02])
    hit = cones_hit(x, y, yaw, cx, cy, length=C_CLASS.length, width=C_CLASS.width, front_from_cg=C_CLASS.cg_to_front_axle + C_CLASS.front_overhang)
    assert hit.tolist() == [True, False]
    assert count_cone_hits(x, y, yaw, cx, cy, C_CLASS) == 1


def test_far_cones_and_yaw():
    x, y, yaw = _straight()
    assert count_cone_hits(x, y, yaw, np.array([10.0, 10.0]), np.array([5.0, -5.0]), C_CLASS) == 0
    # a car parked at 90 deg yaw covers a cone 2 m ahead of it along +y
    front = C_CLASS.cg_to_front_axle + C_CLASS.front_overhang
    assert count_cone_hits(np.zeros(1), np.zeros(1), np.array([np.pi / 2]), np.array([0.0]), np.array([front - 0.05]), C_CLASS) == 1
    assert count_cone_hits(np.zeros(1), np.zeros(1), np.array([np.pi / 2]), np.array([0.0]), np.array([front + 0.05]), C_CLASS) == 0


def test_resampling_is_the_loop_it_replaced():
    """resample_poses builds its parameter vectorised: bit-identical to i + arange(k)/k per interval."""
    import numpy as np

    from pathfollow.metrics.cones import MAX_STEP, resample_poses

    rng = np.random.default_rng(7)
    x = np.cumsum(rng.uniform(0.0, 0.45, 400))
    y = rng.normal(size=400) * 0.2
    yaw = rng.normal(size=400)
    n_sub = np.maximum(1, np.ceil(np.hypot(np.diff(x), np.diff(y)) / MAX_STEP).astype(int))
    u = np.concatenate([i + np.arange(k) / k for i, k in enumerate(n_sub)] + [np.array([x.size - 1.0])])
    idx = np.arange(x.size, dtype=float)
    px, py, pyaw = resample_poses(x, y, yaw)
    assert px.size == n_sub.sum() + 1 > 2 * x.size
    assert np.array_equal(px, np.interp(u, idx, x)) and np.array_equal(py, np.interp(u, idx, y))
    assert np.array_equal(pyaw, np.interp(u, idx, np.unwrap(yaw)))


def _every_pose_hits(x, y, yaw, cx, cy, length, width, front):
    """Brute force: every cone against every pose of the whole resampled trace."""
    import numpy as np

    from pathfollow.metrics.cones import resample_poses

    px, py, pyaw = resample_poses(x, y, yaw)
    truth = np.zeros(cx.size, dtype=bool)
    for j in range(cx.size):
        lon = np.cos(pyaw) * (cx[j] - px) + np.sin(pyaw) * (cy[j] - py)
        lat = -np.sin(pyaw) * (cx[j] - px) + np.cos(pyaw) * (cy[j] - py)
        truth[j] = np.any((lon <= front) & (lon >= front - length) & (np.abs(lat) <= 0.5 * width))
    return truth


def test_cone_hits_equal_a_brute_force_check_of_every_pose():
    """The pruned search (poses sorted by x, within reach) finds exactly the cones a check of every pose finds."""
    import numpy as np

    from pathfollow.metrics.cones import cones_hit

    rng = np.random.default_rng(3)
    cx, cy = rng.uniform(0.0, 60.0, 40), rng.uniform(-3.0, 3.0, 40)
    x = np.linspace(-5.0, 65.0, 300)
    y = np.cumsum(rng.normal(0.0, 0.15, 300))
    yaw = np.arctan2(np.gradient(y), np.gradient(x))
    length, width, front = 4.5, 1.8, 1.9
    truth = _every_pose_hits(x, y, yaw, cx, cy, length, width, front)
    hit = cones_hit(x, y, yaw, cx, cy, length=length, width=width, front_from_cg=front)
    assert 3 <= truth.sum() < cx.size and np.array_equal(hit, truth)


def test_cone_hits_resampling_only_near_the_cones_miss_nothing():
    """Cones in two clusters, a trajectory that loops back over them (x not monotone): the hits
    equal a brute-force check of every pose of the whole resampled trace."""
    import numpy as np

    from pathfollow.metrics.cones import cones_hit

    rng = np.random.default_rng(11)
    for trial in range(20):
        cx = np.concatenate([rng.uniform(10.0, 14.0, 12), rng.uniform(40.0, 43.0, 12)])
        cy = rng.uniform(-2.5, 2.5, cx.size)
        s = np.linspace(0.0, 2.0 * np.pi, 400)
        x = 25.0 + 22.0 * np.cos(s + trial) + rng.normal(0.0, 0.05, s.size)
        y = 2.0 * np.sin(2.0 * s) + rng.normal(0.0, 0.05, s.size)
        yaw = np.arctan2(np.gradient(y), np.gradient(x))
        length, width, front = 4.5, 1.8, 1.9
        truth = _every_pose_hits(x, y, yaw, cx, cy, length, width, front)
        hit = cones_hit(x, y, yaw, cx, cy, length=length, width=width, front_from_cg=front)
        assert np.array_equal(hit, truth), trial
        assert truth.any()


def test_resampling_selected_intervals_gives_the_same_poses():
    import numpy as np

    from pathfollow.metrics.cones import resample_poses

    rng = np.random.default_rng(5)
    x, y = np.cumsum(rng.uniform(0.0, 0.5, 200)), np.cumsum(rng.normal(0.0, 0.2, 200))
    yaw = np.cumsum(rng.normal(0.0, 0.5, 200))  # wraps: unwrapped over the whole trace first
    whole = resample_poses(x, y, yaw)
    picked = np.array([3, 4, 50, 120, 198])
    part = resample_poses(x, y, yaw, intervals=picked)
    step = np.hypot(np.diff(x), np.diff(y))
    n_sub = np.maximum(1, np.ceil(step / 0.1).astype(int))
    first = np.concatenate([[0], np.cumsum(n_sub)])
    rows = np.concatenate([np.arange(first[i], first[i + 1]) for i in picked] + [[first[-1]]])
    for a, b in zip(whole, part):
        assert np.array_equal(a[rows], b)


def test_compiled_unwrap_is_numpys():
    """The resampling unwraps the yaw in compiled code: the same bits as np.unwrap, jumps of
    exactly pi and multiples of pi included."""
    from pathfollow.metrics.cones import _unwrap

    rng = np.random.default_rng(2)
    for scale in (0.5, 2.0, 4.0, 10.0, 100.0):
        for k in range(60):
            p = np.cumsum(rng.normal(0.0, scale, rng.integers(1, 300)))
            if k % 5 == 0:
                p[rng.integers(0, p.size)] = np.pi * rng.choice([1, -1, 3])
            if k % 7 == 0:
                p = np.round(p / np.pi) * np.pi
            assert np.array_equal(_unwrap(p), np.unwrap(p)), (scale, k)


def test_cones_near_the_x_window_edge_are_found_as_a_full_search_finds_them():
    """The compiled search looks at cones by x within reach (plus a margin): cones 1e-7 m inside and
    outside the footprint's corners and edges, at coordinates far from the origin, give the same hits as the
    brute force over every pose."""
    length, width, front = 4.5, 1.8, 1.9
    for x0 in (0.0, 1.0e4, -3.0e5):
        x = x0 + np.linspace(0.0, 30.0, 91)
        y = np.zeros_like(x)
        yaw = np.zeros_like(x)
        eps = 1e-7  # inside or outside the edge by far more than a rounding at 3e5 m (6e-11 m)
        ends = np.array([x[-1] + front - eps, x[-1] + front + eps, x[0] - (length - front) + eps, x[0] - (length - front) - eps, x0 + 10.0, x0 + 10.0])
        cy = np.array([0.0, 0.0, 0.5 * width - eps, 0.5 * width - eps, 0.5 * width - eps, 0.5 * width + eps])
        truth = _every_pose_hits(x, y, yaw, ends, cy, length, width, front)
        hit = cones_hit(x, y, yaw, ends, cy, length=length, width=width, front_from_cg=front)
        assert np.array_equal(hit, truth) and truth.tolist() == [True, False, True, False, True, False], x0
