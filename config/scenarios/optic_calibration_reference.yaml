# optic_calibration_reference: part of the optic_calibration suite (see optic_calibration.yaml).
# A short flow_vs_truth (hold fully on the line; 10 s at rest, then twice start / run at
# 0.20 m/s / stop) with ideal simulated PX4Flows: the error-free RMSE that
# optic_calibration_check must come within 10 % of. Format: experiments/README.md.
experiment:
  description: "Short flow_vs_truth with ideal sensors (the calibration's reference)"
  duration_s: 46.0                 # s sim
  evaluation: optic_calibration    # role reference: flow_vs_truth's metrics as reference.*
  controllers: [compensated]
  real_time_factor: 0.5            # half speed: the serial chain keeps pace on a loaded 2-core machine
  evaluation_params:
    role: reference
    start_s: 2.0
  launch_args:
    sensing: estimated
    extra_launch: $(find assembly_line_nav)/experiments/optic_calibration_flow_sim.launch

line_sim:
  px4flow_devices: true
  # must equal device_dir of experiments/optic_calibration_flow_sim.launch
  device_dir: /tmp/assembly_line_nav_devices_optic_calibration_flow
  world: config/worlds/assembly_hall.yaml
  cars: []
  line_speed:
    on_speed: 0.20
    ramp_time: 1.0
    schedule: [[12.0, "on"], [27.0, "off"], [31.0, "on"], [41.0, "off"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [2.0, 0.0, 0.0]      # centred on the line, along it: all four wheels on

path_follower:
  waypoints: [[2.0, 0.0, 0.0]]     # hold it
  start_time: 0.0

experiment_recorder:
  optic_sensors: [optic_fl, optic_bl, optic_br, optic_fr]
