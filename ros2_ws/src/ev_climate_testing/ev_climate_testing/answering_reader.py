"""A reader in its own process for the replay tests, shaped like a controller.

Subscribes to the given topics keeping only the last ``--depth`` messages (keep last, reliable),
takes each message ``--work-s`` seconds of wall time (a stand-in for a solve), and once every
topic delivered step ``i`` (``std_msgs/String`` data ``'<topic> <i>'``) answers it on
``--answer`` (data ``'ack <i>'``). Like the controller, it subscribes only once a reader of its
answers matched (or ``--gate-timeout-s`` passed). Prints ``ready`` when subscribed; on SIGINT prints the messages taken per
topic as JSON and exits 0.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('--topics', nargs='+', required=True)
    parser.add_argument('--answer', required=True)
    parser.add_argument('--depth', type=int, required=True)
    parser.add_argument('--work-s', type=float, default=0.0)
    parser.add_argument('--gate-timeout-s', type=float, default=5.0,
                        help='subscribe after this long even if no reader of the answers matched')
    args = parser.parse_args()
    stop = {'now': False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = Node('answering_reader', context=context)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=args.depth, reliability=ReliabilityPolicy.RELIABLE)
    answer = node.create_publisher(String, args.answer, qos)  # first, like a controller's commands
    taken = {topic: 0 for topic in args.topics}
    steps: dict[int, set[str]] = {}

    def take(topic: str, msg: String) -> None:
        time.sleep(args.work_s)
        taken[topic] += 1
        step = int(msg.data.rsplit(' ', 1)[1])
        seen = steps.setdefault(step, set())
        seen.add(topic)
        if len(seen) == len(args.topics):
            del steps[step]
            answer.publish(String(data=f'ack {step}'))

    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + args.gate_timeout_s
    while answer.get_subscription_count() == 0 and not stop['now'] and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    for topic in args.topics:
        node.create_subscription(String, topic, lambda msg, topic=topic: take(topic, msg), qos)
    print('ready', flush=True)
    while not stop['now']:
        executor.spin_once(timeout_sec=0.05)
    print(json.dumps(taken), flush=True)
    executor.shutdown()
    node.destroy_node()
    context.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
