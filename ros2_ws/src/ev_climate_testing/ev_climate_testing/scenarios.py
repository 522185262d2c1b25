"""Short warm ``Scenario`` objects for the pure closed loops (door 4 open 60-80 s) and the tests' upper horizon."""
from __future__ import annotations

from ev_climate_plant.loading import load_scenario, load_vehicle_params
from ev_climate_plant.scenario import Scenario

DOOR_OPEN_S = 60.0
DOOR_DURATION_S = 20.0


def short_scenario(duration_s: float = 200.0, door: bool = True) -> Scenario:
    """Default scenario shortened, warm start near set point, door 4 opens at 60 s for 20 s."""
    data = load_scenario().model_dump()
    data["drive_cycle"]["repetitions"] = 1
    data.update(
        duration_s=duration_s,
        door_events=[dict(time_s=DOOR_OPEN_S, duration_s=DOOR_DURATION_S, section=4,
                          passengers_boarding=1)] if door else [],
        initial=dict(section_c=[22.5] * 4, interior_c=[22.0] * 4, body_c=12.0, heated_air_c=40.0,
                     coolant_c=[50.0, 45.0, 40.0, 45.0], battery_c=14.0, soc=0.8),
    )
    return Scenario.model_validate(data)


#: Smaller upper horizon keeps the test suite fast; the structure is the same.
FAST = {"upper": {"horizon": 12}}
