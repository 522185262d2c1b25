"""Write, read and recover MCAP bags in the exact layout rosbag2 (Jazzy) writes.

A bag is a directory ``<name>/`` holding ``<name>_0.mcap`` and ``metadata.yaml``
(version 9).  The MCAP file has profile ``ros2``, uncompressed chunks, message
indexes, statistics and a summary; one ``ros2msg`` schema per type; one ``cdr``
channel per topic with metadata ``offered_qos_profiles`` (YAML) and
``topic_type_hash``; messages with sequence 0; and a ``rosbag2`` metadata record
holding ``serialized_metadata``.

Durability: the writer closes a chunk and flushes the file whenever about
``chunk_size`` bytes are pending or ``flush_interval_s`` has passed, so after a
crash (SIGKILL) every completed chunk is on disk and :func:`recover_bag` can
rebuild a valid bag from it.

Log times must be positive: the ``rosbags`` reader skips a chunk whose start time
is 0, so a log time <= 0 (sim clock at t = 0) is written as 1 ns.
"""

from __future__ import annotations

import io
import logging
import os
import shutil
import struct
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, NamedTuple

import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

from .message_definitions import (
    DefinitionNotFoundError,
    MessageDefinition,
    full_definition,
    type_hash as lookup_type_hash,
)

_LOG = logging.getLogger(__name__)

METADATA_VERSION = 9
STORAGE_IDENTIFIER = 'mcap'
SERIALIZATION_FORMAT = 'cdr'
MCAP_MAGIC = b'\x89MCAP0\r\n'
DEFAULT_CHUNK_SIZE = 256 * 1024
DEFAULT_FLUSH_INTERVAL_S = 1.0
_RECORD_HEADER = struct.Struct('<BQ')

QosDict = dict[str, Any]


class BagError(Exception):
    """A bag path or file that cannot be used (message is one line, for the user)."""


class BagMessage(NamedTuple):
    """One recorded message: topic, type, CDR bytes, log and publish time [ns]."""

    topic: str
    type: str
    data: bytes
    log_time: int
    publish_time: int


@dataclass
class TopicInfo:
    """A topic of a bag: its type, offered QoS dicts, type hash, schema and count."""

    name: str
    type: str
    qos_profiles: list[QosDict]
    type_hash: str
    definition: MessageDefinition
    message_count: int = 0
    channel_id: int = field(default=0, repr=False)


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


def definition_or_unknown(type_name: str) -> MessageDefinition:
    """Installed definition of ``type_name``; encoding ``unknown`` if none is installed."""
    try:
        return full_definition(type_name)
    except (DefinitionNotFoundError, ValueError) as err:
        # rosbag2 also records such topics, with an empty definition, rather than drop them.
        _LOG.warning('no message definition for %s (%s); schema left empty', type_name, err)
        return MessageDefinition(type_name, 'unknown', '')


def _ns(value: int) -> dict[str, int]:
    return {'nanoseconds': int(value)}


def _since_epoch(value: int) -> dict[str, int]:
    return {'nanoseconds_since_epoch': int(value)}


