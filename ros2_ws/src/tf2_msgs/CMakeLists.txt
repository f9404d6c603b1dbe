# tf2_msgs is not among the ROS 2 wheels on PyPI. This package builds the one message
# the stack publishes, tf2_msgs/msg/TFMessage, from the same definition as upstream, so
# its type hash and wire format match what RViz and Foxglove expect. With a full ROS
# install, skip this package (colcon build --packages-skip tf2_msgs) and use the real one.
cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

# Needed only with the PyPI wheels; harmless with a full ROS install.
include(${CMAKE_CURRENT_SOURCE_DIR}/../../cmake/fix_wheel_include_dirs.cmake OPTIONAL)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
