<launch>
  <!-- Check a running stack before driving (after bringup.launch, or on the simulation):
       topic rates, the wheel joints on /joint_states and the tf frames of config/preflight.yaml,
       a single tf parent of base_footprint, and (cob:=true) the controllers in /base.
       Prints a PASS/FAIL table; the node exits 0 when all passed, 1 otherwise.
         roslaunch assembly_line_nav preflight.launch -->
  <arg name="config" default="$(find assembly_line_nav)/config/preflight.yaml"/>
  <arg name="cob" default="true" doc="a real Rob@Work 3 in cob's bringup: also the controllers
       in /base (ours running, cob's twist_controller not) and /base/joint_states
       (config/cob/preflight.yaml); false on the simulation"/>
  <node pkg="assembly_line_nav" type="preflight" name="preflight" output="screen"
        required="true" clear_params="true">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam command="load" file="$(find assembly_line_nav)/config/cob/preflight.yaml"
              if="$(arg cob)"/>
  </node>
</launch>