class BagWriter:
    """Writer of one rosbag2-layout MCAP bag directory (thread-safe, context manager).

    ``bag_dir`` must not exist; it is created with ``<basename>_0.mcap`` inside.
    ``close()`` finishes the MCAP summary and writes ``metadata.yaml``.
    """

    def __init__(self, bag_dir: str | os.PathLike[str], *,
                 chunk_size: int = DEFAULT_CHUNK_SIZE,
                 flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
                 ros_distro: str | None = None,
                 custom_data: dict[str, str] | None = None) -> None:
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists():
            raise BagError(f'bag directory {str(self.bag_dir)!r} already exists; '
                           'expected a new path')
        if not self.bag_dir.name:
            raise BagError(f'bag directory {str(bag_dir)!r} has no name')
        self.bag_dir.mkdir(parents=True)
        self.file_name = f'{self.bag_dir.name}_0.mcap'
        self._chunk_size = max(1, int(chunk_size))
        self._flush_interval_s = float(flush_interval_s)
        self._ros_distro = ros_distro or os.environ.get('ROS_DISTRO', 'jazzy')
        self._custom_data = dict(custom_data or {})
        self._lock = threading.RLock()
        self._topics: dict[str, TopicInfo] = {}
        self._schema_ids: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._pending_bytes = 0
        self._last_flush = time.monotonic()
        self._closed = False
        self._file = open(self.bag_dir / self.file_name, 'wb')
        # The library never closes a chunk by itself (size limit out of reach): this
        # class does, so that every chunk end is also a file flush.
        self._writer = Writer(self._file, chunk_size=2**62,
                              compression=CompressionType.NONE)
        self._writer.start(profile='ros2', library=f'ev_climate_tools/mcap-python')

    # -- writing -------------------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, qos_profiles: list[QosDict],
                  type_hash: str | None = None,
                  definition: MessageDefinition | None = None) -> None:
        """Register topic ``name`` of ``pkg/msg/Type``; a second call for it is ignored.

        ``type_hash`` defaults to the installed RIHS01 hash, ``definition`` to the
        installed full definition text.
        """
        with self._lock:
            self._check_open()
            if name in self._topics:
                return
            if type_hash is None:
                type_hash = lookup_type_hash(type_name)
            if definition is None:
                definition = definition_or_unknown(type_name)
            schema_id = self._schema_id(type_name, definition)
            metadata = {'offered_qos_profiles': dump_profiles(qos_profiles),
                        'topic_type_hash': type_hash or ''}
            channel_id = self._writer.register_channel(
                topic=name, message_encoding=SERIALIZATION_FORMAT, schema_id=schema_id,
                metadata=metadata)
            self._topics[name] = TopicInfo(name, type_name, list(qos_profiles), type_hash or '',
                                           definition, 0, channel_id)
            self._pending_bytes += len(definition.text) + len(metadata['offered_qos_profiles'])

    def _schema_id(self, type_name: str, definition: MessageDefinition) -> int:
        if type_name not in self._schema_ids:
            self._schema_ids[type_name] = self._writer.register_schema(
                name=type_name, encoding=definition.encoding,
                data=definition.text.encode('utf-8'))
        return self._schema_ids[type_name]

    def has_topic(self, name: str) -> bool:
        """Whether topic ``name`` was registered."""
        with self._lock:
            return name in self._topics

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Write one serialized (CDR) message; log time <= 0 is stored as 1 ns."""
        with self._lock:
            self._check_open()
            info = self._topics.get(topic)
            if info is None:
                raise KeyError(f'topic {topic!r} was not added to the bag')
            log_time = max(1, int(log_time_ns))
            publish_time = log_time if publish_time_ns is None else max(0, int(publish_time_ns))
            self._writer.add_message(channel_id=info.channel_id, log_time=log_time,
                                     data=bytes(data), publish_time=publish_time, sequence=0)
            info.message_count += 1
            self._start_ns = log_time if self._start_ns is None else min(self._start_ns, log_time)
            self._end_ns = max(self._end_ns, log_time)
            self._pending_bytes += len(data) + 31  # payload + message record overhead
            if self._pending_bytes >= self._chunk_size or self._flush_due():
                self._flush_locked()

    def _flush_due(self) -> bool:
        return time.monotonic() - self._last_flush >= self._flush_interval_s

    def flush(self, *, only_if_due: bool = False) -> None:
        """Close the open chunk and flush the file (``only_if_due``: when the interval passed)."""
        with self._lock:
            if self._closed or (only_if_due and not self._flush_due()):
                return
            self._flush_locked()

    def _flush_locked(self) -> None:
        self._writer.flush()
        self._pending_bytes = 0
        self._last_flush = time.monotonic()

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'bag {str(self.bag_dir)!r} is already closed')

    # -- metadata ------------------------------------------------------------------------
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        with self._lock:
            return {name: info.message_count for name, info in self._topics.items()}

    @property
    def message_count(self) -> int:
        """Messages written in total."""
        return sum(self.counts().values())

    def metadata(self) -> dict[str, Any]:
        """rosbag2 BagMetadata (version 9) as a dict, without the top-level wrapper key."""
        with self._lock:
            start = self._start_ns or 0
            duration = self._end_ns - start if self._start_ns is not None else 0
            count = sum(info.message_count for info in self._topics.values())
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
                    for info in self._topics.values()],
                'compression_format': '',
                'compression_mode': '',
                'relative_file_paths': [self.file_name],
                'files': [{'path': self.file_name, 'starting_time': _since_epoch(start),
                           'duration': _ns(duration), 'message_count': count}],
                'custom_data': self._custom_data,
                'ros_distro': self._ros_distro,
            }

    # -- closing -------------------------------------------------------------------------
    def close(self) -> None:
        """Finish the MCAP file (metadata record, summary) and write metadata.yaml; idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            metadata = self.metadata()
            self._writer.flush()
            self._writer.add_metadata('rosbag2', {
                'serialized_metadata': yaml.safe_dump(metadata, sort_keys=False)})
            self._writer.finish()
            self._file.close()
            write_metadata_yaml(self.bag_dir, metadata)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def write_metadata_yaml(bag_dir: Path, metadata: dict[str, Any]) -> None:
    """Write ``metadata.yaml`` atomically (temp file + rename: never half-written)."""
    target = bag_dir / 'metadata.yaml'
    tmp = bag_dir / '.metadata.yaml.tmp'
    tmp.write_text(yaml.safe_dump({'rosbag2_bagfile_information': metadata}, sort_keys=False),
                   encoding='utf-8')
    os.replace(tmp, target)


