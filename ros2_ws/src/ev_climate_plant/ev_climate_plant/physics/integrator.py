"""Classical RK4 over a CasADi ODE (x, u, d) -> xdot, unrolled into one CasADi function."""
from __future__ import annotations

import casadi as ca


def rk4_step_function(ode: ca.Function, dt_s: float, substeps: int, name: str = "step") -> ca.Function:
    """(x, u, d) -> x after dt_s, classical RK4 with ``substeps`` equal substeps, u and d held."""
    if substeps < 1 or dt_s <= 0:
        raise ValueError("dt_s must be > 0 and substeps >= 1")
    x = ca.SX.sym("x", ode.size1_in(0))
    u = ca.SX.sym("u", ode.size1_in(1))
    d = ca.SX.sym("d", ode.size1_in(2))
    h = dt_s / substeps
    xk = x
    for _ in range(substeps):
        k1 = ode(xk, u, d)
        k2 = ode(xk + 0.5 * h * k1, u, d)
        k3 = ode(xk + 0.5 * h * k2, u, d)
        k4 = ode(xk + h * k3, u, d)
        xk = xk + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    # cse: common-subexpression elimination roughly halves the SX instructions of the unrolled RK4.
    return ca.Function(name, [x, u, d], [xk], ["x", "u", "d"], ["x_next"], {"cse": True})
