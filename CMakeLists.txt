cmake_minimum_required(VERSION 3.0.2)
project(assembly_line_nav)

find_package(catkin REQUIRED COMPONENTS
  geometry_msgs
  message_generation
  std_msgs
)

catkin_python_setup()

add_message_files(
  FILES
  Car.msg
  CarGoal.msg
  Cars.msg
  LineEdges.msg
  OpticalFlowRaw.msg
  SurfaceVelocityArray.msg
  WheelCommands.msg
  WheelSurfaceVelocity.msg
)

generate_messages(
  DEPENDENCIES
  geometry_msgs
  std_msgs
)

catkin_package(
  CATKIN_DEPENDS geometry_msgs message_runtime std_msgs
)

# ROS nodes (thin adapters over src/assembly_line_nav); catkin_lint checks none is forgotten.
catkin_install_python(PROGRAMS
  experiments/car_goal_recorder
  experiments/experiment_recorder
  experiments/line_edge_recorder
  experiments/localization_recorder
  scripts/car_tracker
  scripts/ground_truth_encoder
  scripts/line_edge_estimator
  scripts/line_sim
  scripts/localization_fusion
  scripts/odometry
  scripts/optic_calibration
  scripts/optic_frames
  scripts/path_follower
  scripts/preflight
  scripts/px4flow_node
  scripts/rviz_markers
  scripts/scan_matcher
  scripts/stand_still_halt
  scripts/surface_velocity_estimator
  scripts/undercarriage_controller
  scripts/wheel_command_bridge
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

install(DIRECTORY config firmware launch maps rviz urdf
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  find_package(roslaunch REQUIRED)
  catkin_add_nosetests(test/unit)
  # Every launch file resolves: packages, node executables, includes and args.
  # (demo_rviz.launch needs rviz, which only `make screenshot` installs.)
  foreach(_launch car_tracker controller description experiment ground_truth_encoder line_edge_estimator
      localization preflight px4flow realtime record sim surface_sensing surface_sensing_sim)
    roslaunch_add_file_check(launch/${_launch}.launch IGNORE_UNSET_ARGS)
  endforeach()
  # On the robot, cob_base.launch runs ros_control's spawner (controller_manager), which Debian
  # 12 does not package: checked without it here (test/rostest/cob_bringup.test runs a stand-in).
  roslaunch_add_file_check(launch/bringup.launch IGNORE_UNSET_ARGS cob_base:=false)
  roslaunch_add_file_check(launch/cob_base.launch IGNORE_UNSET_ARGS spawn:=false)
  roslaunch_add_file_check(experiments/flow_vs_truth_sim.launch IGNORE_UNSET_ARGS)
  roslaunch_add_file_check(experiments/line_edge_sim.launch IGNORE_UNSET_ARGS)
  roslaunch_add_file_check(experiments/car_goal_sim.launch IGNORE_UNSET_ARGS)
  roslaunch_add_file_check(experiments/localization_sim.launch IGNORE_UNSET_ARGS)
  roslaunch_add_file_check(experiments/onboard_sim.launch IGNORE_UNSET_ARGS)
  file(GLOB _rostests RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/rostest/*.test)
  foreach(_rostest ${_rostests})
    add_rostest(${_rostest})
  endforeach()
endif()
