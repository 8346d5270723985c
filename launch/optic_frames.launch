<launch>
  <!-- The four optic frames (optic_fl/bl/br/fr) as static transforms on /tf_static, for a robot
       whose description lacks them and which we cannot edit (cob's raw3: its
       /robot_state_publisher stays the only one). Numbers: config/optic_mounts.yaml, the same
       that urdf/optic_flow_sensors.urdf.xacro puts in a description; use one or the other, never
       both (two publishers of one frame).
         roslaunch assembly_line_nav optic_frames.launch -->
  <arg name="mounts_file" default="$(find assembly_line_nav)/config/optic_mounts.yaml"
       doc="parent frame and the four mounts (xyz m, rpy_deg)"/>
  <node pkg="assembly_line_nav" type="optic_frames" name="optic_frames" clear_params="true">
    <rosparam command="load" file="$(arg mounts_file)"/>
  </node>
</launch>
