"""Bag metadata: ``metadata.yaml`` (rosbag2 BagMetadata version 9) and channel QoS strings.

Written by :class:`~ev_climate_bag.writer.BagWriter` (and, verbatim, into the MCAP
``rosbag2`` metadata record), read by every reader: the file list of a bag and the
``custom_data`` a run stores there come from here.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterable

import yaml

from .records import (
    METADATA_VERSION,
    SERIALIZATION_FORMAT,
    STORAGE_IDENTIFIER,
    BagError,
    QosDict,
    TopicInfo,
)

METADATA_FILE = 'metadata.yaml'
_ROOT_KEY = 'rosbag2_bagfile_information'


def dump_profiles(profiles: Iterable[QosDict]) -> str:
    """YAML string of a QoS dict list (channel metadata ``offered_qos_profiles``)."""
    return yaml.safe_dump(list(profiles), default_flow_style=False, sort_keys=False)


def load_profiles(text: str) -> list[QosDict]:
    """QoS dict list of an ``offered_qos_profiles`` YAML string ('' -> [])."""
    loaded = yaml.safe_load(text) if text else None
    if loaded is None:
        return []
    if not isinstance(loaded, list) or not all(isinstance(q, dict) for q in loaded):
        raise ValueError(f'offered_qos_profiles {text[:60]!r} is not a YAML list of mappings')
    return loaded


def _ns(value: int) -> dict[str, int]:
    return {'nanoseconds': int(value)}


def _since_epoch(value: int) -> dict[str, int]:
    return {'nanoseconds_since_epoch': int(value)}


def bag_metadata(topics: Iterable[TopicInfo], start_ns: int | None, end_ns: int, file_name: str,
                 custom_data: dict[str, str], ros_distro: str) -> dict[str, Any]:
    """rosbag2 BagMetadata (version 9) of a one-file bag, without the top-level wrapper key.

    ``start_ns`` is the first log time [ns] (None: no message), ``end_ns`` the last.
    """
    topics = list(topics)
    start = start_ns or 0
    duration = end_ns - start if start_ns is not None else 0
    count = sum(info.message_count for info in topics)
    return {
        'version': METADATA_VERSION,
        'storage_identifier': STORAGE_IDENTIFIER,
        'duration': _ns(duration),
        'starting_time': _since_epoch(start),
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': info.name,
                'type': info.type,
                'serialization_format': SERIALIZATION_FORMAT,
                'offered_qos_profiles': info.qos_profiles,
                'type_description_hash': info.type_hash,
            }, 'message_count': info.message_count}
            for info in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{'path': file_name, 'starting_time': _since_epoch(start),
                   'duration': _ns(duration), 'message_count': count}],
        'custom_data': custom_data,
        'ros_distro': ros_distro,
    }


def write_metadata_yaml(bag_dir: Path, metadata: dict[str, Any]) -> None:
    """Write ``metadata.yaml`` atomically (temp file + rename: never half-written)."""
    target = bag_dir / METADATA_FILE
    tmp = bag_dir / f'.{METADATA_FILE}.tmp'
    tmp.write_text(yaml.safe_dump({_ROOT_KEY: metadata}, sort_keys=False), encoding='utf-8')
    os.replace(tmp, target)


def read_metadata(bag_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a bag directory's ``metadata.yaml``.

    Raises:
        BagError: the directory or its metadata.yaml is missing or malformed.
    """
    bag_dir = Path(bag_dir)
    if not bag_dir.is_dir():
        raise BagError(f'{bag_dir}: no such directory (expected a rosbag2 bag directory)')
    meta_path = bag_dir / METADATA_FILE
    if not meta_path.is_file():
        raise BagError(f'{bag_dir}: not a bag (expected {METADATA_FILE} and <name>_0.mcap inside)')
    try:
        meta = yaml.safe_load(meta_path.read_text(encoding='utf-8'))[_ROOT_KEY]
    except (yaml.YAMLError, KeyError, TypeError) as err:
        raise BagError(f'{meta_path}: not rosbag2 metadata ({type(err).__name__}: {err})') from None
    if not isinstance(meta, dict):
        raise BagError(f'{meta_path}: not rosbag2 metadata (expected a mapping)')
    return meta


def mcap_files(path: str | os.PathLike[str]) -> list[Path]:
    """The MCAP file(s) of a bag directory (metadata.yaml order, else ``*.mcap``) or the file itself.

    A directory without metadata.yaml is a bag whose recorder died: its files are globbed.
    """
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(f'bag path {str(path)!r} does not exist; expected a bag directory '
                       'or an .mcap file')
    if (path / METADATA_FILE).is_file():
        relative = read_metadata(path).get('relative_file_paths')
        if not isinstance(relative, list):
            raise BagError(f'{path / METADATA_FILE}: not rosbag2 metadata '
                           '(expected a relative_file_paths list)')
        files = [path / Path(str(p)).name for p in relative]
    else:
        files = sorted(path.glob('*.mcap'))
    missing = [str(f) for f in files if not f.is_file()]
    if not files or missing:
        raise BagError(f'bag directory {str(path)!r} holds no readable .mcap file '
                       f'(missing: {missing or "any"})')
    return files
