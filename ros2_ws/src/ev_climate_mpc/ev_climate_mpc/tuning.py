"""Controller tuning from a YAML file: validated overrides of the layers' parameter models.

A tuning file has up to seven sections, each overriding fields of one model::

    upper: {alpha: 0.7, horizon: 40}          # UpperParams (eq. 4)
    lower: {alpha: [4.0, 1.0, 1.0, 1.0]}      # LowerParams (eq. 5): favour the driver (paper, sec. V)
    activation: {band_k: 0.3}                 # Activation: when the lower layer hands back
    rule: {t_bound_min_c: 10.0}               # RuleParams (eq. 6 + cabin thermostat)
    preview: {preheat_k: 0.5}                 # PreviewParams (hierarchical_preview only)
    comfort: {upper_target: true}             # ComfortParams (hierarchical_comfort only)
    estimator: {door_air_k: 0.5}              # EstimatorParams (the state estimator of measured mode)

Each field's allowed range is declared on its model (e.g. ``upper.alpha`` in [0, 1],
``rule.thermostat_reset_s`` > 0); a mistake is one ``ConfigError`` line naming the field and
the allowed values (``ev_climate_plant.validation``). Each MPC layer's ``period_s`` is at least
the run's plant step (``Scenario.step_s``: a layer cannot act between two published states),
checked when a scenario is given. The airflow bounds and rate limit are hardware (vehicle
file, ``ev_climate_plant.limits``), the same for every controller, and not tunable here.
"""
from __future__ import annotations

from typing import Any

from pydantic import BaseModel

from ev_climate_plant.validation import STRICT_MODEL_CONFIG, ConfigError, read_yaml_mapping, validate_model

from .comfort import ComfortParams
from .lower_layer import Activation
from .estimator import EstimatorParams
from .lower_ocp import LowerParams
from .preview import PreviewParams
from .rule_based import RuleParams
from .upper_ocp import UpperParams


class Tuning(BaseModel):
    """A tuning file: one optional section per parameter model."""

    model_config = STRICT_MODEL_CONFIG

    upper: UpperParams = UpperParams()
    lower: LowerParams = LowerParams()
    activation: Activation = Activation()
    rule: RuleParams = RuleParams()
    preview: PreviewParams = PreviewParams()
    comfort: ComfortParams = ComfortParams()
    estimator: EstimatorParams = EstimatorParams()


#: The sections whose layer acts every ``period_s``.
_PERIODIC = ("upper", "lower")


def load_tuning(path: str | None, scenario: Any = None) -> dict[str, dict[str, Any]]:
    """Validated overrides for ``make_layer``/``make_controller`` from ``path`` ('' or None: none).

    Only the sections and fields the file sets, as plain YAML/JSON values. With ``scenario``,
    the periods in force (the file's or the defaults) must be at least its ``step_s``.
    Raises ConfigError (one line) on any mistake.
    """
    tuning = validate_model(Tuning, read_yaml_mapping(path), path) if path else Tuning()
    if scenario is not None:
        for section in _PERIODIC:
            period = getattr(tuning, section).period_s
            if period < scenario.step_s:
                raise ConfigError(path or "tuning (defaults)", f"{section}.period_s",
                                  f"{period:g} s is shorter than the plant step {scenario.step_s:g} s "
                                  "(the scenario's step_s)", f">= step_s = {scenario.step_s:g} s")
    return {section: getattr(tuning, section).model_dump(exclude_unset=True)
            for section in Tuning.model_fields if section in tuning.model_fields_set}
