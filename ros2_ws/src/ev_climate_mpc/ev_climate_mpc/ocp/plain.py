"""Plain baseline: the obvious OCP formulation solved by default IPOPT (no ROS imports).

What a user would write (do-mpc style): states, inputs and slacks per stage, ``x_0 = x0`` and
the gaps as equality constraints, ``u(-1)`` in the rate constraint, ``nlpsol('ipopt')`` with
default options, initial guess = the shifted previous solution; for benchmarks and
cross-checks of the fast path (:mod:`ev_climate_mpc.ocp.rti`). ``SolveResult.status`` is
IPOPT's return status.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .base import OcpBase
from .spec import EVALUATION_ERROR, OcpSpec, SolveResult, SolverOptions


class PlainOcp(OcpBase):
    """The obvious formulation a user would write, solved by default IPOPT.

    Decision vector ``[X (nx x N+1), U (nu x N), S (ns x N)]`` column-major; constraints per
    stage k: ``x_{k+1} - F(x_k, u_k) = 0``, ``du_lb <= u_k - u_{k-1} <= du_ub`` (u_{-1} =
    u_prev), ``sum(u_k)`` bounds, ``lo <= y_{k+1} + s_k``, ``y_{k+1} - s_k <= hi`` (if
    ``soft_upper``); plus ``x_0 = x0``. Same cost as the fast path: sum of
    ||r(x_{k+1}, u_k, du_k)||^2 and the slack penalty.
    """

    def __init__(self, spec: OcpSpec, options: SolverOptions | None = None) -> None:
        super().__init__(spec, options)
        sp, n, nx, nu, ns = spec, spec.horizon, self.nx, self.nu, self.ns
        X, U, S = ca.SX.sym("X", nx, n + 1), ca.SX.sym("U", nu, n), ca.SX.sym("S", ns, n)
        p = ca.SX.sym("p", self.n_params)
        x0, u_prev, d, cp, lo, hi = self.split_params(p)
        g, lbg, ubg, f = [X[:, 0] - x0], [np.zeros(nx)], [np.zeros(nx)], 0
        self._sum_rows = []
        for k in range(n):
            du = U[:, k] - (u_prev if k == 0 else U[:, k - 1])
            g += [X[:, k + 1] - self.step(X[:, k], U[:, k], d), du]
            lbg += [np.zeros(nx), sp.du_lb]
            ubg += [np.zeros(nx), sp.du_ub]
            if sp.input_sum:
                self._sum_rows.append(sum(a.size for a in lbg))
                g.append(ca.sum1(U[:, k]))
                lbg.append(np.zeros(1))
                ubg.append(np.zeros(1))
            f += ca.sumsqr(sp.stage_residual(X[:, k + 1], U[:, k], du, cp))
            if ns:
                y = ca.vertcat(*[X[i, k + 1] for i in sp.soft_idx])
                g.append(y + S[:, k] - lo)
                lbg.append(np.zeros(ns))
                ubg.append(np.full(ns, np.inf))
                if sp.soft_upper:
                    g.append(y - S[:, k] - hi)
                    lbg.append(np.full(ns, -np.inf))
                    ubg.append(np.zeros(ns))
                f += sp.slack_l2 * ca.sumsqr(S[:, k]) + sp.slack_l1 * ca.sum1(S[:, k])
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        s_ub = 0.0 if self.options.hard_state_bounds else np.inf
        self.lbx = np.concatenate([np.full(nx * (n + 1), -np.inf), np.tile(sp.u_lb, n),
                                   np.zeros(ns * n)])
        self.ubx = np.concatenate([np.full(nx * (n + 1), np.inf), np.tile(sp.u_ub, n),
                                   np.full(ns * n, s_ub)])
        nlp = {"x": ca.vertcat(ca.vec(X), ca.vec(U), ca.vec(S)), "p": p, "f": f,
               "g": ca.vertcat(*g)}
        # Default IPOPT settings; only output is silenced (no effect on the iterates).
        self.solver = ca.nlpsol("ocp", "ipopt", nlp, {
            "error_on_fail": False, "print_time": False,
            "ipopt": {"print_level": 0, "sb": "yes", "max_iter": self.options.ipopt_max_iter}})


    def _parts(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """X (N+1, nx), U (N, nu), S (N, ns) of a decision vector, one row per stage."""
        n, nx, nu = self.spec.horizon, self.nx, self.nu
        a, b = nx * (n + 1), nx * (n + 1) + nu * n
        return (w[:a].reshape(n + 1, nx), w[a:b].reshape(n, nu),
                w[b:].reshape(n, self.ns))

    def initial_guess(self, x0: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Cold guess: inputs held at ``u_prev`` (clipped), states at ``x0``, no slack."""
        n = self.spec.horizon
        u = np.clip(u_prev, self.spec.u_lb, self.spec.u_ub)
        return np.concatenate([np.tile(np.ravel(x0), n + 1), np.tile(u, n),
                               np.zeros(self.ns * n)])

    def solve(self, p: np.ndarray, x0: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        """Solve with parameters ``p`` from the shifted previous solution (or a cold guess)."""
        guess = self.initial_guess(x0, u_prev) if self._guess is None else self._guess
        t0 = time.perf_counter()
        try:
            sol = self.solver(x0=guess, p=p, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg,
                              ubg=self.ubg)
            stats = self.solver.stats()
        except RuntimeError:  # CasADi raises on evaluation errors (e.g. NaN in F)
            return self._failed(EVALUATION_ERROR, time.perf_counter() - t0)
        elapsed = time.perf_counter() - t0
        w, g, cost = np.asarray(sol["x"]).ravel(), np.asarray(sol["g"]).ravel(), float(sol["f"])
        ok = bool(stats.get("success", False)) and bool(np.all(np.isfinite(w)))
        x, u, s = self._parts(w)
        shifted = [np.vstack([a[1:], a[-1:]]).ravel() for a in (x, u, s)]
        self._guess = np.concatenate(shifted) if ok else None
        return SolveResult(ok=ok, status=str(stats.get("return_status", "unknown")),
                           iterations=int(stats.get("iter_count", 0)), solve_time_s=elapsed,
                           cost=cost, constraint_violation=self._violation(
                               w, g, self.lbx, self.ubx, self.lbg, self.ubg),
                           u_plan=u.copy(), x_plan=x[1:].copy(), slack=s.copy())

