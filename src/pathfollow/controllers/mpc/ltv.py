"""Linear time-varying MPC: the nonlinear MPC's objective and constraints,
linearised about the previous plan, solved as one condensed QP by OSQP per step.

Same OCP as :mod:`pathfollow.controllers.mpc.ocp` (same model, objective,
eq. 14 limits). Each step the single-shooting residuals r(u) of the OCP (the
states eliminated by the RK4 recursion from the measured x_0) are linearised
once about the previous plan's inputs shifted by one control period (first
step: steer hold, u = 0); that is the LTV prediction x_{k+1} = A_k x_k + B_k u_k
+ c_k about the shifted plan, condensed. The QP in the inputs u (N variables,
rad/s), :func:`pathfollow.controllers.mpc.ocp.gauss_newton_qp`::

    min 0.5 u' P u + q' u,   P = 2 J'J + reg I,  q = 2 J'(r - J u_lin)
    s.t.  -max_steer_angle <= delta_lin + A_delta (u - u_lin) <= max_steer_angle   (k = 1..N)
          -max_steer_rate  <= u <= max_steer_rate

(Gauss-Newton Hessian, exact here in the inputs' linearisation; delta is
linear in u). This is a real-time-iteration scheme: one QP per step, no SQP
loop, so ``ltv-mpc`` differs from ``mpc`` (the same QP iterated to
convergence) only by the linearisation error about the shifted plan.

Why condensed: the multiple-shooting KKT system mixes metres, radians and
1e4-size model coefficients and converges slowly under ADMM; the condensed QP
is small and dense, Ruiz scaling equilibrates it, and warm-started primal and
dual variables make OSQP converge in a few iterations. The ADMM iterate is then
polished to the exact solution of its active set (:meth:`LTVMPC._polish`,
dense KKT solve with a few primal-dual active-set corrections): OSQP's own
polish is not used because it skips the case with no active constraint
(leaving the eps-accurate iterate, which matters since the condensed Hessian
spans several decades) and prints to stdout even with ``verbose=False``.
Iteration counts and the measured agreement with ``mpc`` and ``mpc-ipopt``
are in docs/mpc.md.

Data: one compiled CasADi function (cached like ``mpc``'s) returns the
nonzeros of P (upper triangle), q, A_delta and the bound offsets; a second one
rolls the new inputs out (the plan's nodes). The OSQP problem is set up once in
``reset`` with fixed sparsity patterns and updated in place
(``update(Px=, Ax=, q=, l=, u=)``), warm-started with the shifted plan's inputs
and the previous duals. ``max_iterations`` caps ADMM; a step that is not
solved (or solved inaccurately and not polished) counts as a solver failure
and takes the shared fallback (shifted plan, then safe law).
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import time

import numpy as np

from pathfollow.controllers.mpc.base import MPCBase
from pathfollow.controllers.mpc.codegen import BufferedFunction, compiled_function
from pathfollow.controllers.mpc.ocp import gauss_newton_qp, ocp_structure_key, rollout_function
from pathfollow.controllers.mpc.params import MPCParams
from pathfollow.params.base import boolean, integer_in, param, positive


@dataclasses.dataclass(frozen=True)
class LTVMPCParams(MPCParams):
    kind = "ltv-mpc"

    tolerance: float = param(1e-4, "-", "OSQP eps_abs and eps_rel (the polished solution is exact on its active set)", positive)
    max_iterations: int = param(400, "-", "OSQP ADMM iteration limit (beyond it: fallback)", integer_in(0, 100000, "solved every sample"))
    polish: bool = param(True, "-", "polish the ADMM iterate to the exact solution of its active set (dense KKT solve)", boolean)
    rho: float = param(0.1, "-", "OSQP initial ADMM step rho (adaptive)", positive)
    hessian_regularisation: float = param(1e-8, "-", "added to the Gauss-Newton Hessian's diagonal", positive)
    compile: bool = param(True, "-", "compile the QP-data functions (cached on disk)", boolean)


def build_ltv_qp(n: int, reg: float):
    """(u_lin, x0, p, lim) -> (triu(P), q, A_delta, lower, upper, const): the condensed QP of
    :func:`mpc_ocp.gauss_newton_qp` about u_lin, in u (predicted cost = QP objective + const)."""
    import casadi as ca

    g = gauss_newton_qp(n, reg)
    u, lim, hess, deltas, a_delta = g["u"], g["lim"], g["hess"], g["deltas"], g["a_delta"]
    q = g["grad"] - ca.mtimes(hess, u)
    off = deltas - ca.mtimes(a_delta, u)
    ones = ca.SX.ones(n)
    lower = ca.vertcat(-lim[0] * ones - off, -lim[1] * ones)
    upper = ca.vertcat(lim[0] * ones - off, lim[1] * ones)
    # constant of the linearised cost: r'r at u_lin minus the QP objective there
    const = g["cost"] - (0.5 * ca.mtimes(u.T, ca.mtimes(hess, u)) + ca.mtimes(q.T, u))
    return ca.Function("ltv_qp", [u, g["x0"], g["p"], lim], [ca.triu(hess), q, a_delta, lower, upper, const],
                       ["u", "x0", "p", "lim"], ["P", "q", "A", "lower", "upper", "const"])


def build_ltv_roll(n: int):
    """(u, x0, p) -> the (N+1) x NX nodes of the RK4 roll-out, node-major."""
    return rollout_function(n, "ltv_roll")


def _csc(sp, data):
    from scipy import sparse

    return sparse.csc_matrix((np.asarray(data, dtype=float), np.array(sp.row()), np.array(sp.colind())), shape=(sp.size1(), sp.size2()))


class LTVMPC(MPCBase):
    name = "ltv-mpc"
    params_type = LTVMPCParams
    description = "linear time-varying MPC about the shifted previous plan, condensed QP by OSQP, warm-started (one QP per step)"

    def _build(self) -> None:
        import osqp
        from scipy import sparse

        p = self.params
        n = self._n
        t0 = time.perf_counter()
        src = hashlib.sha256((inspect.getsource(build_ltv_qp) + inspect.getsource(build_ltv_roll)).encode()).hexdigest()[:16]
        key = ocp_structure_key(n, {"solver": "ltv-condensed-osqp-data", "reg": p.hessian_regularisation, "builder": src})
        qp_fn, info = compiled_function(f"pf_mpc_ltvqp_n{n}", key, lambda: build_ltv_qp(n, p.hessian_regularisation), compile=p.compile)
        roll_fn, info2 = compiled_function(f"pf_mpc_ltvroll_n{n}", ocp_structure_key(n, {"solver": "ltv-roll", "builder": src}), lambda: build_ltv_roll(n), compile=p.compile)
        self._qp_fn = BufferedFunction(qp_fn)
        self._roll_fn = BufferedFunction(roll_fn)
        info = dict(info)
        info["compile_s"] = info.get("compile_s", 0.0) + info2.get("compile_s", 0.0)
        info["load_s"] = info.get("load_s", 0.0) + info2.get("load_s", 0.0)
        if info2.get("source") == "compiled":
            info["source"] = "compiled"
        info["build_s"] = time.perf_counter() - t0
        self.build_info = info
        self._lim = np.array([self._max_angle, self._max_rate])
        sp_p = self._qp_fn.sparsity_out(0)
        sp_a = self._qp_fn.sparsity_out(2)
        # fixed patterns; explicit tiny values keep every structural entry in OSQP's pattern
        p_cols = np.repeat(np.arange(n), np.diff(np.array(sp_p.colind())))
        p_rows = np.array(sp_p.row())
        P = _csc(sp_p, np.where(p_rows == p_cols, 1.0, 1e-30))
        self._p_rc = (p_rows, p_cols)
        # A = [A_delta; I], column by column
        colind = np.array(sp_a.colind())
        rows = np.array(sp_a.row())
        a_rows: list[int] = []
        a_pos: list[int] = []
        i_pos: list[int] = []
        indptr = [0]
        for c in range(n):
            r = rows[colind[c]:colind[c + 1]]
            a_pos.extend(range(len(a_rows), len(a_rows) + len(r)))
            a_rows.extend(r.tolist())
            i_pos.append(len(a_rows))
            a_rows.append(n + c)
            indptr.append(len(a_rows))
        self._a_pos = np.array(a_pos, dtype=int)
        self._a_data = np.zeros(len(a_rows))
        self._a_data[np.array(i_pos, dtype=int)] = 1.0
        self._a_data[self._a_pos] = 1e-30
        A = sparse.csc_matrix((self._a_data.copy(), np.array(a_rows), np.array(indptr)), shape=(2 * n, n))
        self._a_rc = (np.array(a_rows), np.repeat(np.arange(n), np.diff(indptr)))
        self._a_last = None
        self._dense_a = np.zeros((2 * n, n))
        self._dense_p = np.zeros((n, n))
        self._solver = osqp.OSQP()
        self._solver.setup(P, np.zeros(n), A, -np.ones(2 * n), np.ones(2 * n), verbose=False, eps_abs=p.tolerance, eps_rel=p.tolerance,
                           polishing=False, warm_starting=True, max_iter=max(p.max_iterations, 1),
                           time_limit=p.max_solve_time, check_termination=5, rho=p.rho, adaptive_rho=True)
        self._y = None

    def _solve(self, x0, pvec, guess, lbw, ubw):
        n = self._n
        u_lin = np.clip(guess[self._iu], -self._max_rate, self._max_rate)
        pnz, q, anz, lo, up, const = self._qp_fn(u_lin, x0, pvec, self._lim)
        s = self._solver
        if self._a_last is None or not np.array_equal(anz, self._a_last):
            # A_delta only depends on the interval lengths: usually unchanged
            self._a_last = anz.copy()
            self._a_data[self._a_pos] = anz
            self._dense_a[self._a_rc] = self._a_data
            s.update(Px=pnz, Ax=self._a_data, q=q, l=lo, u=up)
        else:
            s.update(Px=pnz, q=q, l=lo, u=up)
        s.warm_start(x=u_lin, y=self._y if self._y is not None else np.zeros(2 * n))
        res = s.solve(raise_error=False)
        st = int(res.info.status_val)
        iters = int(res.info.iter)
        if st not in (1, 2) or res.x is None or not np.all(np.isfinite(res.x)):
            self._y = None
            return guess, iters, False, float("nan")
        u = np.asarray(res.x, dtype=float).copy()
        y = np.asarray(res.y, dtype=float).copy()
        if self.params.polish:
            polished = self._polish(pnz, q, lo, up, u, y)
            if polished is not None:
                u, y = polished
            elif st != 1:
                self._y = None
                return guess, iters, False, float("nan")
        self._y = y
        xs = self._roll_fn(u, x0, pvec)[0]
        w = np.empty(self._nw)
        w[self._ix.ravel()] = xs
        w[self._iu] = u
        cost = float(0.5 * u @ self._dense_p @ u + q @ u + const[0])
        return w, iters, True, cost

    def _polish(self, pnz, q, lo, up, u, y):
        """Exact solution on the active set that ADMM found (OSQP's polish, done here on the dense
        25-variable KKT system, also when no constraint is active), corrected by a few primal-dual
        active-set passes (add violated rows, drop wrong-signed multipliers); None if that fails."""
        n = self._n
        P = self._dense_p
        P[self._p_rc] = pnz
        P[self._p_rc[1], self._p_rc[0]] = pnz  # symmetric
        A = self._dense_a
        z = A @ u
        act_up = up - z < y  # OSQP's polish criterion
        act_lo = (z - lo < -y) & ~act_up
        feas = 1e-9 + 1e-7 * np.maximum(np.abs(lo), np.abs(up))
        for _ in range(6):
            act = np.flatnonzero(act_up | act_lo)
            na = len(act)
            if na == 0:
                try:
                    x = np.linalg.solve(P, -q)
                except np.linalg.LinAlgError:
                    return None
                zx = A @ x
                viol_up = zx > up + feas
                viol_lo = zx < lo - feas
                if not (viol_up.any() or viol_lo.any()):
                    return x, np.zeros(2 * n)
                act_up, act_lo = viol_up, viol_lo
                continue
            if na:
                Aa = A[act]
                K = np.zeros((n + na, n + na))
                K[:n, :n] = P
                K[:n, n:] = Aa.T
                K[n:, :n] = Aa
                rhs = np.concatenate((-q, np.where(act_up[act], up[act], lo[act])))
            else:
                K = P
                rhs = -q
            try:
                sol = np.linalg.solve(K, rhs)
            except np.linalg.LinAlgError:
                return None
            x = sol[:n]
            yn = np.zeros(2 * n)
            yn[act] = sol[n:]
            zx = A @ x
            viol_up = (zx > up + feas) & ~act_up
            viol_lo = (zx < lo - feas) & ~act_lo
            wrong = (act_up & (yn < -1e-10)) | (act_lo & (yn > 1e-10))
            if not (viol_up.any() or viol_lo.any() or wrong.any()):
                return x, yn
            act_up = (act_up & ~wrong) | viol_up
            act_lo = (act_lo & ~wrong) | viol_lo
        return None
