<launch>
  <!-- Treadmill ground truth: the Arduino encoder (firmware/ground_truth_encoder) ->
       /ground_truth_encoder/surface_speed (TwistStamped, linear.x = belt speed, m/s). -->
  <arg name="port" default="/dev/ttyACM4" doc="serial device of the encoder Arduino"/>
  <arg name="config" default="$(find assembly_line_nav)/config/ground_truth_encoder.yaml"/>
  <arg name="output" default="log"/>

  <group ns="ground_truth_encoder">
    <node pkg="assembly_line_nav" type="ground_truth_encoder" name="encoder"
          output="$(arg output)" clear_params="true">
      <rosparam command="load" file="$(arg config)"/>
      <param name="port" value="$(arg port)"/>
    </node>
  </group>
</launch>
