"""Classical RK4 over a CasADi ODE (x, u, d) -> xdot, unrolled into one CasADi function."""
from __future__ import annotations

import casadi as ca


def rk4_step_function(ode: ca.Function, dt_s: float, substeps: int, name: str = "step") -> ca.Function:
    """(x, u, d, ...) -> x after dt_s, classical RK4 with ``substeps`` equal substeps, u, d and any
    further inputs of ``ode`` (e.g. model parameters ``theta``) held."""
    if substeps < 1 or dt_s <= 0:
        raise ValueError("dt_s must be > 0 and substeps >= 1")
    x = ca.SX.sym("x", ode.size1_in(0))
    held = [ca.SX.sym(ode.name_in(i), ode.size1_in(i)) for i in range(1, ode.n_in())]
    h = dt_s / substeps
    xk = x
    for _ in range(substeps):
        k1 = ode(xk, *held)
        k2 = ode(xk + 0.5 * h * k1, *held)
        k3 = ode(xk + 0.5 * h * k2, *held)
        k4 = ode(xk + h * k3, *held)
        xk = xk + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    # cse: common-subexpression elimination roughly halves the SX instructions of the unrolled RK4.
    return ca.Function(name, [x, *held], [xk], ["x", *[ode.name_in(i) for i in range(1, ode.n_in())]],
                       ["x_next"], {"cse": True})
