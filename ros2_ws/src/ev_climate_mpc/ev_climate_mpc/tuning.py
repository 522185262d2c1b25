"""Controller tuning from a YAML file: validated overrides of the layers' parameter dataclasses.

A tuning file has up to four sections, each overriding fields of one dataclass::

    upper: {alpha: 0.7, horizon: 40}          # UpperParams (eq. 4)
    lower: {alpha: [4.0, 1.0, 1.0, 1.0]}      # LowerParams (eq. 5): favour the driver (paper, sec. V)
    activation: {band_k: 0.3}                 # Activation: when the lower layer hands back
    rule: {t_bound_min_c: 10.0}               # RuleParams (eq. 6)

Checks: known sections and fields only; numbers finite; integers >= 1; periods > 0; weights,
flows, times and other non-temperature numbers >= 0 (temperatures, ``*_c``, may be negative);
sequences of the default's length. A mistake is a one-line ConfigError naming the field.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import yaml

from ev_climate_plant.config import ConfigError

from .controllers import Activation
from .lower_ocp import LowerParams
from .rule_based import RuleParams
from .upper_ocp import UpperParams

SECTIONS: dict[str, type] = {"upper": UpperParams, "lower": LowerParams, "activation": Activation, "rule": RuleParams}


def load_tuning(path: str | None) -> dict[str, dict[str, Any]]:
    """Overrides for ``make_layer``/``make_controller`` from ``path`` ('' or None: none)."""
    if not path:
        return {}
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ConfigError(path, "(file)", f"cannot be read ({exc.strerror})", "a readable YAML file") from None
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f" at line {line + 1}" if line is not None else ""
        raise ConfigError(path, "(file)", f"is not valid YAML{where}", "a YAML mapping") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(path, "(file)", "is not a mapping", f"sections {', '.join(SECTIONS)}")
    return {section: _section(path, section, values) for section, values in data.items()}


def _section(path: str, section: str, values: Any) -> dict[str, Any]:
    if section not in SECTIONS:
        raise ConfigError(path, str(section), "is not a tuning section", ", ".join(SECTIONS))
    if not isinstance(values, dict):
        raise ConfigError(path, section, "is not a mapping", "field: value pairs")
    fields = {f.name: f for f in dataclasses.fields(SECTIONS[section])}
    checked = {}
    for name, value in values.items():
        if name not in fields:
            raise ConfigError(path, f"{section}.{name}", "is not a field", ", ".join(fields))
        checked[name] = _value(path, f"{section}.{name}", fields[name].default, value)
    return checked


def _value(path: str, where: str, default: Any, value: Any) -> Any:
    """``value`` checked against the type and sign rules of the field's ``default``."""
    if isinstance(default, (tuple, list)):
        if not isinstance(value, (list, tuple)) or len(value) != len(default):
            raise ConfigError(path, where, f"{value!r} is not allowed", f"a list of {len(default)} numbers")
        return tuple(_value(path, f"{where}[{i}]", d, v) for i, (d, v) in enumerate(zip(default, value)))
    if isinstance(default, bool) or not isinstance(default, (int, float)):
        return value
    number_ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if isinstance(default, int):
        if not (number_ok and float(value).is_integer() and value >= 1):
            raise ConfigError(path, where, f"{value!r} is not allowed", "an integer >= 1")
        return int(value)
    if where.endswith("period_s"):  # a layer period of 0 s would never advance its plan
        if not (number_ok and value > 0):
            raise ConfigError(path, where, f"{value!r} is not allowed", "a finite number > 0")
    elif where.endswith("_c"):     # temperatures may be negative
        if not number_ok:
            raise ConfigError(path, where, f"{value!r} is not allowed", "a finite number")
    elif not (number_ok and value >= 0):
        raise ConfigError(path, where, f"{value!r} is not allowed", "a finite number >= 0")
    return float(value)
