<?xml version="1.0"?>
<package format="3">
  <name>assembly_line_nav</name>
  <version>0.1.0</version>
  <description>
    Drive an omnidirectional Rob@Work 3 across, and hold position on, the moving floor of an
    automotive assembly line: surface-aware undercarriage controller, optic-flow surface sensing,
    laser-only localization with rectified odometry, and a MuJoCo moving-line simulator.
  </description>
  <maintainer email="maintainers@assembly-line-nav.example.org">assembly_line_nav maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <!-- The one list of what the package needs. On Debian 12 (no rosdep) tools/apt_packages.py
       turns these keys into apt packages through tools/debian_packages.txt, and
       test/unit/test_dependencies.py fails when a script, node, test, launch file, tool or
       Makefile recipe uses a module or ROS tool that none of these provides. -->

  <!-- build: catkin_make, setup.py, the four messages -->
  <buildtool_depend>catkin</buildtool_depend>
  <buildtool_depend condition="$ROS_PYTHON_VERSION == 3">python3-setuptools</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>

  <!-- run: the nodes in scripts/ and experiments/, the launch files, experiments/*.py -->
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>genmsg</exec_depend>
  <exec_depend>genpy</exec_depend>
  <!-- cob's controller manager services on the robot; on Debian 12 (no package) preflight and
       the stand-in use service types of their own, built with genpy -->
  <exec_depend>controller_manager_msgs</exec_depend>
  <!-- its spawner, run by launch/cob_base.launch on the robot -->
  <exec_depend>controller_manager</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>diagnostic_updater</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <!-- rviz only for sim.launch rviz:=true and demo_rviz.launch (make screenshot) -->
  <exec_depend>rviz</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-rospkg</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-numpy</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-scipy</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-serial</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-yaml</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-matplotlib</exec_depend>
  <!-- pip only (no rosdep key): mujoco-core, filterpy; see requirements.txt -->

  <!-- test: rostests (rostest, rosrun, roslib's find_node), catkin_add_nosetests, and
       roslaunch_add_file_check at cmake time (so roslaunch is a test_depend too) -->
  <test_depend>roslaunch</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>rosunit</test_depend>
  <test_depend>rosgraph</test_depend>
  <test_depend>rosbash</test_depend>
  <test_depend>roslib</test_depend>
  <test_depend condition="$ROS_PYTHON_VERSION == 3">python3-nose</test_depend>
  <!-- pip only: pytest, hypothesis, pymavlink, xacro, ruff, catkin-lint; requirements-dev.txt -->

  <export>
  </export>
</package>
