"""Linear time-varying MPC: the nonlinear MPC's objective and constraints,
linearised about the previous plan, solved as one sparse QP by OSQP per step.

Decision variables and ordering are those of the multiple-shooting OCP of
:mod:`pathfollow.controllers.mpc_common`. Each step the shooting gaps are
linearised at the previous plan shifted by one control period (first step: a
steer-hold roll-out), giving x_{k+1} = A_k x_k + B_k u_k + c_k; the objective is
quadratic already (its Hessian changes with the previewed speeds). One compiled
CasADi function (cached like ``mpc``'s) returns the nonzeros of P (upper
triangle), q, the dynamics' Jacobian and right-hand side; the OSQP problem is
set up once in ``reset`` with fixed sparsity patterns and updated in place
(``update(Px=, Ax=, q=, l=, u=)``), warm-started from the shifted plan. This is
a real-time-iteration scheme: one QP per step, no SQP loop.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pathfollow.controllers.mpc_common import BIG, MPCBase, MPCParams, boolean, build_ocp, compiled_function, ocp_structure_key
from pathfollow.params.base import param, positive


@dataclasses.dataclass(frozen=True)
class LTVMPCParams(MPCParams):
    kind = "ltv-mpc"

    tolerance: float = param(1e-6, "-", "OSQP eps_abs and eps_rel", positive)
    max_iterations: int = param(4000, "-", "OSQP iteration limit", MPCParams.__dataclass_fields__["max_iterations"].metadata["check"])
    polish: bool = param(True, "-", "OSQP solution polishing (exact active-set solution)", boolean)
    compile: bool = param(True, "-", "compile the QP-data function (cached on disk)", boolean)


def build_ltv_data(n: int):
    import casadi as ca

    ocp = build_ocp(n)
    w, p, f, g = ocp["w"], ocp["p"], ocp["f"], ocp["g"]
    hess, grad = ca.hessian(f, w)
    hess = hess + 1e-9 * ca.SX.eye(w.shape[0])
    q = grad - ca.mtimes(hess, w)  # f quadratic: gradient at w = 0
    jac = ca.jacobian(g, w)
    rhs = ca.mtimes(jac, w) - g  # linearised gaps: jac * w_new = rhs
    return ca.Function("ltv_data", [w, p], [ca.triu(hess), q, jac, rhs], ["w", "p"], ["P", "q", "J", "rhs"])


def _csc(sp, data):
    from scipy import sparse

    nrow, ncol = sp.size1(), sp.size2()
    return sparse.csc_matrix((data, np.array(sp.row()), np.array(sp.colind())), shape=(nrow, ncol))


def _inf(b: np.ndarray) -> np.ndarray:
    """OSQP's infinity is 1e30: unbounded entries must be +-inf, not +-1e20."""
    out = b.copy()
    out[np.abs(out) >= BIG] = np.inf * np.sign(out[np.abs(out) >= BIG])
    return out


class LTVMPC(MPCBase):
    name = "ltv-mpc"
    params_type = LTVMPCParams
    description = "linear time-varying MPC about the previous plan, sparse QP by OSQP, warm-started"

    def _build(self) -> None:
        import osqp
        from scipy import sparse

        p = self.params
        n = self._n
        structure = ocp_structure_key(n, {"solver": "ltv-osqp-data"})
        fn, info = compiled_function(f"pf_mpc_ltv_n{n}", structure, lambda: build_ltv_data(n), compile=p.compile)
        self._data_fn = fn
        self.build_info = info
        nw = self._nw
        # structure from a probe evaluation (sparsity is fixed by the function)
        sp_p = fn.sparsity_out(0)
        sp_j = fn.sparsity_out(2)
        self._ng = sp_j.size1()
        pv = self.parameter_vector(np.full(n, 10.0), np.zeros(n), self.interval_lengths())
        out = fn(np.zeros(nw), pv)
        pnz = np.asarray(out[0].nonzeros()) if hasattr(out[0], "nonzeros") else np.asarray(out[0])
        jnz = np.asarray(out[2].nonzeros())
        pnz = np.where(pnz == 0.0, 1e-30, pnz)  # keep every structural entry in OSQP's pattern
        jnz = np.where(jnz == 0.0, 1e-30, jnz)
        P = _csc(sp_p, pnz)
        J = _csc(sp_j, jnz)
        # one bound row per variable (+-1e20 where unbounded: OSQP then converges reliably here)
        self._bnd = np.nonzero(np.ones(nw, dtype=bool))[0]
        nb = len(self._bnd)
        sel = sparse.csc_matrix((np.ones(nb), (np.arange(nb), self._bnd)), shape=(nb, nw))
        A = sparse.vstack([J, sel], format="csc")
        # where J's nonzeros land in A's data (A = [J; I], column-major)
        jm = _csc(sp_j, np.arange(1, len(jnz) + 1, dtype=float))
        marker = (sparse.vstack([jm, sparse.csc_matrix((nb, nw))], format="csc") + sparse.csc_matrix((np.full(nb, -1.0), (np.arange(self._ng, self._ng + nb), self._bnd)), shape=A.shape)).tocsc()
        marker.sort_indices()
        A.sort_indices()
        assert marker.nnz == A.nnz and np.array_equal(marker.indices, A.indices)
        self._a_data = np.ones(A.nnz)
        self._a_j_pos = np.nonzero(marker.data > 0)[0]
        self._a_j_src = (marker.data[self._a_j_pos] - 1).astype(int)
        self._a_data[self._a_j_pos] = jnz[self._a_j_src]
        l = np.concatenate((np.zeros(self._ng), self._lbw0[self._bnd]))
        u = np.concatenate((np.zeros(self._ng), self._ubw0[self._bnd]))
        self._solver = osqp.OSQP()
        self._solver.setup(P, np.zeros(nw), A, l, u, verbose=False, eps_abs=p.tolerance, eps_rel=p.tolerance, polishing=p.polish,
                           warm_starting=True, max_iter=p.max_iterations, time_limit=p.max_solve_time, check_termination=10)
        self._y = None

    def _solve(self, x0, pvec, guess, lbw, ubw):
        out = self._data_fn(guess, pvec)
        pnz = out[0].nonzeros()
        q = np.asarray(out[1]).ravel()
        jnz = np.asarray(out[2].nonzeros())
        rhs = np.asarray(out[3]).ravel()
        self._a_data[self._a_j_pos] = jnz[self._a_j_src]
        l = np.concatenate((rhs, lbw[self._bnd]))
        u = np.concatenate((rhs, ubw[self._bnd]))
        s = self._solver
        s.update(Px=np.asarray(pnz), Ax=self._a_data, q=q, l=l, u=u)
        if self._y is not None:
            s.warm_start(x=guess, y=self._y)
        else:
            s.warm_start(x=guess)
        res = s.solve(raise_error=False)
        st = res.info.status_val
        ok = st in (1, 2)  # solved, solved inaccurate
        if ok and res.x is not None and np.all(np.isfinite(res.x)):
            self._y = np.asarray(res.y).copy()
            return np.asarray(res.x).copy(), int(res.info.iter), True, float(res.info.obj_val)
        self._y = None
        return guess, int(res.info.iter), False, float("nan")
