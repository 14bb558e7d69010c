<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>delta_bringup</name>
  <version>0.1.0</version>
  <description>Process supervision and graph discovery: starts the stack as child processes on a private ROS domain (scripts/bringup.py) and observes the run.</description>
  <maintainer email="maintainers@delta-control.example.org">Delta control stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>delta_control</exec_depend>
  <exec_depend>delta_description</exec_depend>
  <exec_depend>delta_hardware</exec_depend>
  <exec_depend>delta_msgs</exec_depend>
  <exec_depend>delta_ident</exec_depend>
  <exec_depend>delta_node_common</exec_depend>
  <exec_depend>delta_sim</exec_depend>
  <exec_depend>delta_viz</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
