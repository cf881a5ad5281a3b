"""The path's curvature in ``sta-rate``'s sigma, taken at the implicit prediction's horizon (option
``horizon_curvature``; docs/paper-notes.md 5.11).

Why. The law's implicit step (:func:`pathfollow.controllers.sta_rate.law.implicit_twist`) drives sigma to
zero one horizon H ahead, H = KM*T (stretched with a delay and below V0, as the law's): it solves
x = sigma + H*v for the sigma of time t + H. The path enters sigma through e_ddot = a_y - rho*V^2, and
phi leaves the path's term -d(rho V^2)/dt out (paper-notes 5.9: the feed-forward carries it), so the
prediction x takes the path's curvature over the horizon as constant: a step of the curvature at the
car's position is met only once the car is on it, with sigma jumping by V^2*(rho+ - rho-), up to
8 m/s^2 on ISO 3888-1's arcs, and the law runs into the rate limit H late.

What. The sigma of time t + H, by implicit Euler over [t, t + H], has the path's term exactly, as a
finite difference of the curvature along the arc the car covers (no derivative, so a curvature step
gives a step, not an impulse):

    x = sigma(t) + H*v - V^2*(rho(s + V*H) - rho(s))  =  [a_y - rho(s + V*H)*V^2 + ...] + H*v,

i.e. sigma with the curvature read at the horizon point s_H = s + V*H. It is read from the law's
feed-forward table L*rho (the path's curvature at its samples, linear between them; wraps on closed
paths, clamps at the ends of open ones), rho(s_H) = table(s_H)/L. On a constant curvature nothing
changes (rho(s_H) = rho(s)), so no steady state moves; at 80-120 km/h V*H is 0.7-1.0 m, at the 10 km/h
low-speed horizon 0.3 m.

Plain arithmetic, compiled with the law.
"""

from __future__ import annotations

from pathfollow.controllers.sta_rate.preview import table_at


def curvature_at_horizon(tay, n_table: int, ds: float, length: float, closed: bool, s: float, v: float, horizon: float,
                         wheelbase: float) -> float:
    """rho(s + v*horizon) from the steer table L*rho, ``tay[n_table : 2*n_table]`` (the law's packed tables:
    V^2*rho's slope, then L*rho, then V^2*rho), divided by the wheelbase L."""
    return table_at(tay, n_table, tay, 0, n_table, ds, length, closed, s + v * horizon, 0.0) / wheelbase