# -- reading -----------------------------------------------------------------------------
def mcap_files(path: str | os.PathLike[str]) -> list[Path]:
    """The MCAP file(s) of a bag directory (metadata.yaml order) or the file itself."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(f'bag path {str(path)!r} does not exist; expected a bag directory '
                       'or an .mcap file')
    meta = path / 'metadata.yaml'
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text(encoding='utf-8'))['rosbag2_bagfile_information']
            files = [path / Path(p).name for p in info['relative_file_paths']]
        except (yaml.YAMLError, KeyError, TypeError) as err:
            raise BagError(f'metadata.yaml in {str(path)!r} is not valid rosbag2 metadata: '
                           f'{err}') from None
    else:
        files = sorted(path.glob('*.mcap'))
    missing = [str(f) for f in files if not f.is_file()]
    if not files or missing:
        raise BagError(f'bag directory {str(path)!r} holds no readable .mcap file '
                       f'(missing: {missing or "any"})')
    return files


def _topic_info(channel: Channel, schema: Schema | None, count: int) -> TopicInfo:
    type_name = schema.name if schema else ''
    text = schema.data.decode('utf-8', errors='replace') if schema else ''
    try:
        profiles = load_profiles(channel.metadata.get('offered_qos_profiles', ''))
    except (ValueError, yaml.YAMLError):
        profiles = []
    return TopicInfo(channel.topic, type_name, profiles,
                     channel.metadata.get('topic_type_hash', ''),
                     MessageDefinition(type_name, schema.encoding if schema else '', text),
                     count, channel.id)


def bag_topics(path: str | os.PathLike[str]) -> dict[str, TopicInfo]:
    """Topics of a complete bag (directory or .mcap) from the MCAP summary."""
    topics: dict[str, TopicInfo] = {}
    for file in mcap_files(path):
        with open(file, 'rb') as stream:
            try:
                summary = make_reader(stream).get_summary()
            except (McapError, struct.error, ValueError):
                summary = None
        if summary is None:
            raise BagError(f'{str(file)!r} has no summary (truncated?); recover it first')
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        for cid, channel in summary.channels.items():
            info = _topic_info(channel, summary.schemas.get(channel.schema_id),
                               counts.get(cid, 0))
            if channel.topic in topics:
                topics[channel.topic].message_count += info.message_count
            else:
                topics[channel.topic] = info
    return topics


def read_bag(path: str | os.PathLike[str],
             topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Messages of a complete bag (directory or .mcap) in log-time order, per file."""
    selected = list(topics) if topics is not None else None
    for file in mcap_files(path):
        with open(file, 'rb') as stream:
            reader = make_reader(stream)
            for schema, channel, message in reader.iter_messages(topics=selected,
                                                                 log_time_order=True):
                yield BagMessage(channel.topic, schema.name if schema else '',
                                 message.data, message.log_time, message.publish_time)


