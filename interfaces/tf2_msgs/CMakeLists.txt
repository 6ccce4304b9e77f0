# tf2_msgs/msg/TFMessage from a venv's rosidl wheels, for rclpy there (scripts/build-interfaces).
cmake_minimum_required(VERSION 3.5)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

# The wheels' Python targets name the include directories of the interpreter that built them
# (/opt/python/...), which no other machine has; this package's own target finds this venv's.
foreach(dependency geometry_msgs std_msgs builtin_interfaces)
  set_property(TARGET ${dependency}::${dependency}__rosidl_generator_py
    PROPERTY INTERFACE_INCLUDE_DIRECTORIES "")
endforeach()
# rclpy needs the C type supports only: the C++ generators would double the build time.
list(FILTER AMENT_EXTENSIONS_rosidl_generate_idl_interfaces EXCLUDE REGEX "_cpp:")

rosidl_generate_interfaces(${PROJECT_NAME} "msg/TFMessage.msg" DEPENDENCIES geometry_msgs)

ament_package()
