cmake_minimum_required(VERSION 3.0.2)
project(assembly_line_nav)

find_package(catkin REQUIRED COMPONENTS
  message_generation
  std_msgs
  geometry_msgs
)

catkin_python_setup()

add_message_files(
  FILES
  WheelCommands.msg
  WheelSurfaceVelocity.msg
  SurfaceVelocityArray.msg
  OpticalFlowRaw.msg
)

generate_messages(
  DEPENDENCIES
  std_msgs
  geometry_msgs
)

catkin_package(
  CATKIN_DEPENDS message_runtime std_msgs geometry_msgs
)

file(GLOB _node_scripts RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/scripts/*)
catkin_install_python(PROGRAMS ${_node_scripts}
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

install(DIRECTORY config launch urdf rviz firmware
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  catkin_add_nosetests(test/unit)
  file(GLOB _rostests RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/rostest/*.test)
  foreach(_rostest ${_rostests})
    add_rostest(${_rostest})
  endforeach()
endif()
