"""Short warm scenarios for the graph tests, written as YAML files like a user would."""
from __future__ import annotations

from pathlib import Path

import yaml


def write_scenario(path: Path, duration_s: float = 120.0, door_at_s: float | None = 40.0,
                   door_duration_s: float = 20.0, warm: bool = True, **overrides) -> Path:
    """A short run of the case study's vehicle; ``warm`` starts the cabin near the set point.

    The door opens while the UDDS trace stands still (its first 20 s are a stop; a door in the
    first 20 s is at standstill), so the door physics act as in the case study.
    """
    scenario: dict = {
        "name": "integration_test",
        "ambient_temperature_c": -7.0,
        "drive_cycle": {"name": "udds", "repetitions": 1},
        "duration_s": duration_s,
        "door_events": [] if door_at_s is None else [
            {"time_s": door_at_s, "duration_s": door_duration_s, "section": 4, "passengers_boarding": 1}],
    }
    if warm:
        scenario["initial"] = {"section_c": [22.5, 22.5, 22.0, 22.0], "interior_c": [22.0, 22.0, 21.5, 21.5], "body_c": 15.0, "heated_air_c": 35.0,
                               "coolant_c": [45.0, 40.0, 20.0, 35.0], "battery_c": 12.0, "soc": 0.8}
    scenario.update(overrides)
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    return path
