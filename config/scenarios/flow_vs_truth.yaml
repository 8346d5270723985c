# flow_vs_truth: optic-flow surface sensing against ground truth (paper Sec. VI-A, Fig. 4; issue
# 4, item 5). The robot holds a pose with all four wheels (and sensors) on the line, the
# compensated controller reading the ESTIMATED surface velocity (line_sim ptys -> px4flow_node
# -> surface_velocity_estimator), while the line first rests for 10 minutes (false detections),
# then three times starts from rest, runs at 0.20 m/s and stops again (detection latencies, the
# filter against ground truth). Ground truth: /ground_truth/line_velocity and the simulated
# treadmill encoder (ground_truth_encoder). Definitions: src/assembly_line_nav/evaluation/flow_vs_truth.py
# and experiments/README.md. Format: experiments/README.md.
experiment:
  description: "Optic flow vs ground truth: 10 min at rest, then 3 x start/run/stop at 0.20 m/s"
  duration_s: 666.0                # s sim; at real time a run takes about 11.5 minutes
  evaluation: flow_vs_truth        # src/assembly_line_nav/evaluation/flow_vs_truth.py
  controllers: [compensated]       # holding on the line needs Algorithm 1
  # real time: px4flow_node stamps frames from the sensor's clock through a filter over the
  # receive times, and the estimator judges staleness on its own clock, so the serial chain
  # must keep pace with sim time (experiments/README.md has the measurements at 1, 2 and 3)
  real_time_factor: 1.0
  evaluation_params:
    start_s: 2.0                   # s sim: [2, 602) is the 10-minute stretch at rest
  targets:
    rmse_on_mps: 0.010
    on_detect_latency_s: 0.3
    off_detect_latency_s: 0.3
    false_detections: 0
  launch_args:
    sensing: estimated
    extra_launch: $(find assembly_line_nav)/experiments/flow_vs_truth_sim.launch

line_sim:
  # one SimulatedPX4Flow pty per optic frame, booting as the firmware does (BFLOW_RATE 10,
  # image stream on); px4flow_node sets config/px4flow.yaml's firmware_params (BFLOW_RATE 110:
  # 100 Hz). For the firmware's 10 Hz: run_experiment.py --launch-arg px4flow_bflow_rate:=10
  # (experiment.launch sets each node's BFLOW_RATE after the extra launch has loaded the file).
  px4flow_devices: true
  encoder_device: true             # the treadmill's ground-truth encoder
  # must equal device_dir of experiments/flow_vs_truth_sim.launch
  device_dir: /tmp/assembly_line_nav_devices_flow_vs_truth
  world: config/worlds/assembly_hall.yaml
  cars: []
  line_speed:
    on_speed: 0.20
    ramp_time: 1.0
    # 600 s at rest from start_s, then three motions: 20 s, 10 s and 10 s on
    schedule: [[602.0, "on"], [622.0, "off"], [630.0, "on"], [640.0, "off"],
               [648.0, "on"], [658.0, "off"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [2.0, 0.0, 0.0]      # centred on the line, along it: all four wheels on

path_follower:
  waypoints: [[2.0, 0.0, 0.0]]     # one waypoint: hold it
  start_time: 0.0

experiment_recorder:
  optic_sensors: [optic_fl, optic_bl, optic_br, optic_fr]   # log their twist and opt_flow
