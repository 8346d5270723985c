<launch>
  <!-- Check a running stack before driving (after bringup.launch, or on the simulation):
       topic rates, the wheel joints on /joint_states and the tf frames of config/preflight.yaml.
       Prints a PASS/FAIL table; the node exits 0 when all passed, 1 otherwise.
         roslaunch assembly_line_nav preflight.launch -->
  <arg name="config" default="$(find assembly_line_nav)/config/preflight.yaml"/>
  <node pkg="assembly_line_nav" type="preflight" name="preflight" output="screen"
        required="true" clear_params="true">
    <rosparam command="load" file="$(arg config)"/>
  </node>
</launch>
