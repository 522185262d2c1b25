<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS defaults of the project's runs and tests (ev_climate_ros.isolation sets
  FASTRTPS_DEFAULT_PROFILES_FILE to this file unless the user set their own).

  Reliable writers: heartbeat every 50 ms instead of Fast DDS's 3 s. A reader acknowledges
  what it received only when a heartbeat asks, so a node waiting for its last messages to
  be acknowledged before it exits (ev_climate_ros.runtime.wait_for_deliveries) waited up to
  3 s: measured 2.3-2.7 s at the end of every case-study run, 20-30 ms with this profile.
  Source: Fast DDS documentation, "WriterTimes" (heartbeatPeriod, default 3 s) and "XML
  profiles" (default profiles, FASTRTPS_DEFAULT_PROFILES_FILE).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="ev_climate_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
