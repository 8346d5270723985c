<launch>
  <!-- Rob@Work 3 description and tf: robot_state_publisher on the URDF (sensor frames included).
       On Noetic with real xacro you may point `urdf` at the .urdf.xacro through xacro instead. -->
  <arg name="urdf" default="$(find assembly_line_nav)/urdf/rob_work3.urdf"/>
  <param name="robot_description" textfile="$(arg urdf)"/>
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher">
    <param name="publish_frequency" value="50.0"/>
  </node>
</launch>
