"""HPIPM called directly: same QP solutions as CasADi's conic path, failures and fallbacks."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ev_climate_mpc.fallback import SHIFTED_PLAN
from ev_climate_mpc.lower_ocp import LowerOcp
from ev_climate_mpc.ocp import codegen, hpipm_direct
from ev_climate_mpc.ocp.hpipm_direct import HpipmOcpQp, HpipmUnavailable
from ev_climate_mpc.ocp.spec import QP_FAILED, SolverOptions
from ev_climate_mpc.upper_layer import UpperLayer
from ev_climate_mpc.upper_ocp import UpperOcp, UpperParams
from ev_climate_plant.simulator import PlantSimulator
from ev_climate_testing.recorded_qps import TIGHT, recorded_qps
from ev_climate_testing.scenarios import FAST

pytestmark = pytest.mark.slow  # the QPs of a hierarchical closed loop, solved on both paths and compiled

UPPER = UpperParams(**FAST["upper"])


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12))


def _pair(layer, vehicle, scenario, cond_block=None):
    make = ((lambda o: UpperOcp(vehicle, scenario, UPPER, o)) if layer == "upper"
            else (lambda o: LowerOcp(vehicle, scenario, None, o)))
    direct = make(dataclasses.replace(TIGHT, qp_cond_block=cond_block)).ocp
    conic = make(dataclasses.replace(TIGHT, qp_interface="conic")).ocp
    assert direct._direct is not None and conic._direct is None
    return direct, conic


def _conic_step(ocp, w, p):
    ocp.lbx[:ocp.nz] = ocp.ubx[:ocp.nz] = p[:ocp.nz]
    w_new, status, *_ = ocp._sqp(w, p)
    return w_new, status


@pytest.mark.parametrize("cond_block", [None, 2, 4])
@pytest.mark.parametrize("layer", ["upper", "lower"])
def test_direct_and_conic_solve_the_same_recorded_qps(layer, cond_block, vehicle, scenario):
    """Every recorded QP (door open and closed): same plan (1e-6 relative), same slacks;
    with and without HPIPM's partial condensing."""
    direct, conic = _pair(layer, vehicle, scenario, cond_block)
    n = direct.spec.horizon
    assert direct._direct.qp.cond_stages == (-(-n // cond_block) if cond_block else 0)
    qps = recorded_qps()[layer]
    assert {door for *_, door in qps} == {True, False}, "need QPs with the door open and closed"
    worst = 0.0
    for w, p, _door in qps:
        wd, status, solved, cost = direct._direct.step(w, p)
        wc, status_c = _conic_step(conic, w, p)
        assert solved, status
        assert status_c != QP_FAILED, status_c
        assert cost > 0  # a least-squares model cost (wrong condensing gave negative ones)
        ud, xd, sd = direct.unpack(wd)
        uc, xc, sc = conic.unpack(wc)
        worst = max(worst, _rel(ud[0], uc[0]), _rel(ud, uc), _rel(xd, xc))
        np.testing.assert_allclose(sd, np.maximum(sc, 0), atol=1e-6)
    assert worst <= 1e-6, worst


def test_direct_path_is_smaller_and_says_what_it_is(vehicle, scenario):
    """Soft bounds inside HPIPM: inputs are only the nu flow rates, no soft rows; every bound
    a box bound but the pump sum."""
    ocp = UpperOcp(vehicle, scenario, UPPER).ocp
    qp = ocp._direct.qp
    assert ocp.qp_backend == "HPIPM direct (ctypes)"
    assert list(qp.nu[:-1]) == [ocp.nu] * UPPER.horizon and qp.nx[0] == 0
    assert list(qp.nbu[:-1]) == [ocp.nu] * UPPER.horizon             # the rate bounds
    assert list(qp.ng[:-1]) == [1] * UPPER.horizon                    # the pump sum
    assert list(qp.nbx[1:]) == [ocp.ns + ocp.nu] * UPPER.horizon      # soft states, the flows
    assert list(qp.ns[1:]) == [ocp.ns] * UPPER.horizon and qp.nbx[0] == 0
    assert "called through ctypes" in ocp.backend


def test_lower_qp_eliminates_the_fixed_total(vehicle, scenario):
    """The blower flow is fixed: the last airflow is the total minus the others, one QP input and
    state fewer per stage; its bound and rate bound are the two general rows. The plans of the
    recorded QPs sum to the total to round-off, and a non-fixed sum is refused."""
    lower = LowerOcp(vehicle, scenario)
    ocp, n = lower.ocp, lower.params.horizon
    qp = ocp._direct.qp
    assert list(qp.nu[:-1]) == [ocp.nu - 1] * n and list(qp.nx[1:]) == [ocp.nx + ocp.nu - 1] * n
    assert list(qp.ng[:-1]) == [2] * n
    for w, p, _door in recorded_qps()["lower"]:
        wd, _, solved, _ = ocp._direct.step(w, p)
        assert solved
        np.testing.assert_allclose(ocp.unpack(wd)[0].sum(axis=1), lower.total, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="fixed"):
        ocp.set_input_sum_bounds(0.5 * lower.total, lower.total)


def test_one_sided_soft_bound_is_masked_not_a_big_number():
    """x_k >= 3 softened, no upper side (masked): the masked ubx = 0 never binds."""
    qp = HpipmOcpQp(nx=[0, 1, 1], nu=[1, 1, 0], nbx=[0, 1, 1], nbu=[0, 0, 0],
                    ng=[0, 0, 0], ns=[0, 1, 1])
    for k in (0, 1):
        qp.stage("B", k)[:] = 1.0
        qp.stage("R", k)[:] = 1.0
    qp.stage("A", 1)[:] = 1.0
    qp.stage("b", 0)[:] = 1.0
    for k in (1, 2):
        qp.stage("lbx", k)[:] = 3.0
        qp.stage("ubx", k)[:] = 0.0
        qp.stage("idxs_rev", k)[:] = 0
        qp.stage("idxs", k)[:] = 0
        for f, v in (("Zl", 2.0), ("Zu", 2.0), ("zl", 1.0), ("zu", 1.0)):
            qp.stage(f, k)[:] = v
        qp.set_bound_mask("ubx", k, [0.0])
    for _ in range(2):  # the mask survives the per-solve set_all
        assert qp.solve() == 0
        # min 0.5 u0^2 + 0.5 u1^2 + sl1^2 + sl1 + ...: x1 = 1 + u0 = 2.75, x2 = 3
        np.testing.assert_allclose(qp.sol["u"][:2], [1.75, 0.25], atol=1e-6)
        np.testing.assert_allclose(qp.sol["x"][:2], [2.75, 3.0], atol=1e-6)
        assert abs(qp.objective - 1.875) < 1e-6


def test_missing_symbol_keeps_the_conic_path(monkeypatch, vehicle, scenario, fresh_ocp_builds):
    monkeypatch.setattr(hpipm_direct, "_LIB", None)
    monkeypatch.setattr(hpipm_direct, "REQUIRED_SYMBOLS",
                        hpipm_direct.REQUIRED_SYMBOLS + ("d_ocp_qp_no_such_symbol",))
    with pytest.raises(HpipmUnavailable, match="d_ocp_qp_no_such_symbol"):
        hpipm_direct.load_hpipm()
    ocp = LowerOcp(vehicle, scenario)
    assert ocp.ocp._direct is None and "direct HPIPM unavailable" in ocp.ocp.qp_backend
    w, p, _ = recorded_qps()["lower"][0]
    x0, u_prev = p[:ocp.ocp.nx], p[ocp.ocp.nx:ocp.ocp.nz]
    assert ocp.ocp.solve(p, x0, u_prev).ok


def _obs_at(sim, t_s):
    return dataclasses.replace(sim.observation(), t_s=t_s)


def test_direct_solve_failure_is_reported_and_served_by_the_fallback_chain(vehicle, scenario):
    """HPIPM stopping at its iteration cap: status says so, the shifted plan is used."""
    params = UpperParams(horizon=4)
    sim = PlantSimulator(vehicle, scenario)
    layer = UpperLayer(vehicle, scenario, params)
    u, st = layer.step(_obs_at(sim, 0.0))
    assert st.fallback == "none"
    failing = UpperOcp(vehicle, scenario, params, SolverOptions(qp_iter_max=1))
    assert failing.ocp._direct is not None
    layer.core.solve = failing.solve_obs
    u, st = layer.step(_obs_at(sim, params.period_s))
    assert st.solver_status == QP_FAILED
    assert st.fallback == SHIFTED_PLAN and np.all(np.isfinite(u))


def test_nan_data_fails_without_exception(vehicle, scenario):
    ocp = LowerOcp(vehicle, scenario).ocp
    w, p, _ = recorded_qps()["lower"][0]
    p = p.copy()
    p[0] = np.nan
    r = ocp.solve(p, p[:ocp.nx], p[ocp.nx:ocp.nz])
    assert not r.ok


def test_cache_is_keyed_by_machine(monkeypatch, tmp_path):
    import casadi as ca
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    x = ca.SX.sym("x")
    f = ca.Function("f_key", [x], [x ** 2])
    here = codegen.compile_library([f], "ev_mpc_key")
    monkeypatch.setattr(codegen, "machine_key", lambda: "another CPU")
    there = codegen.compile_library([f], "ev_mpc_key")
    assert here != there and here.exists() and there.exists()
    assert "-march=native" in codegen.CFLAGS


@pytest.mark.parametrize("layer", ["upper", "lower"])
def test_compiled_qp_data_matches_the_sx_virtual_machine(layer, vehicle, scenario):
    """The generated code (-O3 -march=native -ffast-math) gives the plans of CasADi's SX VM
    on every recorded QP to 1e-7 relative: round-off, amplified by the interior point
    stopping at its loose RTI tolerance (1e-4), three decades below that tolerance."""
    make = ((lambda o: UpperOcp(vehicle, scenario, UPPER, o)) if layer == "upper"
            else (lambda o: LowerOcp(vehicle, scenario, None, o)))
    compiled, vm = make(SolverOptions()).ocp, make(SolverOptions(codegen=False)).ocp
    assert "called through ctypes" in compiled.backend and vm.backend == "SX virtual machine"
    for w, p, _ in recorded_qps()[layer]:
        wc, *_ = compiled._direct.step(w, p)
        wv, *_ = vm._direct.step(w, p)
        assert _rel(compiled.unpack(wc)[0], vm.unpack(wv)[0]) <= 1e-7


@pytest.mark.parametrize("layer", ["upper", "lower"])
def test_reported_violation_bounds_the_violation_of_the_plan(layer, vehicle, scenario):
    """The direct path reports the QP's residual; it bounds the violation computed from w."""
    ocp = (UpperOcp(vehicle, scenario, UPPER) if layer == "upper"
           else LowerOcp(vehicle, scenario)).ocp
    for w, p, _ in recorded_qps()[layer]:
        wd, status, solved, _ = ocp._direct.step(w, p)
        assert solved, status
        exact = ocp._direct.violation(wd, p, p[ocp.nx:ocp.nz])
        assert exact <= ocp._direct.qp_violation() + 1e-12 <= SolverOptions().accept_violation
