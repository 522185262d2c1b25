"""Player republishes a bag (only the selected plant topics) into a subscriber node."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Temperature
from std_msgs.msg import String

from ev_climate_bag.qos import profile_to_dict
from ev_climate_bag.replay import Player
from ev_climate_bag.records import BagError
from ev_climate_bag.writer import BagWriter

PKG_ROOT = Path(__file__).resolve().parents[1]
N = 150
STEP_NS = 5_000_000  # 5 ms of recorded time between steps
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
PLANT = {'/plant/cabin': Temperature, '/plant/door': String}


def make_bag(bag_dir: Path) -> dict[str, list[bytes]]:
    """Plant topics plus a controller topic that the replay must leave out."""
    payloads: dict[str, list[bytes]] = {t: [] for t in [*PLANT, '/control/cmd']}
    with BagWriter(bag_dir) as writer:
        writer.add_topic('/plant/cabin', 'sensor_msgs/msg/Temperature',
                         [profile_to_dict(RELIABLE)])
        writer.add_topic('/plant/door', 'std_msgs/msg/String', [profile_to_dict(LATCHED)])
        writer.add_topic('/control/cmd', 'std_msgs/msg/String', [profile_to_dict(RELIABLE)])
        for i in range(N):
            t = 1_000_000_000 + i * STEP_NS
            for topic, msg in (('/plant/cabin', Temperature(temperature=float(i))),
                               ('/plant/door', String(data=f'door {i}')),
                               ('/control/cmd', String(data=f'cmd {i}'))):
                data = serialize_message(msg)
                payloads[topic].append(data)
                writer.write(topic, data, t, t)
    return payloads


@pytest.fixture
def listener(ros_context):
    """Subscriber node spinning in a thread; records raw payloads per topic and /clock."""
    node = Node('evt_listener', context=ros_context)
    got: dict[str, list[bytes]] = {t: [] for t in [*PLANT, '/control/cmd']}
    clocks: list[int] = []
    for topic, msg_type in [*PLANT.items(), ('/control/cmd', String)]:
        qos = LATCHED if topic == '/plant/door' else RELIABLE
        node.create_subscription(msg_type, topic, got[topic].append, qos, raw=True)
    node.create_subscription(
        Clock, '/clock', lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
        RELIABLE)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield got, clocks
    executor.shutdown()
    thread.join(5)
    node.destroy_node()


def play(bag: Path, ros_context, **kwargs) -> tuple[Player, int, float]:
    player = Player(bag, topics=list(PLANT), context=ros_context, **kwargs)
    try:
        assert player.wait_for_subscribers(10.0)
        start = time.monotonic()
        count = player.play()
        return player, count, time.monotonic() - start
    finally:
        player.destroy_node()


def test_replays_plant_topics_with_clock(tmp_path, ros_context, listener, wait_for):
    got, clocks = listener
    payloads = make_bag(tmp_path / 'bag')
    player, count, _ = play(tmp_path / 'bag', ros_context, as_fast_as_possible=True)
    assert count == 2 * N and player.counts() == {t: N for t in PLANT}
    assert wait_for(lambda: all(len(got[t]) == N for t in PLANT), 10.0)
    assert {t: got[t] for t in PLANT} == {t: payloads[t] for t in PLANT}
    assert got['/control/cmd'] == []
    assert wait_for(lambda: clocks and clocks[-1] == 1_000_000_000 + (N - 1) * STEP_NS, 5.0)
    assert clocks == sorted(clocks) and player.clock_count == N


def test_rate_scales_timing(tmp_path, ros_context, listener, monkeypatch):
    """Each message is due at (log time - first log time) / rate after the start: checked on
    the targets the player waits for (a loaded machine can only make it later, never earlier)."""
    make_bag(tmp_path / 'bag')  # spans 0.745 s of recorded time
    targets: list[int] = []
    wait_until = Player._wait_until
    monkeypatch.setattr(Player, '_wait_until',
                        lambda self, target_ns: (targets.append(target_ns), wait_until(self, target_ns))[1])
    _, count, elapsed = play(tmp_path / 'bag', ros_context, rate=2.0)
    assert count == 2 * N
    offsets = [t - targets[0] for t in targets]  # one target per message after the first
    expected = [(k // 2) * STEP_NS // 2 for k in range(1, 2 * N)]  # message k logs step k // 2
    assert len(targets) == 2 * N - 1 and offsets == expected
    assert elapsed >= (N - 1) * STEP_NS / 2 / 1e9  # it did wait: 0.37 s at rate 2


def test_bad_inputs(tmp_path, ros_context):
    make_bag(tmp_path / 'bag')
    with pytest.raises(BagError, match='not in the bag'):
        Player(tmp_path / 'bag', topics=['/nope'], context=ros_context)
    with pytest.raises(BagError, match='rate'):
        Player(tmp_path / 'bag', rate=0, context=ros_context)
    result = subprocess.run(
        [sys.executable, '-m', 'ev_climate_bag.replay', str(tmp_path / 'missing')],
        capture_output=True, text=True, cwd=PKG_ROOT, timeout=60)
    assert result.returncode == 2 and 'Traceback' not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
