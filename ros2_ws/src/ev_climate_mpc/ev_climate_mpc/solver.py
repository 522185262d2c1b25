"""Shared multiple-shooting OCP builder and solver for both NMPC layers (no ROS imports).

Both layers (eq. 4 and eq. 5 of the paper) have the same shape: a discrete model
``x_{k+1} = F(x_k, u_k, d)`` with disturbances ``d`` held over the horizon, box and rate
bounds on the inputs, soft box bounds on a few states and a least-squares stage cost.

* fast path (default, :class:`MultipleShootingOcp`): real-time iterations. The guess (the
  shifted previous solution) is re-simulated from the new x0, then ``max_iter`` (default 1)
  full Gauss-Newton SQP steps are taken, each ONE call of a compiled function returning all
  QP data (cost gradient, constraints, their Jacobian, the Gauss-Newton Hessian) and ONE
  call of the structure-exploiting QP solver ``hpipm`` (Riccati recursion over the
  stages), solved to a loose tolerance (``qp_tol``). No line search: the re-simulated
  guess has no dynamics gaps and the Gauss-Newton step of a least-squares problem is well
  scaled. That whole-horizon function is C compiled once per machine and cached
  (:func:`compile_functions`); SX virtual machine if that fails.
* ``plain=True`` (:class:`PlainOcp`): the obvious formulation a user would write (do-mpc
  style): states, inputs and slacks per stage, ``x_0 = x0`` and the gaps as equality
  constraints, ``u(-1)`` in the rate constraint, ``nlpsol('ipopt')`` with default options,
  initial guess = the shifted previous solution; for benchmarks and cross-checks.

Fast-path decision vector in HPIPM's stage order ``[z_0, v_0, z_1, v_1, ..., z_N]`` with
the stage state ``z_k = [x_k, u_{k-1}]`` (the copy of the previous input makes the rate
bound a stage constraint) and the stage control ``v_k = [u_k, s_k]``, ``s_k >= 0`` the
slack of the soft state bounds at ``x_{k+1}``; ``z_0 = [x0, u_prev]`` is fixed by its
bounds. Parameter vector of both: ``[x0, u_prev, d, cost_params, soft_lo, soft_hi]``.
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
        plain: solve the natural formulation with ``nlpsol('ipopt')``, default options.
        max_iter: Gauss-Newton SQP iterations per solve on the fast path [-]; 1 is the
            real-time iteration (closed-loop cost checked against plain IPOPT by the bench).
        tol_step: the SQP has converged when the QP step's largest entry is below this
            [decision-vector units: K, kg/s].
        qpsol: QP solver of the SQP step. ``hpipm`` (structure declared: N, nx, nu, ng per
            stage) took 1.2-1.8 ms per upper QP (~0.35 ms set-up in CasADi's interface plus
            ~0.14 ms per interior-point iteration); measured on the same QPs: ``piqp``
            3.5 ms, ``fatrop`` 27 ms, ``osqp`` 10-80 ms, and the condensed dense QP
            (120-160 variables) 4.5-16 ms with ``qpoases`` or ``daqp``.
        hpipm_mode: HPIPM's interior-point preset (``speed_abs``, ``speed``, ``balance``,
            ``robust``); ``speed`` produced NaN steps on some lower-layer QPs, ``balance``
            none over the test scenarios.
        qp_tol: HPIPM's exit tolerance on every residual (stationarity, equality,
            inequality, complementarity) [-]; None keeps the mode's preset (1e-8 in
            ``balance``). 1e-4 took 6-8 instead of 8-12 interior-point iterations on the
            bench scenario's QPs, the closed-loop costs moved < 0.2 % (bench) and the
            case study ran without a fallback (measured).
        accept_violation: largest constraint violation of an accepted iterate that stopped
            at ``max_iter``, dynamics gaps excluded [constraint units: K, kg/s]; an
            infeasible problem is then a failure.
        accept_max_iter: treat stopping at ``max_iter`` as success (RTI semantics); False
            turns it into a failure, which tests use to force the fallback path.
        hard_state_bounds: make the soft state bounds hard (slack fixed to 0); with
            impossible bounds this forces an infeasible problem (tests).
        codegen: evaluate the QP-data function as C compiled once per machine with gcc
            (cached, see :func:`compile_functions`); SX virtual machine when False or when
            the compile fails.
        ipopt_max_iter: iteration cap of the plain IPOPT path [-] (IPOPT default 3000).
    """

    plain: bool = False
    max_iter: int = 1
    tol_step: float = 1e-9
    qpsol: str = "hpipm"
    hpipm_mode: str = "balance"
    qp_tol: Optional[float] = 1e-4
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
        soft_upper: whether the soft bounds have an upper side; False drops those rows
            (``soft_hi`` is then ignored), one QP row less per soft state and stage.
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
    soft_upper: bool = True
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


