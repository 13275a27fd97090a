<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ros_sugar_examples</name>
  <version>0.1.0</version>
  <description>Runnable Sugar recipes, including the flagship demo.</description>
  <maintainer email="sugar-dev@example.com">Sugar developers</maintainer>
  <license>MIT</license>
  <depend>ros_sugar_core</depend>
  <depend>ros_sugar_monitor</depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>python3-attrs</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>ros_sugar_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
