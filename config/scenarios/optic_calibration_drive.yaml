# optic_calibration_drive: part of the optic_calibration suite (see optic_calibration.yaml). The
# robot drives four laps of a 1.2 m square on static floor (1.9 m off the line, which does not
# move), turning 90 degrees along every side (twice one way round, twice the other), while the
# optic_calibration node records the px4flow_node's twists and /ground_truth/odom, then
# fits and writes the calibration. Format: experiments/README.md.
experiment:
  description: "Calibration drive on static floor: 4 laps of a 1.2 m square, turning"
  duration_s: 68.0                 # s sim; the node records 52 s (optic_calibration_sim.launch)
  evaluation: optic_calibration    # src/assembly_line_nav/evaluation/optic_calibration.py
  controllers: [compensated]
  # real time: px4flow_node stamps frames with their receive time
  real_time_factor: 1.0
  evaluation_params:
    role: drive
    # written by the node (experiments/optic_calibration_sim.launch: its output), relative to
    # the package
    calibration_file: results/optic_calibration_drive/optic_calibration.yaml
  targets:
    max_abs_scale_error_pct: 1.0
    max_abs_yaw_error_deg: 1.0
  launch_args:
    extra_launch: $(find assembly_line_nav)/experiments/optic_calibration_sim.launch

line_sim:
  px4flow_devices: true
  # must equal device_dir of experiments/optic_calibration_sim.launch
  device_dir: /tmp/assembly_line_nav_devices_optic_calibration
  px4flow_scale_error: {optic_fl: 0.095, optic_bl: 0.095, optic_br: 0.095, optic_fr: 0.095}
  px4flow_board_yaw_deg: {optic_br: 93.0}
  world: config/worlds/assembly_hall.yaml
  cars: []
  line_speed:
    on_speed: 0.20
    ramp_time: 1.0
    schedule: [[0.0, "off"]]       # static floor throughout
    variation: 0.0
    variation_period: 20.0
  start_pose: [-1.2, -2.6, 0.0]

path_follower:
  speed: 0.4                       # m/s
  waypoints: [[-1.2, -2.6, 0.0], [0.0, -2.6, 90.0], [0.0, -3.8, 180.0], [-1.2, -3.8, 270.0],
              [-1.2, -2.6, 0.0], [0.0, -2.6, 90.0], [0.0, -3.8, 180.0], [-1.2, -3.8, 270.0],
              [-1.2, -2.6, 0.0], [-1.2, -3.8, -90.0], [0.0, -3.8, -180.0], [0.0, -2.6, 90.0],
              [-1.2, -2.6, 0.0], [-1.2, -3.8, -90.0], [0.0, -3.8, -180.0], [0.0, -2.6, 90.0],
              [-1.2, -2.6, 0.0]]
  start_time: 2.0

experiment_recorder:
  optic_sensors: [optic_fl, optic_bl, optic_br, optic_fr]
