"""Decoded messages as plain data: nested dicts for YAML (``echo``) and flat rows for CSV.

rosidl_runtime_py (``message_to_ordereddict``, ``message_to_csv``) is not on PyPI; this is the
part of it the tools need, from the fields every generated message class lists. Fixed-size
arrays of numbers become one CSV column per element (``name[0]``, ``name[1]``, ...); variable
sequences and arrays of messages stay one cell (JSON), so every row of a type has the same columns.
"""

from __future__ import annotations

import array
import json
import re
from typing import Any

import numpy as np

__all__ = ['to_data', 'flatten']

_FIXED_ARRAY = re.compile(r'^[a-z0-9_]+\[\d+\]$')  # e.g. double[4]: primitive, fixed size


def _plain(value: Any) -> Any:
    """A field value as YAML/JSON-ready data (messages as dicts, arrays as lists)."""
    if hasattr(value, 'get_fields_and_field_types'):
        return to_data(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (array.array, bytes)):
        return list(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _field(msg: Any, name: str, type_name: str) -> Any:
    value = getattr(msg, name)
    return value[0] if type_name == 'octet' else value  # a byte field is a 1-byte bytes object


def to_data(msg: Any) -> dict[str, Any]:
    """Nested dict of a message, fields in definition order."""
    return {name: _plain(_field(msg, name, t)) for name, t in msg.get_fields_and_field_types().items()}


def flatten(msg: Any, prefix: str = '') -> dict[str, Any]:
    """Flat ``{column: scalar}`` of a message (``header.stamp.sec``, ``section_temperature_c[0]``, ...)."""
    row: dict[str, Any] = {}
    for name, type_name in msg.get_fields_and_field_types().items():
        value = _field(msg, name, type_name)
        key = f'{prefix}{name}'
        if hasattr(value, 'get_fields_and_field_types'):
            row.update(flatten(value, key + '.'))
        elif _FIXED_ARRAY.match(type_name):
            row.update({f'{key}[{i}]': v for i, v in enumerate(_plain(value))})
        elif isinstance(value, (list, tuple, np.ndarray, array.array, bytes)):
            row[key] = json.dumps(_plain(value))
        else:
            row[key] = _plain(value)
    return row
