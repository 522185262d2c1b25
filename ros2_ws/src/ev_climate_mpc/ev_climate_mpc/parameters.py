"""Base of the controllers' tuning models (no ROS imports).

Every tuning class (UpperParams, LowerParams, Activation, RuleParams) is an immutable pydantic
model whose fields carry their allowed ranges; a value outside is a validation error, turned
into one ``ConfigError`` line by ``ev_climate_plant.validation``.
"""
from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, ValidationInfo

from ev_climate_plant.validation import STRICT_MODEL_CONFIG


class Parameters(BaseModel):
    """Frozen, no unknown fields, no NaN or infinity."""

    model_config = STRICT_MODEL_CONFIG

    def updated(self, changes: dict[str, Any]) -> "Parameters":
        """A validated copy with ``changes`` applied."""
        return type(self).model_validate({**self.model_dump(), **changes})


def non_negative_items(values: Any) -> Any:
    """Field check before parsing: every item of a list is a finite number >= 0."""
    if isinstance(values, (list, tuple)):
        for i, v in enumerate(values):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"item {i} is {v!r}, not a finite number >= 0")
    return values


def not_below(other: str):
    """Field check: the value is >= the already validated field ``other`` (e.g. max >= min)."""
    def check(value: float, info: ValidationInfo) -> float:
        low = info.data.get(other)
        if low is not None and value < low:
            raise ValueError(f"{value:g} is below {other} = {low:g}")
        return value
    return check
