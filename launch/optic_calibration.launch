<launch>
  <!-- Optic-flow calibration (issue 11 item 5): the optic_calibration node records while the
       robot drives on STATIC floor (forward, sideways, turning on the spot), then writes each
       PX4Flow's scale and board yaw to `output` and exits (0 written, 1 refused: the log says
       what to drive). Start it beside the running stack (bringup.launch: px4flow_node, scan
       matcher); `make calibrate` runs it. Restart the px4flow_node (bringup) to load the
       result. -->
  <arg name="output" default="$(find assembly_line_nav)/config/optic_calibration.yaml"
       doc="the calibration file written (bringup's optic_calibration loads it)"/>
  <arg name="applied" default="$(arg output)"
       doc="the calibration file the px4flow_node has loaded while recording: by default the
            one being replaced (bringup's optic_calibration); '' = none"/>
  <arg name="reference_topic" default="/scan_matcher/velocity"/>
  <arg name="reference_type" default="twist" doc="twist | odometry"/>
  <arg name="record_s" default="40.0" doc="s of recording"/>
  <arg name="required" default="false"/>
  <node pkg="assembly_line_nav" type="optic_calibration" name="optic_calibration"
        output="screen" clear_params="true" required="$(arg required)">
    <rosparam command="load" file="$(find assembly_line_nav)/config/optic_calibration_tool.yaml"/>
    <param name="output_file" value="$(arg output)"/>
    <param name="applied_calibration_file" value="$(arg applied)"/>
    <param name="reference_topic" value="$(arg reference_topic)"/>
    <param name="reference_type" value="$(arg reference_type)"/>
    <param name="record_s" value="$(arg record_s)"/>
  </node>
</launch>