def make_ocp(spec: OcpSpec, options: SolverOptions | None = None):
    """The OCP of ``spec``: :class:`PlainOcp` if ``options.plain``, else the fast path."""
    options = options or SolverOptions()
    return PlainOcp(spec, options) if options.plain else MultipleShootingOcp(spec, options)


class _OcpBase:
    """Dimensions, parameter packing and results shared by both formulations."""

    def __init__(self, spec: OcpSpec, options: SolverOptions | None) -> None:
        self.spec = spec
        self.options = options or SolverOptions()
        self.step = _as_sx(spec.step)
        self.nx = self.step.size1_in(0)
        self.nu = self.step.size1_in(1)
        self.nd = self.step.size1_in(2)
        self.ns = len(spec.soft_idx)
        self.n_params = self.nx + self.nu + self.nd + spec.n_cost_params + 2 * self.ns
        #: How the model and its derivatives are evaluated: compiled C or the SX VM.
        self.backend = "SX virtual machine"
        self._guess: Optional[np.ndarray] = None

    def params(self, x0, u_prev, d, cost_params, soft_lo, soft_hi) -> np.ndarray:
        """Pack the parameter vector (see module docstring for the order)."""
        return np.concatenate([np.ravel(x0), np.ravel(u_prev), np.ravel(d),
                               np.ravel(cost_params), np.ravel(soft_lo),
                               np.ravel(soft_hi)]).astype(float)

    def split_params(self, p):
        """(x0, u_prev, d, cost_params, soft_lo, soft_hi) parts of ``p`` (SX or array)."""
        sizes = [self.nx, self.nu, self.nd, self.spec.n_cost_params, self.ns, self.ns]
        cuts = np.cumsum([0] + sizes)
        return [p[int(a):int(b)] for a, b in zip(cuts[:-1], cuts[1:])]

    def reset(self) -> None:
        """Forget the warm start."""
        self._guess = None

    @staticmethod
    def _violation(w: np.ndarray, g: np.ndarray, lbx, ubx, lbg, ubg) -> float:
        """Largest violation of the bounds of ``w`` and of the constraints ``g``."""
        v = [np.maximum(lbx - w, 0), np.maximum(w - ubx, 0),
             np.maximum(lbg - g, 0), np.maximum(g - ubg, 0)]
        m = max(float(np.max(a)) for a in v)
        return m if np.isfinite(m) else float("inf")

    def _failed(self, status: str, elapsed: float) -> SolveResult:
        self._guess = None
        n = self.spec.horizon
        return SolveResult(ok=False, status=status, iterations=0, solve_time_s=elapsed,
                           cost=float("nan"), constraint_violation=float("inf"),
                           u_plan=np.full((n, self.nu), np.nan),
                           x_plan=np.full((n, self.nx), np.nan),
                           slack=np.full((n, self.ns), np.nan))


