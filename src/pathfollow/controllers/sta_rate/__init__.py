"""``sta-rate``: super-twisting on the steer rate with eq. 14 inside the design (docs/sta-rate.md,
docs/paper-notes.md 5.9-5.11).

Public: :class:`~pathfollow.controllers.sta_rate.law.SuperTwistingRateController` (``sta-rate``) and its
parameters :class:`~pathfollow.controllers.sta_rate.params.StaRateParams`. The law is in ``law``; each of
its parts in a module of its own: the latency roll-forward and the delay estimate (``latency``, ``delay``),
the steer-gain ratio (``gain_ratio``), the steering-lag compensation (``lag``), the online understeer
estimate (``understeer``), the measurement filter (``filter``), the rate-feasible preview (``preview``) and the curvature at the
implicit step's horizon (``horizon_path``).
"""
