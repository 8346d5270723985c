# flow_vs_truth_short: flow_vs_truth with 60 s at rest instead of 600 s (the same three start /
# run / stop cycles), for the rate comparison of issue 11 item 6 on a machine where the full run
# takes too long: `python experiments/run_experiment.py --scenario flow_vs_truth_short` (100 Hz,
# what px4flow_node sets) and the same with `--launch-arg px4flow_bflow_rate:=10` (the
# firmware's default rate). Everything else as config/scenarios/flow_vs_truth.yaml.
experiment:
  description: "Optic flow vs ground truth: 60 s at rest, then 3 x start/run/stop at 0.20 m/s"
  duration_s: 126.0                # s sim
  evaluation: flow_vs_truth        # src/assembly_line_nav/evaluation/flow_vs_truth.py
  controllers: [compensated]       # holding on the line needs Algorithm 1
  # real time: px4flow_node stamps frames from the sensor's clock through a filter over the
  # receive times, and the estimator judges staleness on its own clock, so the serial chain
  # must keep pace with sim time (experiments/README.md has the measurements at 1, 2 and 3)
  real_time_factor: 1.0
  evaluation_params:
    start_s: 2.0                   # s sim: [2, 62) is the stretch at rest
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
  # 100 Hz). For the firmware's 10 Hz the nodes must set BFLOW_RATE 10: not from here
  # (experiment.launch includes extra_launch, whose px4flow.launch loads config/px4flow.yaml,
  # after this file), but from an extra_launch that sets
  # /px4flow/firmware_params/BFLOW_RATE after including surface_sensing_sim.launch.
  px4flow_devices: true
  encoder_device: true             # the treadmill's ground-truth encoder
  # must equal device_dir of experiments/flow_vs_truth_sim.launch
  device_dir: /tmp/assembly_line_nav_devices_flow_vs_truth
  world: config/worlds/assembly_hall.yaml
  cars: []
  line_speed:
    on_speed: 0.20
    ramp_time: 1.0
    # 60 s at rest from start_s, then three motions: 20 s, 10 s and 10 s on
    schedule: [[62.0, "on"], [82.0, "off"], [90.0, "on"], [100.0, "off"],
               [108.0, "on"], [118.0, "off"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [2.0, 0.0, 0.0]      # centred on the line, along it: all four wheels on

path_follower:
  waypoints: [[2.0, 0.0, 0.0]]     # one waypoint: hold it
  start_time: 0.0

experiment_recorder:
  optic_sensors: [optic_fl, optic_bl, optic_br, optic_fr]   # log their twist and opt_flow
