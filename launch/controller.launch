<launch>
  <!-- The surface-aware undercarriage controller in /base, keeping cob's interface:
       /base/twist_controller/command (Twist) in, /base/twist_controller/wheel_commands out. -->
  <arg name="compensate" default="true" doc="Algorithm 1 on (true) or the nominal controller (false)"/>
  <arg name="surface_velocity_topic" default="/base/surface_velocity"
       doc="per-wheel absolute surface velocity (SurfaceVelocityArray)"/>
  <arg name="joint_states_topic" default="/joint_states"/>
  <arg name="config" default="$(find assembly_line_nav)/config/undercarriage_controller.yaml"/>

  <group ns="base">
    <node pkg="assembly_line_nav" type="undercarriage_controller" name="twist_controller"
          output="screen" clear_params="true">
      <rosparam command="load" file="$(arg config)"/>
      <param name="compensate" value="$(arg compensate)"/>
      <remap from="surface_velocity" to="$(arg surface_velocity_topic)"/>
      <remap from="joint_states" to="$(arg joint_states_topic)"/>
    </node>
  </group>
</launch>
