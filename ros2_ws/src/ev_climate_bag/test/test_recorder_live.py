"""Live recording with real rclpy + Fast DDS: publisher node and Recorder in one executor."""

from __future__ import annotations

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import Temperature
from std_msgs.msg import String

from ev_climate_bag.recorder_node import Recorder
from ev_climate_bag.reader import bag_topics, read_bag

N = 200
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture
def graph(ros_context, tmp_path):
    """Publisher node (door events latched before the recorder exists) + executor."""
    pub_node = Node('evt_publisher', context=ros_context)
    pubs = {
        '/plant/cabin_temperature': pub_node.create_publisher(
            Temperature, '/plant/cabin_temperature', RELIABLE),
        '/diagnostics': pub_node.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE),
        '/plant/door': pub_node.create_publisher(String, '/plant/door', LATCHED),
    }
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(pub_node)
    yield pub_node, pubs, executor
    executor.shutdown()
    pub_node.destroy_node()


def test_records_every_message_including_latched(graph, ros_context, tmp_path, wait_for):
    pub_node, pubs, executor = graph
    for i in range(2):
        pubs['/plant/door'].publish(String(data=f'early door {i}'))
    recorder = Recorder(tmp_path / 'live', include=r'/plant/.*|/diagnostics',
                        context=ros_context)
    executor.add_node(recorder)
    spin = lambda: executor.spin_once(timeout_sec=0.02)  # noqa: E731
    assert wait_for(lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()),
                    10.0, spin), 'recorder did not subscribe to every topic'
    # The latched samples reach the late joiner first; publishing more at once could push
    # them out of the depth-10 writer history before the reader asks for them.
    assert wait_for(lambda: recorder.counts().get('/plant/door') == 2, 10.0, spin)
    for i in range(N):
        pubs['/plant/cabin_temperature'].publish(Temperature(temperature=20.0 + i))
        pubs['/diagnostics'].publish(DiagnosticArray(status=[DiagnosticStatus(name=str(i))]))
        pubs['/plant/door'].publish(String(data=f'door {i}'))
        spin()
    expected = {'/plant/cabin_temperature': N, '/diagnostics': N, '/plant/door': N + 2}
    assert wait_for(lambda: recorder.counts() == expected, 10.0, spin), recorder.counts()
    counts = recorder.stop()
    executor.remove_node(recorder)
    recorder.destroy_node()
    assert counts == expected
    bag = tmp_path / 'live'
    with AnyReader([bag]) as reader:
        assert reader.message_count == sum(expected.values())
    doors = [deserialize_message(m.data, String).data
             for m in read_bag(bag, topics=['/plant/door'])]
    assert doors[:3] == ['early door 0', 'early door 1', 'door 0']
    topics = bag_topics(bag)
    assert topics['/plant/door'].qos_profiles[0]['durability'] == 'transient_local'
    assert topics['/plant/door'].type_hash.startswith('RIHS01_')
    temps = list(read_bag(bag, topics=['/plant/cabin_temperature']))
    assert all(m.log_time > 0 and m.publish_time > 0 for m in temps)
    assert all(a.log_time <= b.log_time for a, b in zip(temps, temps[1:]))


def test_include_exclude_filters(ros_context, tmp_path):
    node = Node('evt_filter_probe', context=ros_context)
    recorder = Recorder(tmp_path / 'f', include=r'/plant/.*', exclude=r'/plant/door',
                        context=ros_context)
    try:
        assert recorder.selected('/plant/cabin')
        assert not recorder.selected('/plant/door')
        assert not recorder.selected('/control/coolant_flows')
        assert not recorder.selected('/plant/_hidden')
    finally:
        recorder.destroy_node()
        node.destroy_node()
    assert (tmp_path / 'f' / 'metadata.yaml').is_file()
