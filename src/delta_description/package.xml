<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>delta_description</name>
  <version>0.1.0</version>
  <description>One robot definition of the Delta robot (geometry, inertia, joint names), URDF, kinematics, Jacobians, joint-space dynamics, regressors and reference trajectories. Pure Python/numpy.</description>
  <maintainer email="maintainers@delta-control.example.org">Delta control stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
