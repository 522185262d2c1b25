"""Full message definition text and type hashes, as rosbag2 stores them in MCAP schemas.

Mirrors rosbag2_cpp's ``LocalMessageDefinitionSource`` (Jazzy): the root type's
``.msg`` file verbatim, then every non-primitive field type it depends on,
depth-first, each only once, dependencies of one file in sorted order.  Each
dependency is appended as ``"\\n" + "=" * 80 + "\\nMSG: " + name + "\\n" + text``
where ``name`` is spelled as in the field (``builtin_interfaces/Time``), a bare
name getting the current package as prefix (so ``Header`` inside std_msgs is
``std_msgs/Header``).  When a type has no ``.msg`` file (an ``.idl``-only
interface) the ``.idl`` files are used with ``IDL:`` separators and encoding
``ros2idl``, as rosbag2 does.

Files are located through the ament index: ``<prefix>/share/<pkg>/msg/<Type>.msg``;
the RIHS01 type hash is read from ``<Type>.json`` next to it.
"""

from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

SEPARATOR = '=' * 80

# rosbag2's list plus wstring, which rosidl accepts and rosbag2 would mistake for a type.
PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})

_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_RE = re.compile(rf'^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$')
_IDL_INCLUDE_RE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')


class DefinitionNotFoundError(LookupError):
    """No interface file for a type is installed in any ament prefix."""


@dataclass(frozen=True)
class MessageDefinition:
    """A schema as rosbag2 writes it: encoding (``ros2msg``/``ros2idl``) and full text."""

    type_name: str
    encoding: str
    text: str


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """Split ``pkg/Type`` or ``pkg/msg/Type`` into (package, namespace, type)."""
    match = _TYPE_RE.match(type_name)
    if match is None:
        raise ValueError(
            f'type name {type_name!r} is not of the form pkg/msg/Type or pkg/Type')
    package, namespace, name = match.groups()
    return package, namespace or 'msg', name


def package_share(package: str) -> Path:
    """Share directory of ``package``: the ament index, then the interpreter's prefix.

    ROS from PyPI wheels installs every interface into the venv prefix, which a sourced
    workspace's ``AMENT_PREFIX_PATH`` may not list (or nothing is sourced at all).
    """
    if os.environ.get('AMENT_PREFIX_PATH'):
        try:
            return Path(get_package_share_directory(package))
        except PackageNotFoundError:
            pass
    marker = Path(sys.prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
    if marker.is_file():
        return Path(sys.prefix) / 'share' / package
    raise DefinitionNotFoundError(
        f'package {package!r} is in neither AMENT_PREFIX_PATH nor {sys.prefix}')


def interface_path(type_name: str, extension: str) -> Path:
    """Installed path of ``type_name``'s interface file with ``extension`` (``.msg`` ...)."""
    package, namespace, name = split_type_name(type_name)
    path = package_share(package) / namespace / f'{name}{extension}'
    if not path.is_file():
        raise DefinitionNotFoundError(f'no {extension} file for type {type_name!r} at {path}')
    return path


def field_type_of_line(line: str) -> str | None:
    """Base type of a ``.msg`` field or constant line, or None for comments/blank lines.

    ``float64[4] x`` -> ``float64``, ``Foo[<=3] f`` -> ``Foo``, ``string<=8 s`` ->
    ``string``; constants (``byte OK=0``) and defaults (``int32 a 5``) keep their type.
    """
    tokens = line.split(None, 1)
    if len(tokens) < 2 or tokens[0].startswith('#'):
        return None
    base = tokens[0].split('[', 1)[0]
    return base.split('<=', 1)[0]


def msg_dependencies(text: str, package: str) -> set[str]:
    """Non-primitive types referenced by a ``.msg`` text; bare names get ``package/``."""
    deps: set[str] = set()
    for line in text.splitlines():
        base = field_type_of_line(line)
        if base is None or base in PRIMITIVE_TYPES:
            continue
        deps.add(base if '/' in base else f'{package}/{base}')
    return deps


def idl_dependencies(text: str) -> set[str]:
    """Types ``#include``d by an ``.idl`` text (``pkg/msg/Type``)."""
    return set(_IDL_INCLUDE_RE.findall(text))


@lru_cache(maxsize=None)
def _load(type_name: str, extension: str) -> tuple[str, frozenset[str]]:
    """Text and dependency set of one interface file (cached: files do not change)."""
    text = interface_path(type_name, extension).read_text(encoding='utf-8')
    if extension == '.msg':
        deps = msg_dependencies(text, split_type_name(type_name)[0])
    else:
        deps = idl_dependencies(text)
    return text, frozenset(deps)


def _delimiter(type_name: str, tag: str) -> str:
    return f'{SEPARATOR}\n{tag}: {type_name}\n'


def _append_recursive(type_name: str, extension: str, tag: str, seen: set[str],
                      depth: int) -> str:
    """Text of ``type_name`` followed by its not-yet-seen dependencies, depth-first."""
    if depth <= 0:
        raise RecursionError(f'definition of {type_name!r} nests too deeply')
    text, deps = _load(type_name, extension)
    parts = [text]
    for dep in sorted(deps):
        if dep in seen:
            continue
        seen.add(dep)
        parts.append('\n' + _delimiter(dep, tag) + _append_recursive(
            dep, extension, tag, seen, depth - 1))
    return ''.join(parts)


@lru_cache(maxsize=None)
def full_definition(type_name: str) -> MessageDefinition:
    """Full ``ros2msg`` (or ``ros2idl`` fallback) definition of ``pkg/msg/Type``."""
    split_type_name(type_name)
    max_depth = 50  # rosbag2's ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH
    try:
        text = _append_recursive(type_name, '.msg', 'MSG', set(), max_depth)
        return MessageDefinition(type_name, 'ros2msg', text)
    except DefinitionNotFoundError:
        # rosbag2 falls back to IDL for the whole tree, the root prefixed with a delimiter.
        text = _delimiter(type_name, 'IDL') + _append_recursive(
            type_name, '.idl', 'IDL', set(), max_depth)
        return MessageDefinition(type_name, 'ros2idl', text)


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """RIHS01 hash of ``pkg/msg/Type`` from its installed ``.json``, or '' if unknown."""
    package, namespace, name = split_type_name(type_name)
    try:
        path = interface_path(type_name, '.json')
    except DefinitionNotFoundError:
        return ''
    full_name = f'{package}/{namespace}/{name}'
    for entry in json.loads(path.read_text(encoding='utf-8')).get('type_hashes', []):
        if entry.get('type_name') == full_name:
            return str(entry.get('hash_string', ''))
    return ''
