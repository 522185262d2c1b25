"""Dimensions, parameter packing and result helpers shared by both OCP formulations (no ROS)."""
from __future__ import annotations

from typing import Optional

import casadi as ca
import numpy as np

from .spec import OcpSpec, SolveResult, SolverOptions


class OcpBase:
    """Dimensions, parameter packing and results shared by the fast path and plain IPOPT."""

    def __init__(self, spec: OcpSpec, options: SolverOptions | None) -> None:
        self.spec = spec
        self.options = options or SolverOptions()
        self.step = as_sx(spec.step)
        self.nx = self.step.size1_in(0)
        self.nu = self.step.size1_in(1)
        self.nd = self.step.size1_in(2)
        self.ns = len(spec.soft_idx)
        self.n_params = self.nx + self.nu + self.nd + spec.n_cost_params + 2 * self.ns
        #: How the model and its derivatives are evaluated: compiled C or the SX VM.
        self.backend = "SX virtual machine"
        self._guess: Optional[np.ndarray] = None
        self._sum_rows: list[int] | np.ndarray = []
        #: Whether another run may take this OCP once its owner is done (no failed solve yet).
        self.reusable = True

    def params(self, x0, u_prev, d, cost_params, soft_lo, soft_hi) -> np.ndarray:
        """Pack the parameter vector (order in :mod:`ev_climate_mpc.ocp.spec`)."""
        return np.concatenate([np.ravel(x0), np.ravel(u_prev), np.ravel(d),
                               np.ravel(cost_params), np.ravel(soft_lo),
                               np.ravel(soft_hi)]).astype(float)

    def split_params(self, p):
        """(x0, u_prev, d, cost_params, soft_lo, soft_hi) parts of ``p`` (SX or array)."""
        sizes = [self.nx, self.nu, self.nd, self.spec.n_cost_params, self.ns, self.ns]
        cuts = np.cumsum([0] + sizes)
        return [p[int(a):int(b)] for a, b in zip(cuts[:-1], cuts[1:])]

    def set_input_sum_bounds(self, lo: float, hi: float) -> None:
        """Bounds of ``sum(u_k)`` for the next solves [input units]."""
        self.lbg[self._sum_rows] = lo
        self.ubg[self._sum_rows] = hi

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
        self.reusable = False
        n = self.spec.horizon
        return SolveResult(ok=False, status=status, iterations=0, solve_time_s=elapsed,
                           cost=float("nan"), constraint_violation=float("inf"),
                           u_plan=np.full((n, self.nu), np.nan),
                           x_plan=np.full((n, self.nx), np.nan),
                           slack=np.full((n, self.ns), np.nan))


def as_sx(f: ca.Function) -> ca.Function:
    """SX version of a model function: SX graphs evaluate fastest in CasADi's VM."""
    return f if f.is_a("SXFunction") else f.expand()
