"""Recording, replay and recovery of rosbag2-layout MCAP bags for the EV climate project.

Modules: ``message_definitions`` (rosbag2 schema text, type hashes), ``rosbag2_mcap``
(BagWriter, read_bag, recover_bag), ``qos`` (rclpy QoS <-> rosbag2 dicts),
``recorder_node`` (Recorder node + CLI), ``replay`` (Player node + CLI),
``recover_bag`` (recovery CLI).  ROS-free modules import without rclpy.
"""

__all__ = ['message_definitions', 'qos', 'recorder_node', 'replay', 'rosbag2_mcap']
