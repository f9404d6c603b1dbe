cmake_minimum_required(VERSION 3.16)
project(twokpi_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/EncoderState.msg"
  "msg/ReferenceTrajectory.msg"
  "msg/PendulumState.msg"
  "srv/PlanManeuver.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

# Needed only with the PyPI wheels; harmless with a full ROS install.
include(${CMAKE_CURRENT_SOURCE_DIR}/../../cmake/fix_wheel_include_dirs.cmake OPTIONAL)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
