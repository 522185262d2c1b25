"""Shared multiple-shooting OCP builder and solver for both NMPC layers (no ROS imports).

Both layers (eq. 4 and eq. 5 of the paper) have the same shape: a discrete model
``x_{k+1} = F(x_k, u_k, d)`` with disturbances ``d`` held over the horizon, box and rate
bounds on the inputs, soft box bounds on a few states and a stage cost. This module turns
such a description into one CasADi NLP and solves it:

* fast path (default): ``sqpmethod`` with a Gauss-Newton Hessian and the sparse QP solver
  ``osqp``, SX
  expressions, a few SQP iterations warm-started from the shifted previous solution
  (primal and dual), in the spirit of real-time iterations. Reaching ``max_iter`` is then
  normal and accepted unless ``accept_max_iter`` is False.
* ``plain=True``: the very same NLP with ``nlpsol('ipopt')`` and default options, initial
  guess = the same shifted previous solution; kept for benchmarks and cross-checks.

Decision vector, per stage k = 0..N-1 (stage-ordered for a banded KKT system):
``[u_k, x_{k+1}, s_k]`` with ``s_k >= 0`` the slack of the soft state bounds at ``x_{k+1}``.
Parameter vector: ``[x0, u_prev, d, cost_params, soft_lo, soft_hi]``.
A failure never raises: :class:`SolveResult` carries the status and ``ok`` flag.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import casadi as ca
import numpy as np

#: Stage residual signature: (x_next, u, du, cost_params) -> SX column r; cost = ||r||^2.
StageResidual = Callable[[ca.SX, ca.SX, ca.SX, ca.SX], ca.SX]


@dataclass(frozen=True)
class SolverOptions:
    """How the NLP is solved.

    Attributes:
        plain: solve with ``nlpsol('ipopt')`` default options instead of the fast path.
        max_iter: SQP iterations per solve on the fast path [-]; 3 is real-time-iteration
            style (assumption, checked against converged IPOPT in the unit tests).
        tol_pr: primal feasibility tolerance of the SQP [-] (CasADi default 1e-6).
        tol_du: dual feasibility tolerance of the SQP [-] (CasADi default 1e-6).
        qpsol: QP solver of the SQP. ``osqp`` (sparse ADMM) was the only robust one of
            qrqp / osqp / qpoases measured on the upper OCP (qrqp: non-regular
            sensitivities; qpoases: 4x slower).
        accept_max_iter: treat "Maximum_iterations_exceeded" as success (RTI semantics);
            False turns it into a failure, which tests use to force the fallback path.
        hard_state_bounds: make the soft state bounds hard (slack fixed to 0); with
            impossible bounds this forces an infeasible problem (tests).
        jit: compile the NLP functions with gcc (CasADi ``jit``); off by default because the
            compile costs seconds while SX virtual machine evaluation is already fast.
        ipopt_max_iter: iteration cap of the plain IPOPT path [-] (IPOPT default 3000).
    """

    plain: bool = False
    max_iter: int = 3
    tol_pr: float = 1e-6
    tol_du: float = 1e-6
    qpsol: str = "osqp"
    accept_max_iter: bool = True
    hard_state_bounds: bool = False
    jit: bool = False
    ipopt_max_iter: int = 3000


@dataclass(frozen=True)
class OcpSpec:
    """Problem description shared by both layers.

    Attributes:
        step: discrete model ``F(x, u, d) -> x_next`` over one layer period (explicit, e.g.
            the RK4 ``step_function`` of the model), or ``None`` with ``ode`` + ``dt_s``.
        ode: continuous model ``f(x, u, d) -> xdot``, discretised by implicit (backward)
            Euler as an equality constraint: A-stable, one model evaluation per stage,
            so long layer periods stay stable despite fast states (used when ``step`` is None).
        dt_s: layer period for the implicit discretisation [s].
        horizon: number of shooting intervals N_p [-].
        stage_residual: residual r of ``x_{k+1}``, ``u_k``, ``du_k = u_k - u_{k-1}`` and the
            cost parameters; the stage cost is ||r||^2 (least squares, Gauss-Newton).
        n_cost_params: length of the cost parameter vector passed to ``stage_cost``.
        soft_idx: indices of the states with soft box bounds (bounds are parameters).
        u_lb, u_ub: input box bounds [input units].
        du_lb, du_ub: input rate bounds per layer period [input units].
        slack_l1, slack_l2: weights of the exact (L1) and smooth (L2) slack penalty [1/K, 1/K^2].
        input_sum: add the linear constraint ``sum_lo <= sum(u_k) <= sum_hi`` (bounds given
            per solve).
    """

    step: Optional[ca.Function]
    horizon: int
    stage_residual: StageResidual
    n_cost_params: int
    soft_idx: Sequence[int]
    u_lb: np.ndarray
    u_ub: np.ndarray
    du_lb: np.ndarray
    du_ub: np.ndarray
    slack_l1: float = 1e3
    slack_l2: float = 1e3
    input_sum: bool = False
    ode: Optional[ca.Function] = None
    dt_s: float = 0.0


@dataclass
class SolveResult:
    """Outcome of one solve.

    Attributes:
        ok: solution accepted (finite, solver success or accepted RTI iterate).
        status: solver return status text.
        iterations: solver iterations [-].
        solve_time_s: wall-clock time of the solver call [s].
        cost: optimal objective [-].
        constraint_violation: max violation of constraints and bounds at the solution.
        u_plan: planned inputs, shape (N, nu).
        x_plan: predicted states x_1..x_N, shape (N, nx).
        slack: soft-bound slacks, shape (N, n_soft) [state units].
    """

    ok: bool
    status: str
    iterations: int
    solve_time_s: float
    cost: float
    constraint_violation: float
    u_plan: np.ndarray
    x_plan: np.ndarray
    slack: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    @property
    def max_slack(self) -> float:
        """Largest soft-bound violation over the horizon [state units]."""
        # max(0, .): QP solvers return slacks of order -1e-16 at their zero bound.
        return max(0.0, float(np.max(self.slack))) if self.slack.size else 0.0


class MultipleShootingOcp:
    """One NLP built once, solved many times with new parameters and warm starts."""

    def __init__(self, spec: OcpSpec, options: SolverOptions | None = None) -> None:
        self.spec = spec
        self.options = options or SolverOptions()
        step = _as_sx(spec.step if spec.step is not None else spec.ode)
        self.nx = step.size1_in(0)
        self.nu = step.size1_in(1)
        self.nd = step.size1_in(2)
        self.ns = len(spec.soft_idx)
        self.block = self.nu + self.nx + self.ns
        self._build(step)
        self._guess: Optional[dict] = None

    # ------------------------------------------------------------------ building
    def _build(self, step: ca.Function) -> None:
        sp, nx, nu, ns, n = self.spec, self.nx, self.nu, self.ns, self.spec.horizon
        w = ca.SX.sym("w", n * self.block)
        n_p = nx + nu + self.nd + sp.n_cost_params + 2 * ns
        p = ca.SX.sym("p", n_p)
        x0, u_prev, d, cp, lo, hi = ca.vertsplit(
            p, np.cumsum([0, nx, nu, self.nd, sp.n_cost_params, ns, ns]).tolist())
        self._sum_rows = []
        res, slack_lin, g = [], 0, []
        lbg, ubg = [], []
        x_k, u_km1 = x0, u_prev
        for k in range(n):
            off = k * self.block
            u_k = w[off:off + nu]
            x_next = w[off + nu:off + nu + nx]
            s_k = w[off + nu + nx:off + self.block]
            du = u_k - u_km1
            res.append(sp.stage_residual(x_next, u_k, du, cp))
            if ns:
                res.append(np.sqrt(sp.slack_l2) * s_k)
                slack_lin += sp.slack_l1 * ca.sum1(s_k)
            if sp.step is not None:
                defect = step(x_k, u_k, d) - x_next
            else:
                defect = x_k + sp.dt_s * step(x_next, u_k, d) - x_next
            g += [defect, du]
            lbg += [np.zeros(nx), sp.du_lb]
            ubg += [np.zeros(nx), sp.du_ub]
            if sp.input_sum:
                self._sum_rows.append(sum(a.numel() for a in g))
                g.append(ca.sum1(u_k))
                lbg.append(np.zeros(1))
                ubg.append(np.zeros(1))
            if ns:
                y = ca.vertcat(*[x_next[i] for i in sp.soft_idx])
                # One slack per bounded state covers both sides (only one can be active).
                g += [y + s_k - lo, y - s_k - hi]
                lbg += [np.zeros(ns), np.full(ns, -np.inf)]
                ubg += [np.full(ns, np.inf), np.zeros(ns)]
            x_k, u_km1 = x_next, u_k
        self.lbg = np.concatenate(lbg)
        self.ubg = np.concatenate(ubg)
        s_ub = 0.0 if self.options.hard_state_bounds else np.inf
        blk_lb = np.concatenate([sp.u_lb, np.full(nx, -np.inf), np.zeros(ns)])
        blk_ub = np.concatenate([sp.u_ub, np.full(nx, np.inf), np.full(ns, s_ub)])
        self.lbx = np.tile(blk_lb, n)
        self.ubx = np.tile(blk_ub, n)
        self.n_params = n_p
        r = ca.vertcat(*res)
        nlp = {"x": w, "p": p, "f": ca.sumsqr(r) + slack_lin, "g": ca.vertcat(*g)}
        self._hess_lag = self._gauss_newton_hessian(w, p, r, nlp["g"].numel())
        self.solver = ca.nlpsol("ocp", self._plugin(), nlp, self._plugin_options())

    @staticmethod
    def _gauss_newton_hessian(w: ca.SX, p: ca.SX, r: ca.SX, ng: int) -> ca.Function:
        """Gauss-Newton Lagrangian Hessian 2 J_r^T J_r: positive semidefinite, so the
        QP stays convex without regularisation and the dynamics' curvature is ignored."""
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", ng)
        jac = ca.jacobian(r, w)
        hess = lam_f * 2 * ca.mtimes(jac.T, jac)
        return ca.Function("hess_gn", [w, p, lam_f, lam_g], [hess],
                           ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])

    def _plugin(self) -> str:
        return "ipopt" if self.options.plain else "sqpmethod"

    def _plugin_options(self) -> dict:
        o = self.options
        common = {"error_on_fail": False, "jit": o.jit,
                  "jit_options": {"flags": ["-O2"], "verbose": False}}
        if o.plain:
            # Default IPOPT settings; only output is silenced (no effect on the iterates).
            return {**common, "print_time": False,
                    "ipopt": {"print_level": 0, "sb": "yes", "max_iter": o.ipopt_max_iter}}
        qp_opts = {"error_on_fail": False}
        if o.qpsol == "qrqp":
            qp_opts.update(print_iter=False, print_header=False, print_info=False)
        elif o.qpsol == "osqp":
            qp_opts.update(osqp={"verbose": False, "polish": True, "eps_abs": 1e-6,
                                 "eps_rel": 1e-6}, warm_start_primal=True)
        return {**common, "qpsol": o.qpsol, "qpsol_options": qp_opts, "max_iter": o.max_iter,
                "tol_pr": o.tol_pr, "tol_du": o.tol_du, "print_time": False,
                "print_header": False, "print_iteration": False, "print_status": False,
                "hess_lag": self._hess_lag}

    # ------------------------------------------------------------------ solving
    def params(self, x0, u_prev, d, cost_params, soft_lo, soft_hi) -> np.ndarray:
        """Pack the parameter vector (see module docstring for the order)."""
        return np.concatenate([np.ravel(x0), np.ravel(u_prev), np.ravel(d),
                               np.ravel(cost_params), np.ravel(soft_lo),
                               np.ravel(soft_hi)]).astype(float)

    def set_input_sum_bounds(self, lo: float, hi: float) -> None:
        """Bounds of ``sum(u_k)`` for the next solves [input units]."""
        self.lbg[self._sum_rows] = lo
        self.ubg[self._sum_rows] = hi

    def initial_guess(self, x0: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Cold guess: inputs held at ``u_prev`` (clipped), states at ``x0``, no slack."""
        u = np.clip(u_prev, self.spec.u_lb, self.spec.u_ub)
        blk = np.concatenate([u, np.ravel(x0), np.zeros(self.ns)])
        return np.tile(blk, self.spec.horizon)

    def reset(self) -> None:
        """Forget the warm start."""
        self._guess = None

    def solve(self, p: np.ndarray, x0: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        """Solve with parameters ``p`` from the shifted previous solution (or a cold guess)."""
        args = {"p": p, "lbx": self.lbx, "ubx": self.ubx, "lbg": self.lbg, "ubg": self.ubg}
        if self._guess is None:
            args["x0"] = self.initial_guess(x0, u_prev)
        else:
            args.update(self._guess)
        t0 = time.perf_counter()
        try:
            sol = self.solver(**args)
            stats = self.solver.stats()
        except RuntimeError as err:  # CasADi raises on evaluation errors (e.g. NaN in F)
            return self._failed(f"exception: {err}", time.perf_counter() - t0)
        elapsed = time.perf_counter() - t0
        w = np.array(sol["x"]).ravel()
        g = np.array(sol["g"]).ravel()
        status = str(stats.get("return_status", "unknown"))
        ok = bool(stats.get("success", False)) or (
            self.options.accept_max_iter and not self.options.plain
            and status.lower() == "maximum_iterations_exceeded")
        ok = ok and np.all(np.isfinite(w)) and np.isfinite(float(sol["f"]))
        viol = self._violation(w, g)
        if ok:
            self._guess = self._shift(w, np.array(sol["lam_x"]).ravel(),
                                      np.array(sol["lam_g"]).ravel())
        else:
            self._guess = None
        u_plan, x_plan, slack = self.unpack(w)
        return SolveResult(ok=ok, status=status, iterations=int(stats.get("iter_count", 0)),
                           solve_time_s=elapsed, cost=float(sol["f"]),
                           constraint_violation=viol, u_plan=u_plan, x_plan=x_plan,
                           slack=slack)

    def unpack(self, w: np.ndarray):
        """Split a decision vector into (u_plan, x_plan, slack) arrays, one row per stage."""
        blk = w.reshape(self.spec.horizon, self.block)
        return (blk[:, :self.nu].copy(), blk[:, self.nu:self.nu + self.nx].copy(),
                blk[:, self.nu + self.nx:].copy())

    def _violation(self, w: np.ndarray, g: np.ndarray) -> float:
        v = [np.maximum(self.lbx - w, 0), np.maximum(w - self.ubx, 0),
             np.maximum(self.lbg - g, 0), np.maximum(g - self.ubg, 0)]
        m = max(float(np.max(a)) for a in v)
        return m if np.isfinite(m) else float("inf")

    def _shift(self, w: np.ndarray, lam_x: np.ndarray, lam_g: np.ndarray) -> dict:
        """Shift primal and dual solution by one stage; the last stage is repeated."""
        ng = lam_g.size // self.spec.horizon

        def shift(v: np.ndarray, size: int) -> np.ndarray:
            return np.concatenate([v[size:], v[-size:]])

        return {"x0": shift(w, self.block), "lam_x0": shift(lam_x, self.block),
                "lam_g0": shift(lam_g, ng)}

    def _failed(self, status: str, elapsed: float) -> SolveResult:
        self._guess = None
        n = self.spec.horizon
        nan = np.full((n, self.nu), np.nan)
        return SolveResult(ok=False, status=status, iterations=0, solve_time_s=elapsed,
                           cost=float("nan"), constraint_violation=float("inf"),
                           u_plan=nan, x_plan=np.full((n, self.nx), np.nan),
                           slack=np.full((n, self.ns), np.nan))


def _as_sx(f: ca.Function) -> ca.Function:
    """SX version of a model function: SX graphs evaluate fastest in CasADi's VM."""
    return f if f.is_a("SXFunction") else f.expand()


def project_inputs(u: np.ndarray, lb: np.ndarray, ub: np.ndarray,
                   total: Optional[float] = None) -> np.ndarray:
    """Clip ``u`` into [lb, ub]; with ``total``, shift uniformly so that sum(u) == total.

    The shift is found by bisection on the monotone map lambda -> sum(clip(u + lambda)).
    Used as a last safety net before a command leaves a controller, so numeric round-off or
    a fallback never sends an out-of-bounds input. Units: those of ``u``.
    """
    u = np.asarray(u, float)
    if total is None:
        return np.clip(u, lb, ub)
    total = float(np.clip(total, np.sum(lb), np.sum(ub)))
    lo, hi = float(np.min(lb - u)), float(np.max(ub - u))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.sum(np.clip(u + mid, lb, ub)) < total:
            lo = mid
        else:
            hi = mid
    return np.clip(u + 0.5 * (lo + hi), lb, ub)
