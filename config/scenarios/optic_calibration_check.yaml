# optic_calibration_check: part of the optic_calibration suite (see optic_calibration.yaml).
# optic_calibration_reference's short flow_vs_truth with the simulated errors of
# optic_calibration_drive (+9.5 % scale on every sensor, optic_br's board at 93 deg) and the
# calibration that part wrote loaded by the px4flow_node (~calibration_file):
# calibrated.rmse_ratio = its rmse_on_mps / the reference's. Run optic_calibration_drive and
# optic_calibration_reference first (the suite does). Format: experiments/README.md.
experiment:
  description: "Short flow_vs_truth with the sensor errors and the calibration loaded"
  duration_s: 46.0                 # s sim
  evaluation: optic_calibration    # role check: calibrated.*, rmse ratio to the reference
  controllers: [compensated]
  real_time_factor: 0.5            # half speed: the serial chain keeps pace on a loaded 2-core machine
  evaluation_params:
    role: check
    start_s: 2.0
    reference_metrics: results/optic_calibration_reference/metrics.json
  targets:
    calibrated.rmse_ratio: 1.10    # within 10 % of the error-free RMSE
  launch_args:
    sensing: estimated
    # the same sensing, the px4flow_node loading results/optic_calibration_drive/optic_calibration.yaml
    extra_launch: $(find assembly_line_nav)/experiments/optic_calibration_check_sim.launch

line_sim:
  px4flow_devices: true
  # must equal device_dir of experiments/optic_calibration_flow_sim.launch
  device_dir: /tmp/assembly_line_nav_devices_optic_calibration_flow
  # the errors of optic_calibration_drive (keep them equal)
  px4flow_scale_error: {optic_fl: 0.095, optic_bl: 0.095, optic_br: 0.095, optic_fr: 0.095}
  px4flow_board_yaw_deg: {optic_br: 93.0}
  world: config/worlds/assembly_hall.yaml
  cars: []
  line_speed:
    on_speed: 0.20
    ramp_time: 1.0
    schedule: [[12.0, "on"], [27.0, "off"], [31.0, "on"], [41.0, "off"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [2.0, 0.0, 0.0]

path_follower:
  waypoints: [[2.0, 0.0, 0.0]]
  start_time: 0.0

experiment_recorder:
  optic_sensors: [optic_fl, optic_bl, optic_br, optic_fr]
