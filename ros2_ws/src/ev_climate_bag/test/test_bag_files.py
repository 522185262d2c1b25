"""BagWriter output read back by the mcap reader and the independent rosbags reader; recovery."""

from __future__ import annotations

import shutil
import struct
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from mcap.reader import make_reader
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import Temperature
from std_msgs.msg import String

from ev_climate_bag.qos import dict_to_profile, profile_to_dict
from ev_climate_bag.reader import bag_topics, read_bag
from ev_climate_bag.records import BagError
from ev_climate_bag.recovery import recover_bag
from ev_climate_bag.writer import BagWriter

PKG_ROOT = Path(__file__).resolve().parents[1]
QOS_KEYS = ['history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions']
TOPICS = {
    '/plant/cabin_temperature': ('sensor_msgs/msg/Temperature', Temperature),
    '/diagnostics': ('diagnostic_msgs/msg/DiagnosticArray', DiagnosticArray),
    '/plant/door': ('std_msgs/msg/String', String),
}


def sample(topic: str, i: int):
    """A distinct message for ``topic`` number ``i``."""
    if topic == '/plant/cabin_temperature':
        msg = Temperature(temperature=20.0 + i * 0.01, variance=0.1)
        msg.header.stamp.sec, msg.header.frame_id = i, 'section_4'
        return msg
    if topic == '/diagnostics':
        status = DiagnosticStatus(level=bytes([i % 3]), name=f'mpc{i}',
                                  values=[KeyValue(key='k', value=str(i))])
        return DiagnosticArray(status=[status, status])
    return String(data=f'door {i}')


