<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>exo_graph</name>
  <version>0.1.0</version>
  <description>The exoskeleton graph's public contract (topic names, message types, step length, node names, gait modes), its named QoS profiles, message stamps, and the node runtime every executable shares</description>
  <maintainer email="exo-team@example.com">exo team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>exo_description</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
