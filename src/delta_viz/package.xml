<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>delta_viz</name>
  <version>0.1.0</version>
  <description>The Delta robot for viewers: robot description and markers for RViz and Foxglove (node delta_markers), a live 3D view in the browser (node delta_view).</description>
  <maintainer email="maintainers@delta-control.example.org">Delta control stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>delta_description</exec_depend>
  <exec_depend>delta_msgs</exec_depend>
  <exec_depend>delta_node_common</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <test_depend>python3-playwright-pip</test_depend>
  <exec_depend>python3-viser-pip</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
