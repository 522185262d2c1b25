"""Loading: vehicle parameters and scenarios from YAML files, and the packaged defaults.

Every problem (missing file, bad YAML, invalid value) is a one-line ``ConfigError``
(``ev_climate_plant.validation``).
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path

from .scenario import Scenario
from .validation import read_yaml_mapping, validate_model
from .vehicle_params import VehicleParams

#: Packaged defaults, in the package's ``config/`` data folder.
DEFAULT_VEHICLE_FILE = "kona_ev.yaml"
DEFAULT_SCENARIO_FILE = "case_study.yaml"


def packaged_config(name: str) -> str:
    """Path of a file in the package's ``config/`` data folder."""
    return str(resources.files("ev_climate_plant").joinpath("config", name))


def load_vehicle_params(path: str | None = None) -> VehicleParams:
    """Vehicle parameters from a YAML file; ``None`` loads the packaged ``kona_ev.yaml``."""
    path = path or packaged_config(DEFAULT_VEHICLE_FILE)
    return validate_model(VehicleParams, read_yaml_mapping(path), path)


def load_scenario(path: str | None = None) -> Scenario:
    """Scenario from a YAML file; ``None`` loads the packaged ``case_study.yaml``.

    A relative ``drive_cycle.file`` is resolved against the scenario file's folder.
    """
    path = path or packaged_config(DEFAULT_SCENARIO_FILE)
    data = read_yaml_mapping(path)
    dc = data.get("drive_cycle")
    if isinstance(dc, dict) and isinstance(dc.get("file"), str) and not Path(dc["file"]).is_absolute():
        data = {**data, "drive_cycle": {**dc, "file": str(Path(path).parent / dc["file"])}}
    return validate_model(Scenario, data, path)
