<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>exo_sim</name>
  <version>0.1.0</version>
  <description>PyBullet plant of the exoskeleton (fixed pelvis, geared actuator model) and its ROS 2 simulator node</description>
  <maintainer email="exo-team@example.com">exo team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>exo_description</exec_depend>
  <exec_depend>exo_graph</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <exec_depend>exo_gait</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-pybullet</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
