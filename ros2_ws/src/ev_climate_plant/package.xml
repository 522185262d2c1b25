<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ev_climate_plant</name>
  <version>0.1.0</version>
  <description>EV integrated thermal management plant (heat pump, coolant loop, battery, vehicle, four-section cabin with door opening) and its simulator node.</description>
  <maintainer email="maintainers@ev-climate.example.org">EV climate maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ev_climate_msgs</exec_depend>
  <!-- plant_node.py also imports ev_climate_ros (topics, conversions, runtime). It is not listed:
       ev_climate_ros depends on this package's pure core (layouts, Observation, validation) and
       colcon refuses a dependency cycle; the workspace always builds both. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
