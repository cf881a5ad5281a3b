"""``sta-rate``'s path tables, built at reset (law.py): eq. 8 split as delta_ref = L*rho + K*(V^2 rho), the
slopes d(L rho)/ds and d(V^2 rho)/ds at every path sample (the path's speed profile), two tables so K can
change online, then the steer tables L*rho and V^2*rho of the preview plan (preview.py), then the feasible
reference's rho_f - rho, e_r and e_r' (reference_plan.py; zero when it is off), in one array.

With the feasible reference on, rho is the reference's rho_f throughout."""

from __future__ import annotations

import numpy as np

AT_REFERENCE = 3  # the first of the reference's tables (times n) in the second array: slope of V^2 rho, L rho, V^2 rho, then these


def slope_table(ref, ds: float, closed: bool) -> np.ndarray:
    """d(ref)/ds at every path sample (central differences, wrapped on closed paths)."""
    ref = np.asarray(ref, dtype=float)
    if closed:
        return np.ascontiguousarray((np.roll(ref, -1) - np.roll(ref, 1)) / (2.0 * ds))
    return np.ascontiguousarray(np.gradient(ref, ds))


def path_tables(path, wheelbase: float, speed: np.ndarray, reference=None) -> tuple[np.ndarray, np.ndarray]:
    """(d(L rho)/ds, the second array of the module docstring); ``speed``: the path's speed profile floored at the
    law's minimum speed; ``reference``: (rho_f - rho, e_r, e_r') or None."""
    n = len(path.curvature)
    reference = (np.zeros(n),) * 3 if reference is None else reference
    kappa = np.asarray(path.curvature, dtype=float) + reference[0]
    ds, closed = float(path.ds), bool(path.closed)
    slope = slope_table(wheelbase * kappa, ds, closed)
    second = np.concatenate((slope_table(speed**2 * kappa, ds, closed), wheelbase * kappa, speed**2 * kappa, *reference))
    return slope, np.ascontiguousarray(second)
