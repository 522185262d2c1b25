"""OCP machinery of both NMPC layers: spec, real-time iteration + HPIPM, plain IPOPT, codegen.

* :mod:`.spec`: ``OcpSpec`` (the problem), ``SolverOptions``, ``SolveResult`` and its statuses;
* :mod:`.rti`: the fast path, real-time Gauss-Newton iterations with HPIPM;
* :mod:`.hpipm_rti`: that QP in HPIPM's own layout, HPIPM called directly (the default);
* :mod:`.hpipm_direct`: ctypes wrapper of the casadi wheel's libhpipm (no OCP knowledge);
* :mod:`.plain`: the natural formulation with default IPOPT (bench, cross-checks);
* :mod:`.codegen`: compiled, cached C versions of the QP-data function.
"""
from __future__ import annotations

from .plain import PlainOcp
from .rti import MultipleShootingOcp
from .spec import OcpSpec, SolverOptions


def make_ocp(spec: OcpSpec, options: SolverOptions | None = None) -> PlainOcp | MultipleShootingOcp:
    """The OCP of ``spec``: :class:`PlainOcp` if ``options.plain``, else the fast path."""
    options = options or SolverOptions()
    return PlainOcp(spec, options) if options.plain else MultipleShootingOcp(spec, options)
