"""Shared multiple-shooting OCP builder and solver for both NMPC layers (no ROS imports).

Both layers (eq. 4 and eq. 5 of the paper) have the same shape: a discrete model
``x_{k+1} = F(x_k, u_k, d)`` with disturbances ``d`` held over the horizon, box and rate
bounds on the inputs, soft box bounds on a few states and a stage cost. This module turns
such a description into one CasADi NLP and solves it:

* fast path (default): ``sqpmethod`` with a Gauss-Newton Hessian and the structure-
  exploiting interior-point QP solver ``hpipm`` (Riccati recursion over the stages), a few
  SQP iterations warm-started from the shifted previous solution (primal and dual) whose
  states are re-simulated from the new x0, in the spirit of real-time iterations. The
  per-stage model, Jacobians and Hessian blocks are C compiled once per machine and cached
  (:func:`compile_functions`); the whole-horizon functions map them over the stages.
  Reaching ``max_iter`` is normal and accepted unless ``accept_max_iter`` is False.
* ``plain=True``: the very same NLP as one SX expression with ``nlpsol('ipopt')`` and
  default options, initial guess = the shifted previous solution; kept for benchmarks and
  cross-checks.

Decision vector in HPIPM's stage order ``[z_0, v_0, z_1, v_1, ..., z_N]`` with the stage
state ``z_k = [x_k, u_{k-1}]`` (the copy of the previous input makes the rate bound a
stage constraint) and the stage control ``v_k = [u_k, s_k]``, ``s_k >= 0`` the slack of the
soft state bounds at ``x_{k+1}``; ``z_0 = [x0, u_prev]`` is fixed by its bounds.
Parameter vector: ``[x0, u_prev, d, cost_params, soft_lo, soft_hi]``.
A failure never raises: :class:`SolveResult` carries the status and ``ok`` flag.
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional, Sequence

import casadi as ca
import numpy as np

#: HPIPM's stand-in for an infinite bound [state/input units]: far beyond every physical
#: value here (temperatures < 1e3 degC, flows < 1 kg/s) yet small enough that the unbounded
#: box constraints HPIPM carries stay well scaled (1e8 doubles its iterations).
HPIPM_INF = 1e4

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
        qpsol: QP solver of the SQP. ``hpipm`` (structure declared: N, nx, nu, ng per stage)
            took ~1.5 ms per upper QP where ``osqp`` took ~9 ms, ``qpoases`` seconds and
            ``qrqp`` failed (measured on one upper QP of the case study).
        accept_max_iter: treat "Maximum_iterations_exceeded" as success (RTI semantics);
            False turns it into a failure, which tests use to force the fallback path.
        hard_state_bounds: make the soft state bounds hard (slack fixed to 0); with
            impossible bounds this forces an infeasible problem (tests).
        codegen: evaluate the per-stage functions (model, Jacobians, Gauss-Newton Hessian)
            as C compiled once per machine with gcc (cached, see :func:`compile_functions`);
            the SX virtual machine is used when False or when the compile fails.
        hpipm_mode: HPIPM's interior-point preset (``speed_abs``, ``speed``, ``balance``,
            ``robust``); ``speed`` produced NaN steps on some lower-layer QPs, ``balance``
            none over the test scenarios.
        accept_violation: largest constraint violation of an accepted iterate that stopped
            at ``max_iter``, dynamics gaps excluded [constraint units: K, kg/s]; an
            infeasible problem is then a failure.
        ipopt_max_iter: iteration cap of the plain IPOPT path [-] (IPOPT default 3000).
    """

    plain: bool = False
    max_iter: int = 3
    tol_pr: float = 1e-6
    tol_du: float = 1e-6
    qpsol: str = "hpipm"
    hpipm_mode: str = "balance"
    accept_violation: float = 1e-3
    accept_max_iter: bool = True
    hard_state_bounds: bool = False
    codegen: bool = True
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
        step = _as_sx(spec.step)
        self.nx = step.size1_in(0)
        self.nu = step.size1_in(1)
        self.nd = step.size1_in(2)
        self.ns = len(spec.soft_idx)
        self.nz, self.nv = self.nx + self.nu, self.nu + self.ns
        self.stage = self.nz + self.nv
        self.n_w = spec.horizon * self.stage + self.nz
        self.n_params = self.nx + self.nu + self.nd + spec.n_cost_params + 2 * self.ns
        self._bounds()
        stage_fg, stage_jac = self._stage_functions(step)
        #: How the stage functions are evaluated: compiled C or the SX virtual machine.
        self.backend = "SX virtual machine"
        if self.options.plain:
            self._hess_lag = None
            self.solver = ca.nlpsol("ocp", "ipopt", self._nlp(ca.SX, stage_fg),
                                    self._plugin_options())
        else:
            nlp = self._nlp(ca.MX, stage_fg)
            if self.options.codegen:
                (stage_fg, stage_jac, step), self.backend = compile_functions(
                    [stage_fg, stage_jac, step], f"ev_mpc_{step.name()}")
            jac_fg, self._hess_lag = self._derivatives(stage_jac)
            self.solver = ca.nlpsol("ocp", "sqpmethod", nlp,
                                    {**self._plugin_options(), "jac_fg": jac_fg})
        self._rollout = step.mapaccum(spec.horizon)  # (x0, U, D) -> [x_1 .. x_N]
        self._guess: Optional[dict] = None

    # ------------------------------------------------------------------ building
    def _stage_functions(self, step: ca.Function) -> tuple[ca.Function, ca.Function]:
        """Per-stage functions of ``q = [z_k, v_k]`` and the parameters.

        ``stage_fg(q, p) -> (f_k, c_k)``: stage cost and constraints, c_k = [z-part of the
        gap (F(x_k, u_k), u_k), du_k, (sum u_k), soft rows]; the gap's ``- z_{k+1}`` is
        added when the stages are assembled. ``stage_jac(q, p) -> (f_k, grad f_k, c_k,
        dc_k/dq, Gauss-Newton Hessian 2 J_r^T J_r)``. The cost and soft bounds of x_{k+1}
        are written through F(x_k, u_k), so every term depends on one stage only: a
        block-banded QP, as the Riccati recursion of HPIPM requires.
        """
        sp, nx, nu, ns = self.spec, self.nx, self.nu, self.ns
        q = ca.SX.sym("q", self.stage)
        p = ca.SX.sym("p", self.n_params)
        _, _, d, cp, lo, hi = ca.vertsplit(
            p, np.cumsum([0, nx, nu, self.nd, sp.n_cost_params, ns, ns]).tolist())
        x_k, u_km1 = q[:nx], q[nx:self.nz]
        u_k, s_k = q[self.nz:self.nz + nu], q[self.nz + nu:]
        x_next = step(x_k, u_k, d)
        du = u_k - u_km1
        r = [sp.stage_residual(x_next, u_k, du, cp)]
        c = [x_next, u_k, du]
        f_lin = 0
        if sp.input_sum:
            c.append(ca.sum1(u_k))
        if ns:
            r.append(np.sqrt(sp.slack_l2) * s_k)
            f_lin = sp.slack_l1 * ca.sum1(s_k)
            y = ca.vertcat(*[x_next[i] for i in sp.soft_idx])
            # One slack per bounded state covers both sides (only one can be active).
            c += [y + s_k - lo, y - s_k - hi]
        r, c = ca.vertcat(*r), ca.vertcat(*c)
        f = ca.sumsqr(r) + f_lin
        jr = ca.jacobian(r, q)
        stage_fg = ca.Function("stage_fg", [q, p], [f, c], {"cse": True})
        stage_jac = ca.Function("stage_jac", [q, p],
                                [f, ca.gradient(f, q), c, ca.jacobian(c, q), 2 * jr.T @ jr],
                                {"cse": True})
        return stage_fg, stage_jac

    def _bounds(self) -> None:
        """Bounds of the stage constraints ``lbg/ubg`` and of the decision vector."""
        sp, nz, nu, ns, n = self.spec, self.nz, self.nu, self.ns, self.spec.horizon
        lbg = [np.zeros(nz), sp.du_lb]
        ubg = [np.zeros(nz), sp.du_ub]
        if sp.input_sum:
            lbg.append(np.zeros(1))
            ubg.append(np.zeros(1))
        if ns:
            lbg += [np.zeros(ns), np.full(ns, -np.inf)]
            ubg += [np.full(ns, np.inf), np.zeros(ns)]
        self._ng_stage = sum(a.size for a in lbg)
        self._gap_rows = np.tile(np.arange(self._ng_stage) < nz, n)
        self._sum_rows = (nz + nu + self._ng_stage * np.arange(n)) if sp.input_sum else []
        self.lbg, self.ubg = np.tile(np.concatenate(lbg), n), np.tile(np.concatenate(ubg), n)
        s_ub = 0.0 if self.options.hard_state_bounds else np.inf
        stage_lb = np.concatenate([np.full(nz, -np.inf), sp.u_lb, np.zeros(ns)])
        stage_ub = np.concatenate([np.full(nz, np.inf), sp.u_ub, np.full(ns, s_ub)])
        self.lbx = np.concatenate([np.tile(stage_lb, n), np.full(nz, -np.inf)])
        self.ubx = np.concatenate([np.tile(stage_ub, n), np.full(nz, np.inf)])

    def _split(self, w):
        """Stage matrix Q (stage x N, columns [z_k; v_k]) and Z_next (nz x N) of ``w``."""
        n, nz = self.spec.horizon, self.nz
        q = ca.reshape(w[:n * self.stage], self.stage, n)
        z_next = ca.horzcat(q[:nz, 1:], w[n * self.stage:]) if n > 1 else w[n * self.stage:]
        return q, z_next

    def _gap_offset(self, z_next):
        """The ``- z_{k+1}`` part of every stage's constraints, stacked like ``g``."""
        pad = ca.DM.zeros(self._ng_stage - self.nz, self.spec.horizon)
        return ca.vec(ca.vertcat(z_next, pad))

    def _nlp(self, sym, stage_fg: ca.Function) -> dict:
        """The NLP dict {x, p, f, g} assembled from ``stage_fg`` mapped over the stages."""
        n = self.spec.horizon
        w, p = sym.sym("w", self.n_w), sym.sym("p", self.n_params)
        q, z_next = self._split(w)
        f, c = stage_fg.map(n)(q, ca.repmat(p, 1, n))
        return {"x": w, "p": p, "f": ca.sum2(f), "g": ca.vec(c) - self._gap_offset(z_next)}

    def _derivatives(self, stage_jac: ca.Function) -> tuple[ca.Function, ca.Function]:
        """``jac_fg`` and Gauss-Newton ``hess_lag`` of the NLP from the stage Jacobians.

        Block-diagonal stage blocks plus the constant ``-I`` of every gap; the Hessian is
        positive semidefinite, so the QP stays convex without regularisation.
        """
        n, nz, st = self.spec.horizon, self.nz, self.stage
        w, p = ca.MX.sym("w", self.n_w), ca.MX.sym("p", self.n_params)
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.lbg.size)
        q, z_next = self._split(w)
        f, grad, c, jac, hess = stage_jac.map(n)(q, ca.repmat(p, 1, n))
        rows = [k * self._ng_stage + i for k in range(n) for i in range(nz)]
        cols = [(k + 1) * st + i for k in range(n) for i in range(nz)]
        gap = ca.DM.triplet(rows, cols, ca.DM.ones(len(rows)) * -1.0, self.lbg.size, self.n_w)
        jac_g = ca.horzcat(ca.diagcat(*ca.horzsplit(jac, st)), ca.MX(self.lbg.size, nz)) + gap
        grad_f = ca.vertcat(ca.vec(grad), ca.MX(nz, 1))
        jac_fg = ca.Function("jac_fg", [w, p], [ca.sum2(f), grad_f,
                             ca.vec(c) - self._gap_offset(z_next), jac_g],
                             ["x", "p"], ["f", "grad_f_x", "g", "jac_g_x"])
        hess = lam_f * ca.diagcat(*ca.horzsplit(hess, st), ca.MX(nz, nz))
        hess_lag = ca.Function("hess_gn", [w, p, lam_f, lam_g], [hess],
                               ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
        return jac_fg, hess_lag

    def _plugin_options(self) -> dict:
        o = self.options
        if o.plain:
            # Default IPOPT settings; only output is silenced (no effect on the iterates).
            return {"error_on_fail": False, "print_time": False,
                    "ipopt": {"print_level": 0, "sb": "yes", "max_iter": o.ipopt_max_iter}}
        qp_opts = {"error_on_fail": False}
        if o.qpsol == "qrqp":
            qp_opts.update(print_iter=False, print_header=False, print_info=False)
        elif o.qpsol == "hpipm":
            n = self.spec.horizon
            qp_opts.update(N=n, nx=[self.nz] * (n + 1), nu=[self.nv] * n + [0],
                           ng=[self._ng_stage - self.nz] * n + [0],
                           inf=HPIPM_INF, hpipm={"mode": o.hpipm_mode})
        elif o.qpsol == "osqp":
            qp_opts.update(osqp={"verbose": False, "polish": True, "eps_abs": 1e-6,
                                 "eps_rel": 1e-6}, warm_start_primal=True)
        return {"error_on_fail": False, "qpsol": o.qpsol, "qpsol_options": qp_opts, "max_iter": o.max_iter,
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
        z = np.concatenate([np.ravel(x0), u])
        stage = np.concatenate([z, u, np.zeros(self.ns)])
        return np.concatenate([np.tile(stage, self.spec.horizon), z])

    def reset(self) -> None:
        """Forget the warm start."""
        self._guess = None

    def solve(self, p: np.ndarray, x0: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        """Solve with parameters ``p`` from the shifted previous solution (or a cold guess)."""
        # z_0 = [x0, u_{-1}] is a decision variable fixed by its bounds (HPIPM stage form).
        z0 = np.concatenate([np.ravel(x0), np.ravel(u_prev)])
        self.lbx[:self.nz] = z0
        self.ubx[:self.nz] = z0
        args = {"p": p, "lbx": self.lbx, "ubx": self.ubx, "lbg": self.lbg, "ubg": self.ubg}
        t0 = time.perf_counter()
        if self._guess is None:
            args["x0"] = self.initial_guess(x0, u_prev)
        else:
            args.update(self._guess)
        try:
            if not self.options.plain:
                args["x0"] = self._simulated(args["x0"], z0, p)
            sol = self.solver(**args)
            stats = self.solver.stats()
        except RuntimeError as err:  # CasADi raises on evaluation errors (e.g. NaN in F)
            return self._failed(f"exception: {err}", time.perf_counter() - t0)
        elapsed = time.perf_counter() - t0
        w = np.array(sol["x"]).ravel()
        g = np.array(sol["g"]).ravel()
        status = str(stats.get("return_status", "unknown"))
        viol = self._violation(w, g)
        ok = bool(stats.get("success", False)) or self._accepted(status, w, g)
        ok = ok and np.all(np.isfinite(w)) and np.isfinite(float(sol["f"]))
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

    def _simulated(self, w: np.ndarray, z0: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Guess ``w`` with its states replaced by a simulation of its inputs from ``z0``.

        The guess then has no dynamics gaps whatever the new x0 and disturbances are, so the
        few SQP iterations only improve the inputs (what a real-time iteration needs).
        """
        n, nx, nu, st = self.spec.horizon, self.nx, self.nu, self.stage
        d = p[nx + nu:nx + nu + self.nd]
        stages = w[:n * st].reshape(n, st)
        u = stages[:, self.nz:self.nz + nu]
        x = np.asarray(self._rollout(z0[:nx], u.T, np.tile(d, (n, 1)).T)).T
        z_next = np.hstack([x, u])
        out = w.copy().reshape(-1)
        view = out[:n * st].reshape(n, st)
        view[0, :self.nz] = z0
        view[1:, :self.nz] = z_next[:-1]
        out[n * st:] = z_next[-1]
        return out

    def _accepted(self, status: str, w: np.ndarray, g: np.ndarray) -> bool:
        """Whether an SQP stop other than success still gives a usable iterate.

        Reaching ``max_iter`` is the normal real-time-iteration end; a step too small to
        change the iterate means it has converged. Both only if the iterate meets every
        constraint but the dynamics gaps (open gaps are normal for an unconverged SQP
        iterate; a violated input or hard state bound means an infeasible problem).
        """
        rows = self._gap_rows
        viol = self._violation(w, np.where(rows, 0.5 * (self.lbg + self.ubg), g))
        if self.options.plain or viol > self.options.accept_violation:
            return False
        status = status.lower()
        return status == "search_direction_becomes_too_small" or (
            self.options.accept_max_iter and status == "maximum_iterations_exceeded")

    def unpack(self, w: np.ndarray):
        """Split a decision vector into (u_plan, x_plan, slack) arrays, one row per stage."""
        stages = w[:-self.nz].reshape(self.spec.horizon, self.stage)
        v = stages[:, self.nz:]
        z_next = np.vstack([stages[1:, :self.nz], w[-self.nz:]])
        return v[:, :self.nu].copy(), z_next[:, :self.nx].copy(), v[:, self.nu:].copy()

    def _violation(self, w: np.ndarray, g: np.ndarray) -> float:
        v = [np.maximum(self.lbx - w, 0), np.maximum(w - self.ubx, 0),
             np.maximum(self.lbg - g, 0), np.maximum(g - self.ubg, 0)]
        m = max(float(np.max(a)) for a in v)
        return m if np.isfinite(m) else float("inf")

    def _shift(self, w: np.ndarray, lam_x: np.ndarray, lam_g: np.ndarray) -> dict:
        """Shift primal and dual solution by one stage; the last stage is repeated."""
        def shift(v: np.ndarray, size: int, tail: int) -> np.ndarray:
            return np.concatenate([v[size:], v[-tail:]])

        return {"x0": shift(w, self.stage, self.stage),
                "lam_x0": shift(lam_x, self.stage, self.stage),
                "lam_g0": shift(lam_g, self._ng_stage, self._ng_stage)}

    def _failed(self, status: str, elapsed: float) -> SolveResult:
        self._guess = None
        n = self.spec.horizon
        nan = np.full((n, self.nu), np.nan)
        return SolveResult(ok=False, status=status, iterations=0, solve_time_s=elapsed,
                           cost=float("nan"), constraint_violation=float("inf"),
                           u_plan=nan, x_plan=np.full((n, self.nx), np.nan),
                           slack=np.full((n, self.ns), np.nan))


def cache_dir() -> Path:
    """Where compiled stage functions are kept: ``$XDG_CACHE_HOME/ev_climate_mpc``."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ev_climate_mpc"


def compile_functions(functions: Sequence[ca.Function],
                      prefix: str) -> tuple[list[ca.Function], str]:
    """Compiled versions of ``functions`` and a backend description.

    The C code of all functions is generated into one file; the shared library is named by
    the SHA-256 of that code, so it is compiled once per machine (about a second per
    function with ``-O1``) and reused by every later process; a different model gives
    other code, hence another library. Writing through a temporary file and ``rename``
    keeps concurrent first uses safe. Any failure (no gcc, compile error, load error)
    returns the functions unchanged and says why in the description.
    """
    try:
        gen = ca.CodeGenerator(f"{prefix}.c", {"with_header": False})
        for f in functions:
            gen.add(f)
        code = gen.dump()
        digest = hashlib.sha256(code.encode()).hexdigest()[:16]
        lib = cache_dir() / f"{prefix}_{digest}.so"
        started = time.perf_counter()
        if not lib.exists():
            _build_library(code, lib)
        compiled = [ca.external(f.name(), str(lib)) for f in functions]
        how = "cached" if time.perf_counter() - started < 0.5 else "compiled now"
        return compiled, f"compiled C ({lib.name}, {how})"
    except Exception as err:  # any failure keeps the (slower) SX path working
        return list(functions), f"SX virtual machine (compile failed: {err})"


def _build_library(code: str, lib: Path) -> None:
    """gcc ``code`` into the shared library ``lib`` (atomic: temp name, then rename)."""
    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        src, out = Path(tmp) / "f.c", Path(tmp) / lib.name
        src.write_text(code)
        subprocess.run([os.environ.get("CC", "gcc"), "-O1", "-fPIC", "-shared", str(src),
                        "-o", str(out), "-lm"], check=True, capture_output=True, timeout=300)
        os.replace(out, lib)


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
