<launch>
  <!-- Our part of the Rob@Work 3 base inside cob's raw3 bringup (issue 11), in place of the
       spawner of cob_bringup/components/ros_control_base.launch, which spawns joint_state_controller,
       twist_controller and odometry_controller (hard-coded). The one override on the robot: the
       robot's bringup must not run that spawner (README "On a real Rob@Work 3"); preflight checks
       that cob's twist_controller is not running.
       In the controller manager's namespace (/base, where ros_control_base.launch loads the
       controller config):
       - our joint-group velocity controller (config/hardware.yaml, required_drive_mode 3),
       - the spawn list joint_state_controller (defined by cob's controller config) + ours,
       - the line-aware stand-still halt (config/cob/stand_still_halt.yaml) in place of cob's
         halt_detector, which must be off (config/cob/halt_detector_off.yaml) or not started.
       Facts and sources: config/cob/facts.yaml; contract: test/unit/test_cob_contract.py. -->
  <arg name="ns" default="/base" doc="the controller manager's namespace"/>
  <arg name="controller_config" default="$(find assembly_line_nav)/config/hardware.yaml"/>
  <arg name="spawn" default="true" doc="load and switch on the spawn list"/>
  <arg name="spawn_list" default="joint_state_controller wheel_velocity_controller"/>
  <arg name="spawner_pkg" default="controller_manager"/>
  <arg name="spawner_type" default="spawner"/>
  <arg name="stand_still_halt" default="true" doc="our line-aware stand-still halt"/>
  <arg name="surface_velocity_topic" default="/base/surface_velocity"
       doc="per-wheel line state for the stand-still halt"/>

  <group ns="$(arg ns)">
    <rosparam command="load" file="$(arg controller_config)"/>
    <node pkg="$(arg spawner_pkg)" type="$(arg spawner_type)" name="assembly_line_nav_spawner"
          args="$(arg spawn_list)" output="screen" if="$(arg spawn)"/>
    <node pkg="assembly_line_nav" type="stand_still_halt" name="stand_still_halt"
          output="screen" clear_params="true" if="$(arg stand_still_halt)">
      <rosparam command="load" file="$(find assembly_line_nav)/config/cob/stand_still_halt.yaml"/>
      <remap from="surface_velocity" to="$(arg surface_velocity_topic)"/>
    </node>
  </group>
</launch>
