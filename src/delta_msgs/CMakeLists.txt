cmake_minimum_required(VERSION 3.21)  # 3.21: DIRECTORY property IMPORTED_TARGETS
project(delta_msgs C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TrackingReferenceChunk.msg"
  "msg/ControllerState.msg"
  "msg/PlantGroundTruthChunk.msg"
  "msg/MotionStatus.msg"
  "srv/GetEndpoints.srv"
  DEPENDENCIES std_msgs builtin_interfaces
)

# Must run after rosidl_generate_interfaces(), which imports the targets.
include(cmake/fix_wheel_include_dirs.cmake)
delta_fix_wheel_include_dirs()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
