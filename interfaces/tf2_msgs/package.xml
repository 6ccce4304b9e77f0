<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <!-- Jazzy's tf2_msgs/msg/TFMessage alone, for a venv of ROS wheels (PyPI has no tf2_msgs):
       the same name and definition, so the same type hash as every tf publisher and subscriber.
       A ROS install has the real package; colcon never builds this one (../COLCON_IGNORE). -->
  <name>tf2_msgs</name>
  <version>0.36.4</version>
  <description>tf2_msgs/msg/TFMessage (the transforms of /tf and /tf_static) for rclpy from PyPI wheels.</description>
  <maintainer email="maintainers@fivebfive.invalid">fivebfive maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
