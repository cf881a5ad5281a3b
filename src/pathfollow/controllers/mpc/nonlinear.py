"""Nonlinear MPC (benchmark III, after ref. [37]) on two solvers.

Both variants solve the same multiple-shooting OCP of
:mod:`pathfollow.controllers.mpc.ocp` (Frenet single-track model of eq. 1,
steer-rate input, eq. 14 limits, objective over previewed path points with a
lateral-acceleration penalty), warm-started from the previous plan shifted by
one control period, to the same tolerance, so they give the same closed loop:

- ``mpc-ipopt`` (:class:`NonlinearMPCIpopt`): CasADi ``nlpsol`` with IPOPT,
  exact Hessian, interpreted; the reference.
- ``mpc`` (:class:`NonlinearMPCFast`): Gauss-Newton SQP. The objective is a
  sum of squares of residuals that are linear in the decision variables, so
  its Hessian is the Gauss-Newton Hessian; the dynamics' curvature is dropped.
  Each SQP iteration (QP data + dense dual active-set QP by DAQP, statically linked,
  full step) is one CasADi function generated to C, compiled with
  ``gcc -O2`` once and cached on disk (:func:`mpc_codegen.compiled_function`,
  ``~/.cache/pathfollow`` or ``$PATHFOLLOW_CACHE_DIR``) keyed by the OCP's
  structure and the CasADi version; every run-dependent number is a
  parameter. Iterations stop when the step's infinity norm is below
  ``tolerance``. Without a compiler the interpreted function is used (warning).
  The function is evaluated through ``Function.buffer()`` on preallocated
  numpy arrays (:class:`mpc_codegen.BufferedFunction`): the plain Python call's
  argument conversion costs more than the compiled iteration.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import os
import time

import numpy as np

from pathfollow.controllers.mpc.base import MPCBase
from pathfollow.controllers.mpc.codegen import BufferedFunction, casadi_paths, compiled_function
from pathfollow.controllers.mpc.ocp import NX, build_ocp, gauss_newton_qp, ocp_structure_key, rollout_function
from pathfollow.controllers.mpc.params import MPCParams
from pathfollow.params.base import boolean, integer_in, param, positive


@dataclasses.dataclass(frozen=True)
class NonlinearMPCIpoptParams(MPCParams):
    kind = "mpc-ipopt"

    max_iterations: int = param(100, "-", "IPOPT iteration limit", integer_in(0, 10000, "solved every sample"))
    tolerance: float = param(1e-9, "-", "IPOPT tol", positive)


@dataclasses.dataclass(frozen=True)
class NonlinearMPCFastParams(MPCParams):
    kind = "mpc"

    compile: bool = param(True, "-", "generate C and compile the SQP iteration (cached on disk); False: interpreted", boolean)
    hessian_regularisation: float = param(1e-8, "-", "added to the Gauss-Newton Hessian's diagonal (does not move the solution)", positive)


class NonlinearMPCIpopt(MPCBase):
    name = "mpc-ipopt"
    params_type = NonlinearMPCIpoptParams
    description = "nonlinear MPC (ref. 37 style), multiple shooting, IPOPT exact Hessian"

    def _build(self) -> None:
        import casadi as ca

        p = self.params
        ocp = build_ocp(self._n)
        self._ng = ocp["g"].shape[0]
        opts = {
            "print_time": False,
            "error_on_fail": False,
            "ipopt": {
                "print_level": 0,
                "sb": "yes",
                "tol": p.tolerance,
                "acceptable_iter": 0,
                "max_iter": p.max_iterations,
                "max_wall_time": p.max_solve_time,
                "mu_strategy": "adaptive",
            },
        }
        self._solver = ca.nlpsol("mpc_ipopt", "ipopt", {"x": ocp["w"], "p": ocp["p"], "f": ocp["f"], "g": ocp["g"]}, opts)  # type: ignore[arg-type]
        self._zeros_g = np.zeros(self._ng)
        self.build_info = {"source": "interpreted"}

    def _solve(self, x0, pvec, guess, lbw, ubw):
        sol = self._solver(x0=guess, p=pvec, lbx=lbw, ubx=ubw, lbg=self._zeros_g, ubg=self._zeros_g)
        st = self._solver.stats()
        ok = bool(st.get("success", False))
        return np.asarray(sol["x"]).ravel(), int(st.get("iter_count", 0)), ok, float(sol["f"])


def build_sqp_step(n: int, reg: float):
    """One Gauss-Newton SQP iteration on the condensed QP of :func:`mpc_ocp.gauss_newton_qp`.

    (u, x0, p, lim, lam_x, lam_a) -> (u + du, |du|_inf, cost(u), lam_x, lam_a, X(u + du))
    with lim = (max_steer_angle, max_steer_rate) and X the (N+1) x NX nodes.
    """
    import casadi as ca

    q = gauss_newton_qp(n, reg)
    hess, a_delta, deltas = q["hess"], q["a_delta"], q["deltas"]
    data = ca.Function("qpdata", [q["u"], q["x0"], q["p"], q["lim"]], [hess, q["grad"], a_delta, deltas, q["cost"]])
    roll = rollout_function(n)
    qp = ca.conic("qp", "daqp", {"h": hess.sparsity(), "a": a_delta.sparsity()}, {"error_on_fail": False})
    U = ca.MX.sym("u", n)
    X0 = ca.MX.sym("x0", NX)
    P = ca.MX.sym("p", q["p"].shape[0])
    LIM = ca.MX.sym("lim", 2)
    LX = ca.MX.sym("lam_x", n)
    LA = ca.MX.sym("lam_a", n)
    H, G, A, D, F = data(U, X0, P, LIM)
    sol = qp(h=H, g=G, a=A, lba=-LIM[0] - D, uba=LIM[0] - D, lbx=-LIM[1] - U, ubx=LIM[1] - U)
    du = sol["x"]
    un = U + du
    return ca.Function(
        "sqp_step", [U, X0, P, LIM, LX, LA],
        [un, ca.norm_inf(du), F, sol["lam_x"], sol["lam_a"], roll(un, X0, P)],
        ["u", "x0", "p", "lim", "lam_x0", "lam_a0"], ["u_next", "step", "cost", "lam_x", "lam_a", "x"],
    )


def _daqp_link() -> tuple[str, ...]:
    _inc, lib = casadi_paths()
    static = os.path.join(lib, "libdaqpstat.a")
    if os.path.exists(static):
        return (static,)
    return (f"-L{lib}", "-ldaqp", f"-Wl,-rpath,{lib}")


class NonlinearMPCFast(MPCBase):
    name = "mpc"
    params_type = NonlinearMPCFastParams
    description = "nonlinear MPC (ref. 37 style), condensed Gauss-Newton SQP with DAQP, compiled to C and cached"

    def _build(self) -> None:
        p = self.params
        src = hashlib.sha256(inspect.getsource(build_sqp_step).encode()).hexdigest()[:16]
        structure = ocp_structure_key(self._n, {"solver": "gn-sqp-condensed-daqp-fullstep", "reg": p.hessian_regularisation, "builder": src})
        t0 = time.perf_counter()
        fn, info = compiled_function(f"pf_mpc_sqp_n{self._n}", structure, lambda: build_sqp_step(self._n, p.hessian_regularisation), compile=p.compile, link=_daqp_link())
        self._step_fn = BufferedFunction(fn)
        info["build_s"] = time.perf_counter() - t0
        self.build_info = info
        self._lim = np.array([self._max_angle, self._max_rate])
        self._lam = None

    def _solve(self, x0, pvec, guess, lbw, ubw):
        p = self.params
        n = self._n
        fn = self._step_fn
        u = guess[self._iu]
        lim = self._lim
        lam_x, lam_a = self._lam if self._lam is not None else (np.zeros(n), np.zeros(n))
        t0 = time.perf_counter()
        ok = False
        cost = float("nan")
        it = 0
        xs = None
        for it in range(1, p.max_iterations + 1):
            out = fn(u, x0, pvec, lim, lam_x, lam_a)  # reused result arrays: copy what is kept
            u = out[0].copy()
            step = float(out[1][0])
            lam_x = out[3].copy()
            lam_a = out[4].copy()
            xs = out[5]
            if not np.isfinite(step):
                return guess, it, False, cost
            if step < p.tolerance:
                ok = True
                cost = float(out[2][0])
                break
            if time.perf_counter() - t0 > p.max_solve_time:
                break
        if not ok:
            self._lam = None
            return guess, it, False, cost
        # next step's QP active-set guess: multipliers shifted by one interval
        self._lam = (np.append(lam_x[1:], lam_x[-1]), np.append(lam_a[1:], lam_a[-1]))
        w = np.empty(self._nw)
        w[self._ix.ravel()] = np.asarray(xs).ravel()  # node-major, as self._ix
        w[self._iu] = u
        return w, it, ok, cost
