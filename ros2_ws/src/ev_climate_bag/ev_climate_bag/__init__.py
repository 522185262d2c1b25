"""rosbag2-layout MCAP bags, generic (no study code, no physics).

Modules by job: ``records`` (BagError, BagMessage, TopicInfo, format constants),
``metadata`` (metadata.yaml and channel QoS metadata), ``writer`` (BagWriter),
``reader`` (bag_topics, read_bag), ``recovery`` (recover_bag), ``message_definitions``
(rosbag2 schema text, type hashes), ``qos`` (rclpy QoS <-> rosbag2 dicts),
``recorder_node`` (Recorder node + CLI), ``replay`` (Player node + CLI),
``recover_bag`` (recovery CLI).  Only ``qos``, ``recorder_node`` and ``replay`` import rclpy.
"""