# -- recovery ----------------------------------------------------------------------------
def _raw_records(stream: io.BufferedIOBase) -> Iterator[tuple[int, bytes]]:
    """(opcode, body) of every complete top-level record; stops at truncation or footer."""
    while True:
        header = stream.read(_RECORD_HEADER.size)
        if len(header) < _RECORD_HEADER.size:
            return
        opcode, length = _RECORD_HEADER.unpack(header)
        body = stream.read(length)
        if len(body) < length:
            return
        yield opcode, body
        if opcode == Opcode.FOOTER:
            return


def _records_of_chunk(body: bytes) -> list[Schema | Channel | Message] | None:
    """Records inside a chunk, or None when the chunk is damaged (bad CRC, bad data)."""
    try:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
        return [r for r in breakup_chunk(chunk, validate_crc=True)
                if isinstance(r, (Schema, Channel, Message))]
    except Exception:  # noqa: BLE001 - any decoding failure means: not a usable chunk
        return None


def _recoverable_records(file: Path) -> Iterator[Schema | Channel | Message]:
    """Schemas, channels and messages of every complete chunk (or loose record) of a file."""
    with open(file, 'rb') as stream:
        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f'{str(file)!r} is not an MCAP file (bad magic)')
        for opcode, body in _raw_records(stream):
            if opcode == Opcode.CHUNK:
                records = _records_of_chunk(body)
                if records is None:
                    _LOG.warning('%s: damaged chunk ends the recovery', file)
                    return
                yield from records
            elif opcode == Opcode.SCHEMA:
                yield Schema.read(ReadDataStream(io.BytesIO(body)))
            elif opcode == Opcode.CHANNEL:
                yield Channel.read(ReadDataStream(io.BytesIO(body)))
            elif opcode == Opcode.MESSAGE:
                yield Message.read(ReadDataStream(io.BytesIO(body)), len(body))
            elif opcode == Opcode.DATA_END:
                return


def _copy_recoverable(file: Path, out: BagWriter) -> int:
    """Copy one file's recoverable messages into ``out``; returns their number."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    copied = 0
    for record in _recoverable_records(file):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif record.channel_id in channels:
            channel = channels[record.channel_id]
            if not out.has_topic(channel.topic):
                info = _topic_info(channel, schemas.get(channel.schema_id), 0)
                out.add_topic(info.name, info.type, info.qos_profiles, info.type_hash,
                              info.definition)
            out.write(channel.topic, record.data, record.log_time, record.publish_time)
            copied += 1
    return copied


def recover_bag(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> int:
    """Rebuild a valid bag at ``dst`` from a possibly truncated bag or .mcap at ``src``.

    Reads record by record, keeps every message of every complete chunk (up to the
    last one before the truncation) and writes them, with their schemas, channels
    and QoS metadata, to a new bag directory ``dst`` (with metadata.yaml).  Returns
    the number of recovered messages.  ``dst`` must not exist; on failure nothing
    is left there.
    """
    files = mcap_files(src)
    if Path(dst).exists():
        raise BagError(f'destination {str(dst)!r} already exists; expected a new path')
    try:
        with BagWriter(dst) as out:
            return sum(_copy_recoverable(file, out) for file in files)
    except BaseException:
        shutil.rmtree(dst, ignore_errors=True)
        raise
