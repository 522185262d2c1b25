"""Readers of complete rosbag2-layout MCAP bags: topics from the summary, messages in order.

A bag cut short (no summary) is refused with a BagError; recover it first
(:func:`~ev_climate_bag.recovery.recover_bag`).
"""

from __future__ import annotations

import os
import struct
from typing import Iterable, Iterator

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Schema

from .message_definitions import MessageDefinition
from .metadata import load_profiles, mcap_files
from .records import BagError, BagMessage, TopicInfo


def topic_info(channel: Channel, schema: Schema | None, count: int) -> TopicInfo:
    """TopicInfo of an MCAP channel and its schema (unreadable QoS metadata -> no profiles)."""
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
            info = topic_info(channel, summary.schemas.get(channel.schema_id),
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
