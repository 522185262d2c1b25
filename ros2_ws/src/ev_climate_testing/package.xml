<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ev_climate_testing</name>
  <version>0.1.0</version>
  <description>Helpers of the tests of every package: short warm scenarios (objects and YAML files), recorded QPs, bags of pure closed loops, executors of in-process nodes, the graph launcher as a process, a replay test reader. Imports every project package; none imports it.</description>
  <maintainer email="maintainers@ev-climate.example.org">EV climate maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>ev_climate_msgs</exec_depend>
  <exec_depend>ev_climate_plant</exec_depend>
  <exec_depend>ev_climate_mpc</exec_depend>
  <exec_depend>ev_climate_ros</exec_depend>
  <exec_depend>ev_climate_bag</exec_depend>
  <exec_depend>ev_climate_tools</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