def write_sample_bag(bag_dir: Path, n: int, chunk_size: int = 4096) -> dict[str, list[bytes]]:
    """Bag of ``n`` messages per topic, first at log time 0 (-> 1 ns); returns the payloads."""
    latched = profile_to_dict(QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    payloads: dict[str, list[bytes]] = {t: [] for t in TOPICS}
    with BagWriter(bag_dir, chunk_size=chunk_size) as writer:
        for topic, (type_name, _) in TOPICS.items():
            qos = latched if topic == '/plant/door' else profile_to_dict(QoSProfile(depth=10))
            writer.add_topic(topic, type_name, [qos])
        for i in range(n):
            for k, topic in enumerate(TOPICS):
                data = serialize_message(sample(topic, i))
                payloads[topic].append(data)
                writer.write(topic, data, i * 10_000_000 + k, i * 10_000_000)
    return payloads


@pytest.fixture
def bag(tmp_path):
    bag_dir = tmp_path / 'run1'
    return bag_dir, write_sample_bag(bag_dir, 300)


def test_layout_and_metadata_yaml(bag):
    bag_dir, payloads = bag
    assert sorted(p.name for p in bag_dir.iterdir()) == ['metadata.yaml', 'run1_0.mcap']
    info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['message_count'] == 900
    assert info['starting_time']['nanoseconds_since_epoch'] == 1
    assert info['relative_file_paths'] == ['run1_0.mcap']
    assert info['files'][0]['message_count'] == 900
    for entry in info['topics_with_message_count']:
        meta = entry['topic_metadata']
        assert entry['message_count'] == 300
        assert meta['serialization_format'] == 'cdr'
        assert isinstance(meta['offered_qos_profiles'], list)
        assert list(meta['offered_qos_profiles'][0]) == QOS_KEYS
        assert meta['type_description_hash'].startswith('RIHS01_')


def test_mcap_records_match_rosbag2(bag):
    bag_dir, _ = bag
    with open(bag_dir / 'run1_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary.statistics.message_count == 900
        assert summary.statistics.chunk_count > 5  # small chunks: many of them
        assert summary.statistics.message_start_time == 1
        assert all(ci.compression == '' for ci in summary.chunk_indexes)
        assert {s.name: s.encoding for s in summary.schemas.values()} == {
            t: 'ros2msg' for t, _ in TOPICS.values()}
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            profiles = yaml.safe_load(channel.metadata['offered_qos_profiles'])
            assert list(profiles[0]) == QOS_KEYS
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        door = next(c for c in summary.channels.values() if c.topic == '/plant/door')
        assert 'transient_local' in door.metadata['offered_qos_profiles']
        assert all(m.sequence == 0 for _, _, m in reader.iter_messages())
        records = list(reader.iter_metadata())
        assert [r.name for r in records] == ['rosbag2']
        serialized = yaml.safe_load(records[0].metadata['serialized_metadata'])
        assert serialized['message_count'] == 900 and serialized['version'] == 9


def test_rosbags_reads_directory_and_deserialises(bag):
    bag_dir, payloads = bag
    seen: dict[str, list[bytes]] = {t: [] for t in TOPICS}
    with AnyReader([bag_dir]) as reader:
        assert reader.message_count == 900
        for connection, timestamp, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            seen[connection.topic].append(bytes(raw))
        assert {c.topic: c.digest for c in reader.connections}['/diagnostics'].startswith('RIHS01')
    assert seen == payloads  # first chunk (log time 1 ns) included


def test_read_bag_round_trip(bag):
    bag_dir, payloads = bag
    messages = list(read_bag(bag_dir))
    assert len(messages) == 900 and messages[0].log_time == 1
    first = deserialize_message(messages[0].data, Temperature)
    assert first.header.frame_id == 'section_4'
    topics = bag_topics(bag_dir)
    assert {t: i.message_count for t, i in topics.items()} == {t: 300 for t in TOPICS}
    restored = dict_to_profile(topics['/plant/door'].qos_profiles[0])
    assert restored.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert restored.reliability == ReliabilityPolicy.RELIABLE


def test_writer_close_idempotent_and_refuses_existing(tmp_path):
    writer = BagWriter(tmp_path / 'b')
    writer.add_topic('/x', 'std_msgs/msg/String', [])
    writer.write('/x', serialize_message(String(data='a')), 0)
    writer.close()
    writer.close()
    with pytest.raises(BagError, match='already closed'):
        writer.write('/x', b'', 5)
    with pytest.raises(BagError, match='already exists'):
        BagWriter(tmp_path / 'b')
    assert next(read_bag(tmp_path / 'b')).log_time == 1


def message_ends(mcap_file: Path) -> list[int]:
    """File offset just past each message record, in file order (chunks from the full file's summary)."""
    data = mcap_file.read_bytes()
    with open(mcap_file, 'rb') as stream:
        indexes = sorted(make_reader(stream).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    ends = []
    for index in indexes:
        # opcode, length; start, end, size, crc; compression string ('' here); records length
        pos = index.chunk_start_offset + 9 + 28 + 4 + 8
        records_end = index.chunk_start_offset + index.chunk_length
        while pos < records_end:
            opcode, length = struct.unpack_from('<BQ', data, pos)
            pos += 9 + length
            if opcode == 0x05:  # message
                ends.append(pos)
    return ends


@pytest.mark.parametrize('fraction', [0.3, 0.75, 0.97])
def test_recover_truncated_mcap_keeps_every_whole_message_before_the_cut(bag, tmp_path, fraction):
    bag_dir, payloads = bag
    source = bag_dir / 'run1_0.mcap'
    data = source.read_bytes()
    cut = int(len(data) * fraction)
    truncated = tmp_path / 'crashed' / 'crashed_0.mcap'
    truncated.parent.mkdir()
    truncated.write_bytes(data[:cut])
    expected = sum(end <= cut for end in message_ends(source))
    assert 0 < expected <= 900
    result = recover_bag(truncated.parent, tmp_path / 'recovered')
    assert result.messages == expected and result.skipped_chunks == []
    with AnyReader([tmp_path / 'recovered']) as reader:
        assert reader.message_count == expected
        raws = [bytes(raw) for _, _, raw in reader.messages()]
    written = [payloads[t][i] for i in range(300) for t in TOPICS]
    assert raws == written[:expected]
    topics = bag_topics(tmp_path / 'recovered')
    assert topics['/plant/door'].qos_profiles[0]['durability'] == 'transient_local'


def test_recover_complete_bag_keeps_everything(bag, tmp_path):
    bag_dir, _ = bag
    assert recover_bag(bag_dir, tmp_path / 'copy').messages == 900


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'ev_climate_bag.recover_bag', *args],
                          capture_output=True, text=True, cwd=PKG_ROOT, timeout=60)


@pytest.mark.slow  # runs the command as a process
def test_recover_cli_errors_are_one_line_exit_2(bag, tmp_path):
    bag_dir, _ = bag
    missing = run_cli(str(tmp_path / 'nope'), str(tmp_path / 'out'))
    not_mcap = tmp_path / 'junk.mcap'
    not_mcap.write_bytes(b'hello world, not an mcap file')
    junk = run_cli(str(not_mcap), str(tmp_path / 'out2'))
    exists = run_cli(str(bag_dir), str(bag_dir))
    for result in (missing, junk, exists):
        assert result.returncode == 2
        assert 'Traceback' not in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / 'out').exists() and not (tmp_path / 'out2').exists()
    ok = run_cli(str(bag_dir), str(tmp_path / 'out3'))
    assert ok.returncode == 0 and 'recovered 900 messages' in ok.stdout


