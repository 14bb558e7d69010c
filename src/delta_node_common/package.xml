<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>delta_node_common</name>
  <version>0.1.0</version>
  <description>What every node of the Delta stack shares: main(), the spin loop, the lifecycle base, the endpoint report, diagnostics, the topics' QoS and the Fast DDS profile.</description>
  <maintainer email="maintainers@delta-control.example.org">Delta control stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>delta_description</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>delta_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
