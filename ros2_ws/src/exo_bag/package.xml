<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>exo_bag</name>
  <version>0.1.0</version>
  <description>rosbag2-compatible MCAP bags (ROS 2 Jazzy): writer, reader, recovery, QoS and metadata YAML, the recorder and player executables and the ros2 bag verb</description>
  <maintainer email="exo-team@example.com">exo team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>exo_graph</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <!-- the mcap Python library (PyPI mcap, pinned in requirements.txt) -->
  <exec_depend>python3-mcap</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
