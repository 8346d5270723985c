<launch>
  <!-- The simulated robot: line_sim (MuJoCo) + robot description + the undercarriage controller,
       on sim time. The controller reads the ideal surface velocity ("perfect sensing") unless
       sensing:=estimated. -->
  <!-- one BLAS thread per node: numpy works on small matrices, threads only contend -->
  <env name="OPENBLAS_NUM_THREADS" value="1"/>
  <env name="OMP_NUM_THREADS" value="1"/>
  <arg name="config" default="$(find assembly_line_nav)/config/line_sim.yaml"
       doc="line_sim parameters"/>
  <arg name="compensate" default="true" doc="Algorithm 1 on (true) or nominal controller"/>
  <arg name="controller" default="true" doc="start the undercarriage controller"/>
  <arg name="sensing" default="ideal" doc="ideal: /ground_truth/surface_velocity; estimated: /base/surface_velocity"/>
  <arg name="real_time_factor" default="1.0" doc="1 = real time, 0 = as fast as possible"/>
  <arg name="seed" default="0"/>
  <arg name="rviz" default="false" doc="open rviz on the simulation"/>

  <param name="/use_sim_time" value="true"/>
  <include file="$(find assembly_line_nav)/launch/description.launch"/>

  <node pkg="assembly_line_nav" type="line_sim" name="line_sim" output="screen" required="true"
        clear_params="true">
    <rosparam command="load" file="$(arg config)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <param name="seed" value="$(arg seed)"/>
  </node>

  <include file="$(find assembly_line_nav)/launch/controller.launch" if="$(arg controller)">
    <arg name="compensate" value="$(arg compensate)"/>
    <arg name="surface_velocity_topic" value="/ground_truth/surface_velocity"
         if="$(eval sensing == 'ideal')"/>
    <arg name="surface_velocity_topic" value="/base/surface_velocity"
         unless="$(eval sensing == 'ideal')"/>
  </include>

  <group if="$(arg rviz)">
    <node pkg="assembly_line_nav" type="rviz_markers" name="rviz_markers">
      <param name="world_file" value="$(find assembly_line_nav)/config/worlds/assembly_hall.yaml"/>
      <remap from="surface_velocity" to="/ground_truth/surface_velocity"/>
    </node>
    <node pkg="rviz" type="rviz" name="rviz"
          args="-d $(find assembly_line_nav)/rviz/assembly_line_nav.rviz"/>
  </group>
</launch>
