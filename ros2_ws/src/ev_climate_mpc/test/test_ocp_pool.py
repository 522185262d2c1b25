"""Built OCPs are reused across runs of one process, lent to one layer at a time, and a run on a
reused OCP is the run on a fresh one."""
from __future__ import annotations

import gc

import numpy as np
import pytest

from ev_climate_mpc.closed_loop import run_closed_loop
from ev_climate_mpc.lower_ocp import LowerOcp, LowerParams
from ev_climate_mpc.ocp.pool import OCP_POOL, OcpPool, build_key
from ev_climate_mpc.upper_ocp import UpperOcp, UpperParams

from ev_climate_testing.scenarios import FAST


@pytest.mark.slow  # builds the OCPs of several layers
def test_a_later_layer_takes_the_built_ocp_and_two_live_layers_never_share(vehicle, scenario) -> None:
    gc.collect()
    OCP_POOL.clear()
    first = UpperOcp(vehicle, scenario, UpperParams(horizon=12))
    built = OCP_POOL.builds
    second = UpperOcp(vehicle, scenario, UpperParams(horizon=12))   # the first is still alive
    assert OCP_POOL.builds == built + 1 and second.ocp is not first.ocp
    kept = first.ocp
    del first
    gc.collect()
    third = UpperOcp(vehicle, scenario, UpperParams(horizon=12))
    assert third.ocp is kept and OCP_POOL.builds == built + 1
    # Another tuning is another build.
    UpperOcp(vehicle, scenario, UpperParams(horizon=10))
    assert OCP_POOL.builds == built + 2
    del second, third


def test_the_key_holds_every_build_input(vehicle, scenario) -> None:
    base = build_key("LowerOcp", vehicle, LowerParams(), np.zeros(4), 0.1)
    assert base == build_key("LowerOcp", vehicle, LowerParams(), np.zeros(4), 0.1)
    assert base != build_key("LowerOcp", vehicle.model_copy(update={"door_flow_factor": 0.3}), LowerParams(),
                             np.zeros(4), 0.1)
    assert base != build_key("LowerOcp", vehicle, LowerParams(beta=11.0), np.zeros(4), 0.1)
    assert base != build_key("LowerOcp", vehicle, LowerParams(), np.zeros(4), 0.1 + 1e-16)
    assert base != build_key("UpperOcp", vehicle, LowerParams(), np.zeros(4), 0.1)


@pytest.mark.slow  # two closed loops
def test_a_run_on_reused_ocps_is_the_run_on_fresh_ones(vehicle, scenario) -> None:
    gc.collect()
    OCP_POOL.clear()
    fresh = run_closed_loop("hierarchical", vehicle, scenario, **FAST)
    gc.collect()
    reuses = OCP_POOL.reuses
    again = run_closed_loop("hierarchical", vehicle, scenario, **FAST)
    assert OCP_POOL.reuses >= reuses + 2            # both layers' OCPs came from the pool
    for name in ("x", "u", "upper_solve_count", "lower_solve_count"):
        np.testing.assert_array_equal(again[name], fresh[name])


def test_the_pool_keeps_a_bounded_number_of_keys() -> None:
    class Owner:
        pass

    class Built:
        def reset(self) -> None:
            pass

    pool = OcpPool(max_keys=2)
    for k in range(4):
        owner = Owner()
        pool.acquire(f"k{k}", Built, owner)
        del owner
    gc.collect()
    assert len(pool._free) == 2 and pool.builds == 4


@pytest.mark.slow  # the recorded QPs of a hierarchical closed loop
def test_an_ocp_that_failed_a_solve_is_not_lent_again(vehicle, scenario) -> None:
    from ev_climate_testing.recorded_qps import recorded_qps

    gc.collect()
    OCP_POOL.clear()
    lower = LowerOcp(vehicle, scenario)
    ocp = lower.ocp
    _w, p, _ = recorded_qps()["lower"][0]
    p = p.copy()
    p[0] = np.nan
    assert not ocp.solve(p, p[:ocp.nx], p[ocp.nx:ocp.nz]).ok
    del lower
    gc.collect()
    assert LowerOcp(vehicle, scenario).ocp is not ocp
