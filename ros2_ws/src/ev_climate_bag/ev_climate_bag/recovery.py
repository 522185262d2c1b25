"""Recovery of a bag cut short (recorder killed): every complete chunk into a new, valid bag.

Reads the MCAP file record by record (no summary needed), keeps the schemas,
channels and messages of every chunk that decodes with a valid CRC, and stops
at the first damaged or truncated record.
"""

from __future__ import annotations

import io
import logging
import os
import shutil
import struct
from pathlib import Path
from typing import Iterator

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk

from .metadata import mcap_files
from .reader import topic_info
from .records import MCAP_MAGIC, BagError
from .writer import BagWriter

_LOG = logging.getLogger(__name__)

_RECORD_HEADER = struct.Struct('<BQ')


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
                info = topic_info(channel, schemas.get(channel.schema_id), 0)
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
