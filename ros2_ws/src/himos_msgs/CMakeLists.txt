cmake_minimum_required(VERSION 3.8)
project(himos_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(nav_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ScoutingObservation.msg"
  "msg/DlcSample.msg"
  "msg/GlobalDirective.msg"
  "msg/GlobalSolveStats.msg"
  "msg/LocalPlan.msg"
  "msg/MissionStatus.msg"
  "msg/BeliefState.msg"
  "msg/NodeState.msg"
  "msg/FleetIntent.msg"
  "msg/FleetHeard.msg"
  "srv/PlanGlobal.srv"
  "action/Survey.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs nav_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