def test_project_message_round_trip_if_built(tmp_path):
    """A built ev_climate_msgs type (Header, fixed arrays) survives the rosbags reader."""
    project_msgs = pytest.importorskip('ev_climate_msgs.msg')
    from ev_climate_bag.message_definitions import DefinitionNotFoundError, full_definition
    try:
        full_definition('ev_climate_msgs/msg/CabinState')
    except DefinitionNotFoundError:
        pytest.skip('ev_climate_msgs importable but its share files are not in the ament index')
    msg = project_msgs.CabinState()
    msg.header.frame_id = 'cabin'
    try:
        data = serialize_message(msg)
    except RuntimeError as err:  # typesupport library of the build not on the loader path
        pytest.skip(f'ev_climate_msgs typesupport not loadable here: {err}')
    with BagWriter(tmp_path / 'proj') as writer:
        writer.add_topic('/plant/cabin', 'ev_climate_msgs/msg/CabinState', [])
        writer.write('/plant/cabin', data, 5)
    with AnyReader([tmp_path / 'proj']) as reader:
        (connection, _, raw), = list(reader.messages())
        assert reader.deserialize(raw, connection.msgtype).header.frame_id == 'cabin'


CUSTOM = {'controller': 'hierarchical', 'cabin_setpoint_c': '22.0', 'scenario_yaml': 'name: short\nduration_s: 60\n'}


def test_recovery_of_a_killed_recording_keeps_its_custom_data(tmp_path):
    """A killed recorder never writes metadata.yaml or the rosbag2 record: the custom_data record at the start survives."""
    with BagWriter(tmp_path / 'run', chunk_size=4096, custom_data=CUSTOM) as writer:
        writer.add_topic('/plant/door', 'std_msgs/msg/String', [])
        for i in range(300):
            writer.write('/plant/door', serialize_message(String(data=f'door {i}')), 1 + i)
    data = (tmp_path / 'run' / 'run_0.mcap').read_bytes()
    killed = tmp_path / 'killed'
    killed.mkdir()
    (killed / 'killed_0.mcap').write_bytes(data[:len(data) // 2])
    result = recover_bag(killed, tmp_path / 'recovered')
    assert 0 < result.messages < 300 and result.custom_data == CUSTOM
    info = yaml.safe_load((tmp_path / 'recovered' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['custom_data'] == CUSTOM


def test_recovery_leaves_out_a_chunk_that_fails_its_crc_and_keeps_the_rest(bag, tmp_path):
    bag_dir, payloads = bag
    source = bag_dir / 'run1_0.mcap'
    with open(source, 'rb') as stream:
        chunks = sorted(make_reader(stream).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    damaged = chunks[3]
    data = bytearray(source.read_bytes())
    data[damaged.chunk_start_offset + damaged.chunk_length - 5] ^= 0x01  # a byte of its last message
    broken = tmp_path / 'broken'
    shutil.copytree(bag_dir, broken)
    (broken / 'run1_0.mcap').write_bytes(bytes(data))
    with open(source, 'rb') as stream:
        lost = sum(1 for _ in make_reader(stream).iter_messages(
            start_time=damaged.message_start_time, end_time=damaged.message_end_time + 1))
    result = recover_bag(broken, tmp_path / 'recovered')
    assert result.skipped_chunks == [f"{str(broken / 'run1_0.mcap')!r} chunk at byte {damaged.chunk_start_offset} "
                                     'fails its CRC']
    assert result.messages == 900 - lost and lost > 0
    recovered = {bytes(m.data) for m in read_bag(tmp_path / 'recovered')}
    assert recovered <= {p for topic in payloads.values() for p in topic}  # only what was written
    info = yaml.safe_load((tmp_path / 'recovered' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['custom_data'] == {}
