<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>delta_hardware</name>
  <version>0.1.0</version>
  <description>CiA 402 servo drives over CANopen for the Delta robot, simulated drives, the node delta_hardware.</description>
  <maintainer email="maintainers@delta-control.example.org">Delta control stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>delta_description</exec_depend>
  <exec_depend>delta_msgs</exec_depend>
  <exec_depend>delta_node_common</exec_depend>
  <exec_depend>delta_sim</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-canopen-pip</exec_depend>
  <exec_depend>python3-can</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
