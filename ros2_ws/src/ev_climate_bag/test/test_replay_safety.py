"""Replay never loses messages silently: it waits for its readers, warns, and flow-controls at full speed."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from ev_climate_bag.qos import profile_to_dict
from ev_climate_bag.writer import BagWriter
from ev_climate_ros.isolation import isolated_environ

N = 6000  # per topic: far more than any history depth of the graph
TOPICS = ('/plant/cabin', '/plant/coolant')


def make_bag(bag: Path) -> None:
    with BagWriter(bag) as writer:
        for topic in TOPICS:
            writer.add_topic(topic, 'std_msgs/msg/String',
                             [profile_to_dict(QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))])
        for i in range(N):
            for topic in TOPICS:
                writer.write(topic, serialize_message(String(data=f'{topic} {i}')), 10**9 + i * 10**6, 10**9 + i * 10**6)


def _replay(bag: Path, env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'ev_climate_bag.replay', str(bag), '--no-clock', *args],
                          env=env, capture_output=True, text=True, timeout=240)


@pytest.mark.integration
def test_as_fast_as_possible_into_a_fresh_recorder_records_every_message(tmp_path: Path, domain_id: int) -> None:
    make_bag(tmp_path / 'bag')
    env = isolated_environ(domain_id)
    recorder = subprocess.Popen([sys.executable, '-m', 'ev_climate_bag.recorder_node', '--out', str(tmp_path / 'copy'),
                                 '--topics', '/plant/.*'], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        result = _replay(tmp_path / 'bag', env, '--as-fast-as-possible', '--expect-subscribers', '1')
    finally:
        recorder.send_signal(signal.SIGINT)
        recorder.wait(60)
    assert result.returncode == 0, result.stderr
    assert f'/plant/cabin: {N} published, 1 readers, acknowledged' in result.stdout
    with open(tmp_path / 'copy' / 'copy_0.mcap', 'rb') as f:
        summary = make_reader(f).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts == {topic: N for topic in TOPICS}


@pytest.mark.integration
def test_expected_subscribers_missing_publishes_nothing_and_exits_1(tmp_path: Path, domain_id: int) -> None:
    make_bag(tmp_path / 'bag')
    result = _replay(tmp_path / 'bag', isolated_environ(domain_id), '--expect-subscribers', '1',
                     '--wait-for-subscribers', '0.5')
    assert result.returncode == 1
    assert 'expected 1 subscribers per topic' in result.stderr and 'nothing published' in result.stderr


@pytest.mark.integration
def test_publishing_into_an_unmatched_topic_is_warned(tmp_path: Path, domain_id: int) -> None:
    make_bag(tmp_path / 'bag')
    result = _replay(tmp_path / 'bag', isolated_environ(domain_id), '--as-fast-as-possible',
                     '--wait-for-subscribers', '0.5')
    assert result.returncode == 0
    for topic in TOPICS:
        assert f'{topic}: publishing with no matched subscriber' in result.stderr
        assert f'{topic}: {N} published, 0 readers' in result.stdout


STEPS = 2000
ANSWER = '/control/ack'
READER_DEPTH = 20  # far fewer than the steps: at full speed unpaced, most would be overwritten


def make_answered_bag(bag: Path) -> None:
    """States of a step on both topics, then the reader's recorded answer, as a controller run records them."""
    qos = [profile_to_dict(QoSProfile(depth=READER_DEPTH, reliability=ReliabilityPolicy.RELIABLE))]
    with BagWriter(bag) as writer:
        for topic in (*TOPICS, ANSWER):
            writer.add_topic(topic, 'std_msgs/msg/String', qos)
        for i in range(STEPS):
            t = 10**9 + i * 10**6
            for topic in TOPICS:
                writer.write(topic, serialize_message(String(data=f'{topic} {i}')), t, t)
            writer.write(ANSWER, serialize_message(String(data=f'ack {i}')), t + 500_000, t + 500_000)


@pytest.mark.integration
def test_as_fast_as_possible_into_a_slow_shallow_reader_in_another_process_loses_nothing(
        tmp_path: Path, domain_id: int) -> None:
    make_answered_bag(tmp_path / 'bag')
    env = isolated_environ(domain_id)
    reader = subprocess.Popen([sys.executable, '-m', 'ev_climate_testing.answering_reader',
                               '--topics', *TOPICS, '--answer', ANSWER, '--depth', str(READER_DEPTH),
                               '--work-s', '0.0005'], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    try:  # the reader subscribes once the replay's answer subscription matched, as a controller does
        result = _replay(tmp_path / 'bag', env, '--as-fast-as-possible', '--topics', *TOPICS,
                         '--expect-subscribers', '1', '--wait-for-subscribers', '60')
    finally:
        reader.send_signal(signal.SIGINT)
        out, err = reader.communicate(timeout=60)
    assert result.returncode == 0, result.stderr
    assert out.splitlines()[0] == 'ready'
    taken = json.loads(out.splitlines()[-1])
    assert taken == {topic: STEPS for topic in TOPICS}, err  # every message taken, none overwritten
    assert f'answers on {ANSWER}: {STEPS} received, {STEPS} recorded, every step answered' in result.stdout
