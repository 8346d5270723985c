<launch>
  <!-- One experiment run on sim time: line_sim + description + controller (sim.launch), the path
       follower, and the recorder that ends the run (required). Started by
       experiments/run_experiment.py, once per controller. The scenario file is loaded last, so
       its sections (line_sim:, path_follower:, and any node another launch adds) override the
       nodes' defaults; see experiments/README.md. -->
  <arg name="scenario" doc="absolute path of the scenario yaml"/>
  <arg name="duration" doc="s sim, length of the run"/>
  <arg name="record_file" doc="where the recorder writes its .npz log"/>
  <arg name="compensate" default="true" doc="compensated (true) or nominal (false) controller"/>
  <arg name="sensing" default="ideal" doc="ideal (ground-truth surface velocity) or estimated"/>
  <arg name="real_time_factor" default="0" doc="0 = as fast as possible"/>
  <arg name="seed" default="0"/>
  <arg name="wall_timeout" default="30" doc="s wall, the recorder gives up if sim time stalls"/>
  <arg name="extra_launch" default="" doc="optional launch file to include (estimators, ...)"/>
  <arg name="px4flow_bflow_rate" default=""
       doc="BFLOW_RATE the px4flow_node sets (Hz asked; '' = config/px4flow.yaml's 110)"/>
  <arg name="scan_listeners" default="0"
       doc="time also stands still until each laser scan has this many subscribers (1 with the
            scan matcher: it subscribes once its map is loaded, so that its start-up, seconds at
            real time, is not a start-up delay; scenarios delay it with ~start_after_s)"/>
  <arg name="realtime_priority" default="0"
       doc="SCHED_FIFO priority of the simulator, the path follower and the on-board loop's
            nodes (launch/realtime.launch); 0 = the normal scheduler. The on-board scenarios
            set 20: at real time on 2 cores they wait for cores otherwise. Only at a real-time
            factor > 0: flat out, a real-time simulator would hold a core"/>
  <arg name="lockstep_command" default="true"
       doc="the controller's cycle at t waits for the follower's twist from the pose at t; false
            when the follower does not answer each cycle's ground truth (with line_sim's
            wait_for_messages: [])"/>

  <include file="$(find assembly_line_nav)/launch/sim.launch">
    <arg name="compensate" value="$(arg compensate)"/>
    <arg name="sensing" value="$(arg sensing)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <arg name="seed" value="$(arg seed)"/>
  </include>
  <!-- time stands still until the follower and the recorder listen to the ground truth (all of
       it, so every log starts at t0), and the controller to the surface velocity it uses -->
  <arg name="surface_listeners" doc="the recorder, and the controller with ideal sensing"
       value="$(eval 2 if compensate and sensing == 'ideal' else 1)"/>
  <rosparam param="/line_sim/wait_for_subscribers" subst_value="true">
    [[ground_truth/odom, 2], [ground_truth/line_velocity, 1], [ground_truth/wheel_effort, 1],
     [ground_truth/surface_velocity, $(arg surface_listeners)],
     [base_laser_front/scan, $(arg scan_listeners)], [base_laser_rear/scan, $(arg scan_listeners)]]
  </rosparam>
  <!-- each cycle the follower answers that cycle's pose before joint_states go out, and the
       controller's cycle waits for that twist and (ideal sensing) that cycle's surface velocity:
       deterministic -->
  <rosparam param="/line_sim/wait_for_messages">[/base/twist_controller/command]</rosparam>
  <param name="/base/twist_controller/lockstep/command" value="$(arg lockstep_command)"/>
  <param name="/base/twist_controller/lockstep/surface" value="$(eval sensing == 'ideal')"/>

  <node pkg="assembly_line_nav" type="path_follower" name="path_follower" output="screen"
        clear_params="true">
    <rosparam command="load" file="$(find assembly_line_nav)/config/path_follower.yaml"/>
    <!-- the simulator's ground truth; a scenario's path_follower: section may name another -->
    <param name="pose_topic" value="/ground_truth/odom"/>
  </node>

  <node pkg="assembly_line_nav" type="experiment_recorder" name="experiment_recorder"
        output="screen" required="true">
    <param name="duration" value="$(arg duration)"/>
    <param name="output" value="$(arg record_file)"/>
    <param name="wall_timeout" value="$(arg wall_timeout)"/>
  </node>

  <include file="$(arg extra_launch)" if="$(eval extra_launch != '')"/>
  <!-- after every node's own configuration, the extra launch's included: a scenario section
       (surface_velocity_estimator:, scan_matcher:, ...) overrides what their launch files load -->
  <rosparam command="load" file="$(arg scenario)" subst_value="true"/>
  <!-- the PX4Flows' output rate: what the px4flow_node sets (config/px4flow.yaml's
       firmware_params BFLOW_RATE, 110: 100 Hz) unless this says otherwise (10: the firmware's
       default, 9.76 Hz); set after the extra launch, whose px4flow.launch loads the file, and
       after the scenario -->
  <param name="/px4flow/firmware_params/BFLOW_RATE" type="double"
         value="$(arg px4flow_bflow_rate)" if="$(eval px4flow_bflow_rate != '')"/>
  <!-- the world and the robot's loop at one real-time priority: the simulator is preempted
       by none of them (below them it saw its pty writes delayed, and held worse) -->
  <group if="$(eval int(realtime_priority) > 0)">
    <include file="$(find assembly_line_nav)/launch/realtime.launch">
      <arg name="priority" value="$(arg realtime_priority)"/>
      <arg name="path_follower" value="true"/>
      <arg name="wheel_command_bridge" value="false"/>
    </include>
    <param name="/line_sim/realtime_priority" type="int" value="$(arg realtime_priority)"/>
  </group>
</launch>
