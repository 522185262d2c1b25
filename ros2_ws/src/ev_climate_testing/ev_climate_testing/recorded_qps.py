"""Recorded QPs: the linearisation points (guess w, parameters p) of every solve of both layers
over one hierarchical closed loop of the short scenario (door 4 open 60-80 s), labelled by the
door state. Generated from the current OCPs at first use (no frozen data: a change of the
plant's or the predictors' state vectors changes the recorded QPs with them)."""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from ev_climate_mpc.ocp.spec import SolverOptions

#: Tight QP tolerance for the comparison (both paths solve to it).
TIGHT = SolverOptions(qp_tol=1e-10, hpipm_mode="robust", qp_iter_max=100)


@lru_cache(maxsize=1)
def recorded_qps() -> dict[str, list[tuple[np.ndarray, np.ndarray, bool]]]:
    """``{"upper": [(w, p, door_open), ...], "lower": [...]}`` from one hierarchical loop with
    the tests' short upper horizon (``ev_climate_testing.scenarios.FAST``), default solvers."""
    from ev_climate_mpc.registry import make_controller
    from ev_climate_plant.loading import load_vehicle_params
    from ev_climate_plant.simulator import PlantSimulator
    from .scenarios import FAST, short_scenario

    vehicle, scenario = load_vehicle_params(), short_scenario()
    sim = PlantSimulator(vehicle, scenario)
    ctrl = make_controller("hierarchical", vehicle, scenario, **FAST)
    out: dict[str, list] = {"upper": [], "lower": []}
    door = [False]

    def record(layer: str, ocp) -> None:
        solve = ocp.solve

        def recording(p, x0, u_prev):
            guess = ocp.initial_guess(x0, u_prev) if ocp._guess is None else ocp._guess
            out[layer].append((guess.copy(), np.array(p, float), door[0]))
            return solve(p, x0, u_prev)
        ocp.solve = recording  # this instance only

    record("upper", ctrl.upper.ocp.ocp)
    record("lower", ctrl.lower.ocp.ocp)
    while not sim.done:
        obs = sim.observation()
        door[0] = bool(np.any(obs.door_open))
        u, _ = ctrl.step(obs)
        sim.step(u)
    return out
