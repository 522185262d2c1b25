"""Controller tuning files: validation, and the paper's suggestion of a larger driver weight."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from ev_climate_mpc.closed_loop import run_closed_loop
from ev_climate_mpc.tuning import load_tuning
from ev_climate_plant.config import ConfigError, load_scenario, load_vehicle_params


def _write(tmp_path, text: str) -> str:
    path = tmp_path / "tuning.yaml"
    path.write_text(text)
    return str(path)


def test_a_valid_file_becomes_layer_overrides(tmp_path) -> None:
    path = _write(tmp_path, "upper: {alpha: 0.7, horizon: 40}\nlower: {alpha: [4, 1, 1, 1]}\nrule: {t_bound_min_c: -5}\n")
    assert load_tuning(path) == {"upper": {"alpha": 0.7, "horizon": 40}, "lower": {"alpha": (4.0, 1.0, 1.0, 1.0)},
                                 "rule": {"t_bound_min_c": -5.0}}
    assert load_tuning("") == {} and load_tuning(None) == {}


@pytest.mark.parametrize("text, field, expected", [
    ("uper: {alpha: 0.5}\n", "uper", "upper, lower, activation, rule"),
    ("upper: {alpah: 0.5}\n", "upper.alpah", "alpha"),
    ("upper: {horizon: 2.5}\n", "upper.horizon", "an integer >= 1"),
    ("upper: {horizon: 0}\n", "upper.horizon", "an integer >= 1"),
    ("upper: {period_s: 0}\n", "upper.period_s", "> 0"),
    ("lower: {beta: -1}\n", "lower.beta", ">= 0"),
    ("lower: {beta: .nan}\n", "lower.beta", ">= 0"),
    ("lower: {alpha: [1, 1, 1]}\n", "lower.alpha", "a list of 4 numbers"),
    ("lower: {alpha: [1, 1, .inf, 1]}\n", "lower.alpha[2]", ">= 0"),
    ("rule: {t_bound_min_c: abc}\n", "rule.t_bound_min_c", "a finite number"),
    ("upper: [1, 2]\n", "upper", "field: value pairs"),
    ("upper: {alpha: 0.5\n", "(file)", "a YAML mapping"),
])
def test_each_mistake_is_one_line_naming_the_field(tmp_path, text: str, field: str, expected: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_tuning(_write(tmp_path, text))
    message = str(err.value)
    assert "\n" not in message and field in message and expected in message


def test_missing_file_is_a_config_error(tmp_path) -> None:
    with pytest.raises(ConfigError, match="cannot be read"):
        load_tuning(str(tmp_path / "nope.yaml"))


def test_a_larger_driver_weight_protects_section_1(tmp_path) -> None:
    """Paper, sec. V: a larger alpha_1 in eq. (5) keeps the driver's section warmer.

    Starts from the case study's state 10 s before its door opens (read from its bag).
    """
    scenario_file = tmp_path / "s.yaml"
    scenario_file.write_text(yaml.safe_dump({
        "name": "driver_weight", "ambient_temperature_c": -7.0, "duration_s": 200.0,
        "drive_cycle": {"name": "udds", "repetitions": 1},
        "initial": {"section_c": [23.8, 23.2, 22.4, 22.3], "body_c": -3.7, "heated_air_c": 37.8,
                    "coolant_c": [50.9, 41.5, 46.7, 45.9], "battery_c": 17.9, "soc": 0.72},
        "door_events": [{"time_s": 10.0, "duration_s": 25.0, "section": 4, "passengers_boarding": 1}]}))
    vehicle, scenario = load_vehicle_params(), load_scenario(str(scenario_file))
    lowest = {}
    for name, tuning in (("equal", {}), ("driver", {"lower": {"alpha": (4.0, 1.0, 1.0, 1.0)}})):
        x = np.asarray(run_closed_loop("hierarchical", vehicle, scenario, **tuning)["x"])
        lowest[name] = (x[10:, 5].min(), x[10:, 8].min())  # sections 1 and 4 after the door opened
    assert lowest["driver"][0] > lowest["equal"][0] + 0.2       # driver kept > 0.2 K warmer
    assert abs(lowest["driver"][1] - lowest["equal"][1]) < 0.1  # at no cost to the door section