class MultipleShootingOcp(_OcpBase):
    """Fast path: real-time Gauss-Newton SQP iterations with HPIPM (module docstring)."""

    def __init__(self, spec: OcpSpec, options: SolverOptions | None = None) -> None:
        super().__init__(spec, options)
        self.nz, self.nv = self.nx + self.nu, self.nu + self.ns
        self.stage = self.nz + self.nv
        self.n_w = spec.horizon * self.stage + self.nz
        self._bounds()
        qp_data = self._qp_data(self._stage_function(self.step))
        if self.options.codegen:
            (qp_data,), self.backend = compile_functions([qp_data],
                                                         f"ev_mpc_{self.step.name()}")
        self._qp_data_fn = qp_data
        self._qp = ca.conic("qp", self.options.qpsol,
                            {"h": qp_data.sparsity_out("hess"),
                             "a": qp_data.sparsity_out("jac_g")}, self._qp_options())

    # ------------------------------------------------------------------ building
    def _stage_function(self, step: ca.Function) -> ca.Function:
        """Per-stage QP data of ``q = [z_k, v_k]`` and the parameters.

        ``stage(z_k, v_k, p) -> (z_{k+1} = [F(x_k, u_k), u_k], f_k, grad f_k, c_k, dc_k/dq,
        Gauss-Newton Hessian 2 J_r^T J_r)`` with c_k = [z-part of the gap (F(x_k, u_k),
        u_k), du_k, (sum u_k), soft rows]; the gap's ``- z_{k+1}`` is added when the stages
        are assembled. The cost and soft bounds
        of x_{k+1} are written through F(x_k, u_k), so every term depends on one stage only:
        a block-banded QP, as the Riccati recursion of HPIPM requires.
        """
        sp, nx, nu, ns = self.spec, self.nx, self.nu, self.ns
        z, v = ca.SX.sym("z", self.nz), ca.SX.sym("v", self.nv)
        p, q = ca.SX.sym("p", self.n_params), ca.vertcat(z, v)
        _, _, d, cp, lo, hi = self.split_params(p)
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
            c += [y + s_k - lo, y - s_k - hi] if sp.soft_upper else [y + s_k - lo]
        r, c = ca.vertcat(*r), ca.vertcat(*c)
        f = ca.sumsqr(r) + f_lin
        jr = ca.jacobian(r, q)
        return ca.Function("stage", [z, v, p], [ca.vertcat(x_next, u_k), f, ca.gradient(f, q), c,
                                                ca.jacobian(c, q), 2 * jr.T @ jr], {"cse": True})

    def _bounds(self) -> None:
        """Bounds of the stage constraints ``lbg/ubg`` and of the decision vector."""
        sp, nz, nu, ns, n = self.spec, self.nz, self.nu, self.ns, self.spec.horizon
        lbg = [np.zeros(nz), sp.du_lb]
        ubg = [np.zeros(nz), sp.du_ub]
        if sp.input_sum:
            lbg.append(np.zeros(1))
            ubg.append(np.zeros(1))
        if ns:
            lbg.append(np.zeros(ns))
            ubg.append(np.full(ns, np.inf))
        if ns and sp.soft_upper:
            lbg.append(np.full(ns, -np.inf))
            ubg.append(np.zeros(ns))
        self._ng_stage = sum(a.size for a in lbg)
        self._gap_rows = np.tile(np.arange(self._ng_stage) < nz, n)
        self._sum_rows = (nz + nu + self._ng_stage * np.arange(n)) if sp.input_sum else []
        self.lbg, self.ubg = np.tile(np.concatenate(lbg), n), np.tile(np.concatenate(ubg), n)
        s_ub = 0.0 if self.options.hard_state_bounds else np.inf
        stage_lb = np.concatenate([np.full(nz, -np.inf), sp.u_lb, np.zeros(ns)])
        stage_ub = np.concatenate([np.full(nz, np.inf), sp.u_ub, np.full(ns, s_ub)])
        self.lbx = np.concatenate([np.tile(stage_lb, n), np.full(nz, -np.inf)])
        self.ubx = np.concatenate([np.tile(stage_ub, n), np.full(nz, np.inf)])

    def _qp_data(self, stage: ca.Function) -> ca.Function:
        """``(w, p) -> (w_sim, f, grad, g, jac_g, hess)``: everything one SQP step needs.

        ``w_sim`` is ``w`` with its states re-simulated from ``z_0 = [x0, u_prev]`` (taken
        from ``p``) under its inputs, so the dynamics gaps of the linearisation point are
        zero; the stage blocks are evaluated along that rollout (one ``mapaccum`` pass) and
        assembled into the block-banded QP (block-diagonal plus the constant ``-I`` of
        every gap). One compiled call returns everything. The Gauss-Newton Hessian is
        positive semidefinite: a convex QP without regularisation.
        """
        n, nz, st, ng = self.spec.horizon, self.nz, self.stage, self.lbg.size
        w, p = ca.MX.sym("w", self.n_w), ca.MX.sym("p", self.n_params)
        v = ca.reshape(w[:n * st], st, n)[nz:, :]
        rollout = stage.mapaccum("rollout", n)  # z_{k+1} accumulates, the rest is mapped
        z_next, f, grad, c, jac, hess = rollout(p[:nz], v, ca.repmat(p, 1, n))
        z = ca.horzcat(p[:nz], z_next[:, :-1])
        w_sim = ca.vertcat(ca.vec(ca.vertcat(z, v)), z_next[:, -1])
        rows = [k * self._ng_stage + i for k in range(n) for i in range(nz)]
        cols = [(k + 1) * st + i for k in range(n) for i in range(nz)]
        gap = ca.DM.triplet(rows, cols, ca.DM.ones(len(rows)) * -1.0, ng, self.n_w)
        jac_g = ca.horzcat(ca.diagcat(*ca.horzsplit(jac, st)), ca.MX(ng, nz)) + gap
        pad = ca.DM.zeros(self._ng_stage - nz, n)
        g = ca.vec(c) - ca.vec(ca.vertcat(z_next, pad))
        hess = ca.diagcat(*ca.horzsplit(hess, st), ca.MX(nz, nz))
        return ca.Function("qp_data", [w, p], [w_sim, ca.sum2(f),
                           ca.vertcat(ca.vec(grad), ca.MX(nz, 1)), g, jac_g, hess],
                           ["w", "p"], ["w_sim", "f", "grad", "g", "jac_g", "hess"])

    def _qp_options(self) -> dict:
        o, n = self.options, self.spec.horizon
        opts: dict = {"error_on_fail": False}
        if o.qpsol == "hpipm":
            hpipm: dict = {"mode": o.hpipm_mode}
            if o.qp_tol is not None:
                hpipm.update({k: o.qp_tol for k in ("res_g_max", "res_b_max", "res_d_max",
                                                     "res_m_max")})
            opts.update(N=n, nx=[self.nz] * (n + 1), nu=[self.nv] * n + [0],
                        ng=[self._ng_stage - self.nz] * n + [0], inf=HPIPM_INF, hpipm=hpipm)
        elif o.qpsol == "osqp":
            opts.update(osqp={"verbose": False, "polish": True, "eps_abs": 1e-6,
                              "eps_rel": 1e-6})
        elif o.qpsol == "qrqp":
            opts.update(print_iter=False, print_header=False, print_info=False)
        return opts

    # ------------------------------------------------------------------ solving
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

    def solve(self, p: np.ndarray, x0: np.ndarray, u_prev: np.ndarray) -> SolveResult:
        """Solve with parameters ``p`` from the shifted previous solution (or a cold guess)."""
        # z_0 = [x0, u_{-1}] is a decision variable fixed by its bounds (HPIPM stage form).
        z0 = np.concatenate([np.ravel(x0), np.ravel(u_prev)])
        self.lbx[:self.nz] = z0
        self.ubx[:self.nz] = z0
        t0 = time.perf_counter()
        guess = self.initial_guess(x0, u_prev) if self._guess is None else self._guess
        try:
            w, status, iters, cost, g = self._sqp(guess, p)
        except RuntimeError as err:  # CasADi raises on evaluation errors (e.g. NaN in F)
            return self._failed(f"exception: {err}", time.perf_counter() - t0)
        elapsed = time.perf_counter() - t0
        ok = (status == "Solve_Succeeded" or self._accepted(status, w, g))
        ok = ok and bool(np.all(np.isfinite(w))) and np.isfinite(cost)
        self._guess = self._shift(w) if ok else None
        u_plan, x_plan, slack = self.unpack(w)
        return SolveResult(ok=ok, status=status, iterations=iters, solve_time_s=elapsed,
                           cost=cost, constraint_violation=self._violation(
                               w, g, self.lbx, self.ubx, self.lbg, self.ubg),
                           u_plan=u_plan, x_plan=x_plan, slack=slack)

    def _sqp(self, w: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, str, int, float, np.ndarray]:
        """Full-step Gauss-Newton SQP from ``w``: (w, status, iterations, cost, g).

        Each iteration re-simulates the states of w (no gaps), then solves the QP of the
        step dw there:
        min 0.5 dw' H dw + grad' dw  s.t.  lbg - g <= J dw <= ubg - g, lbx - w <= dw <= ubx - w.
        ``cost`` is the model prediction f + QP cost and ``g`` the linearisation g + J dw at
        the new iterate (exact but for the dynamics gaps, which are second order in dw).
        """
        cost, g_new = float("nan"), np.zeros(self.lbg.size)
        for it in range(1, self.options.max_iter + 1):
            w, f, grad, g, jac, hess = self._qp_data_fn(w, p)
            w, g = np.asarray(w).ravel(), np.asarray(g).ravel()
            sol = self._qp(h=hess, g=grad, a=jac, lba=self.lbg - g, uba=self.ubg - g,
                           lbx=self.lbx - w, ubx=self.ubx - w)
            stats = self._qp.stats()
            if not stats.get("success", False):
                return w, f"QP failed: {stats.get('return_status', 'unknown')}", it, cost, g
            dw = np.asarray(sol["x"]).ravel()
            w = w + dw
            g_new = g + np.asarray(ca.mtimes(jac, sol["x"])).ravel()
            cost = float(f) + float(sol["cost"])
            if np.max(np.abs(dw)) <= self.options.tol_step:
                return w, "Solve_Succeeded", it, cost, g_new
        return w, "Maximum_Iterations_Exceeded", self.options.max_iter, cost, g_new

    def _accepted(self, status: str, w: np.ndarray, g: np.ndarray) -> bool:
        """Whether stopping at ``max_iter`` still gives a usable iterate.

        It is the normal real-time-iteration end, but only if the iterate meets every
        constraint but the dynamics gaps (open gaps are normal for an unconverged SQP
        iterate; a violated input or hard state bound means an infeasible problem).
        """
        g = np.where(self._gap_rows, 0.5 * (self.lbg + self.ubg), g)
        viol = self._violation(w, g, self.lbx, self.ubx, self.lbg, self.ubg)
        return (self.options.accept_max_iter and status == "Maximum_Iterations_Exceeded"
                and viol <= self.options.accept_violation)

    def unpack(self, w: np.ndarray):
        """Split a decision vector into (u_plan, x_plan, slack) arrays, one row per stage."""
        stages = w[:-self.nz].reshape(self.spec.horizon, self.stage)
        v = stages[:, self.nz:]
        z_next = np.vstack([stages[1:, :self.nz], w[-self.nz:]])
        return v[:, :self.nu].copy(), z_next[:, :self.nx].copy(), v[:, self.nu:].copy()

    def _shift(self, w: np.ndarray) -> np.ndarray:
        """Shift the primal solution by one stage; the last stage is repeated."""
        return np.concatenate([w[self.stage:], w[-self.stage:]])


class PlainOcp(_OcpBase):
    """The obvious formulation a user would write, solved by default IPOPT (module docstring).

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
        self._sum_rows: list[int] = []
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

    def set_input_sum_bounds(self, lo: float, hi: float) -> None:
        """Bounds of ``sum(u_k)`` for the next solves [input units]."""
        self.lbg[self._sum_rows] = lo
        self.ubg[self._sum_rows] = hi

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
        except RuntimeError as err:  # CasADi raises on evaluation errors (e.g. NaN in F)
            return self._failed(f"exception: {err}", time.perf_counter() - t0)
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


def cache_dir() -> Path:
    """Where compiled functions are kept: ``$XDG_CACHE_HOME/ev_climate_mpc``."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ev_climate_mpc"


def compile_functions(functions: Sequence[ca.Function],
                      prefix: str) -> tuple[list[ca.Function], str]:
    """Compiled versions of ``functions`` and a backend description.

    The C code of all functions is generated into one file; the shared library is named by
    the SHA-256 of that code, so it is compiled once per machine (seconds with ``-O1``)
    and reused by every later process; a different model gives other code, hence another
    library. Writing through a temporary file and ``rename``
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
