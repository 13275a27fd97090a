cmake_minimum_required(VERSION 3.8)
project(ros_sugar_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ComponentStatus.msg"
  "msg/EventTrace.msg"
  "msg/RecoveryAttempt.msg"
  "msg/RecoveryEpisode.msg"
  "srv/ExecuteMethod.srv"
  "srv/HostRequest.srv"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
