"""The generic pydantic -> ConfigError translator on models it has never heard of."""
from __future__ import annotations

from typing import Annotated

import pytest
from pydantic import BaseModel, field_validator

from ev_climate_plant.validation import (
    FRACTIONS_EXPECTED, STRICT_MODEL_CONFIG, ConfigError, Expected, check_fractions, documented,
    validate_model,
)


class Nozzle(BaseModel):
    model_config = STRICT_MODEL_CONFIG

    diameter_mm: float = documented("nozzle diameter [mm]", 1.0, gt=0, le=5)


class Sprinkler(BaseModel):
    """A toy model: no field name of it appears in the translator."""

    model_config = STRICT_MODEL_CONFIG

    pressure_bar: float = documented("supply pressure [bar]", ge=1, lt=10)
    zone_shares: Annotated[list[float], Expected(FRACTIONS_EXPECTED)] = documented(
        "water share per zone [-]", [0.5, 0.5, 0.0], min_length=3, max_length=3)
    nozzles: list[Nozzle] = documented("nozzles", [])
    timer_s: int | None = documented("timer [s]", None, ge=0)

    @field_validator("zone_shares")
    @classmethod
    def _shares(cls, v: list[float]) -> list[float]:
        check_fractions(v, "zone_shares")
        return v


def _error(data: dict) -> str:
    with pytest.raises(ConfigError) as info:
        validate_model(Sprinkler, data, "garden.yaml")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("garden.yaml: ")
    return msg


@pytest.mark.parametrize("data,expected", [
    ({"pressure_bar": 12}, "pressure_bar: Input should be less than 10 (got 12) (expected a finite number in [1, 10))"),
    ({}, "pressure_bar: required field is missing (expected a finite number in [1, 10))"),
    ({"pressure_bar": 2, "zone_shares": [0.5, 0.6, 0.0]},
     "zone_shares: zone_shares sums to 1.1, must sum to 1 (got [0.5, 0.6, 0.0]) (expected 3 fractions in [0, 1] summing to 1)"),
    ({"pressure_bar": 2, "nozzles": [{"diameter_mm": 9}]},
     "nozzles[0].diameter_mm: Input should be less than or equal to 5 (got 9) (expected a finite number in (0, 5])"),
    ({"pressure_bar": 2, "nozzles": [{"diametre_mm": 1}]},
     "nozzles[0].diametre_mm: unknown key 'diametre_mm', did you mean 'diameter_mm'? (expected one of: diameter_mm)"),
    ({"pressure_bar": 2, "nozzles": 3},
     "nozzles: Input should be a valid list (got 3) (expected a list of {diameter_mm})"),
    ({"pressure_bar": 2, "timer_s": "soon"}, "(expected an integer >= 0 or null)"),
    ({"pressure_bar": float("nan")}, "pressure_bar: nan is not a finite number (expected a finite number in [1, 10))"),
])
def test_expected_values_come_from_the_field_metadata(data, expected):
    assert expected in _error(data)


def test_valid_data_passes_through():
    s = validate_model(Sprinkler, {"pressure_bar": 3, "nozzles": [{}]}, "garden.yaml")
    assert s.nozzles[0].diameter_mm == 1.0 and s.zone_shares == [0.5, 0.5, 0.0]
