<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>segway</name>
  <version>0.1.0</version>
  <description>
    The segway loop's topic types as ROS 2 messages: the same type names
    (segway::msg::dds_::PlantState_, ...) and the same CDR layout as idl/segway.idl, so that
    ros2 topic list / echo and rosbag2 read the loop when it runs with dds.ros2_naming: true.
    Generated from nothing: tests/scripts/check_ros2_msgs.py checks these files against the IDL
    field by field.
  </description>
  <maintainer email="segway-rt@example.org">segway-rt</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
