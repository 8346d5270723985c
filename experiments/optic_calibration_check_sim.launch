<launch>
  <!-- optic_calibration_check's sensing: optic_calibration_flow_sim.launch with the calibration
       that optic_calibration_drive wrote. -->
  <include file="$(find assembly_line_nav)/experiments/optic_calibration_flow_sim.launch">
    <arg name="calibration"
         value="$(find assembly_line_nav)/results/optic_calibration_drive/optic_calibration.yaml"/>
  </include>
</launch>
