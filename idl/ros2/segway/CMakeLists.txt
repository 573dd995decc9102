# The ROS 2 interface package of the segway loop (build it in a ROS 2 workspace: colcon build).
# Not part of the project's own build: the project speaks DDS directly, and this package only
# lets ROS 2 tools name and decode what is on the wire with dds.ros2_naming: true.
cmake_minimum_required(VERSION 3.8)
project(segway)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/PlantState.msg"
  "msg/VoltageCommand.msg"
  "msg/DriveSetpoint.msg"
  "msg/SafetyStatus.msg")

ament_export_dependencies(rosidl_default_runtime)
ament_package()
