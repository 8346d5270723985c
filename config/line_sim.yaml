# Parameters of line_sim, the MuJoCo moving-line simulator (SI units; angles in degrees where
# the name says _deg). A missing key takes the default given here (see
# src/assembly_line_nav/nodes/line_sim.py and sim/sim_params.py); a mistyped name at any depth,
# a wrong type (true for a number, "false" for a bool), NaN or infinity stops the node at
# start-up with one line naming the parameter (exit status 2).
# Scenario files (config/scenarios/*.yaml) override any of these under their `line_sim:` key.

# The hall: a world file (absolute, or relative to the package) or an inline dictionary.
world: config/worlds/assembly_hall.yaml
# Line speed profile (line_world.SpeedProfile): on speed (m/s), linear ramps (s), on/off
# schedule [[t_s, on|off], ...] in sim time, slow variation (fraction <= 0.1, period s).
line_speed:
  on_speed: 0.10
  ramp_time: 1.0
  schedule: [[0.0, "on"]]
  variation: 0.0
  variation_period: 30.0
# Cars riding on the belt [[x_along_m, length_m, width_m, height_m], ...]; when the key is
# absent, the world's cars.
# cars: [[-6.0, 4.5, 1.8, 1.4]]
start_pose: [0.0, -3.0, 90.0]      # x m, y m, yaw deg, in map
seed: 0                            # all noise and the line's variation phase

# Time.
control_period: 0.02               # s, one lockstep cycle (joint_states out, wheel commands in)
timestep: 0.002                    # s, physics step (the control period is a multiple of it)
settle_time: 0.2                   # s, wheels held while the robot settles; first stamp
real_time_factor: 1.0              # 1 = real time, 0 = as fast as possible
lockstep: true                     # wait for the WheelCommands stamped like each joint_states
command_timeout: 0.5               # s wall, longest wait for them (misses go to /diagnostics)
max_waiting_misses: 10             # misses in a row after which waiting stops until resync
command_hold_time: 0.1             # s sim, a missed cycle reuses the last command this long
wait_for_controller: true          # start-up: time stands still until the controller answers
wait_for_subscribers: []           # start-up: [[topic, subscriber count], ...] to wait for
wait_for_messages: []              # each cycle, joint_states waits for one new message on each
message_timeout: 0.2               # s wall, ... for at most this long (misses on /diagnostics)
startup_timeout: 30.0              # s wall, then start anyway (with a warning)

# Motor models: velocity servos; rate and torque limits come from the URDF <limit>s.
motors:
  steer_kv: 30.0                   # N m s/rad, steering servo gain
  drive_kv: 40.0                   # N m s/rad, drive servo gain
  steer_accel_limit: 200.0         # rad/s^2, steering target slew limit
  drive_accel_limit: 73.0          # rad/s^2, drive profile acceleration (CiA-402 drives)
  steer_armature: 0.05             # kg m^2, reflected rotor inertia
  drive_armature: 0.02             # kg m^2
  steer_damping: 0.1               # N m s/rad, joint friction
  drive_damping: 0.01              # N m s/rad
  friction: 1.0                    # wheel-floor friction coefficient
  wheel_solref: [0.005, 1.0]       # [ADVANCED] stiff wheel contact (time constant >= 2 timesteps)

# Encoders: white noise, then quantization (counts per joint revolution; 0 = none).
encoders:
  steer_counts_per_rev: 32000      # 8000 counts x belt 4
  drive_counts_per_rev: 86016      # 4096 counts x gear 21
  steer_position_noise: 0.0        # rad
  drive_position_noise: 0.0        # rad
  steer_velocity_noise: 0.002      # rad/s
  drive_velocity_noise: 0.005      # rad/s (0.4 mm/s at the 0.08 m wheel)
  steer_velocity_resolution: 0.0   # rad/s, 0 = no quantization of rates
  drive_velocity_resolution: 0.0

# SICK S300-like scanners in the URDF's laser frames (mounted upside down).
scan:
  rate: 25.0                       # Hz
  beams: 541
  fov_deg: 270.0
  range_min: 0.05                  # m, closer returns are -Inf (REP 117)
  range_max: 29.0                  # m, no return is +Inf
  range_noise: 0.01                # m, standard deviation

surface_velocity_covariance: 1.0e-6   # m^2/s^2, diagonal of the ideal per-wheel estimate
publish_ground_truth_tf: true      # map -> odom (identity) and odom -> base_footprint
publish_markers: true              # ~markers: walls, obstacles, cars
marker_rate: 10.0                  # Hz sim

# Simulated serial devices (assembly_line_nav.sim.serial_devices), for the sensing experiments.
px4flow_devices: false             # one pty per optic frame: <device_dir>/optic_fl, ...
encoder_device: false              # <device_dir>/surface_encoder (the treadmill's ground truth)
device_dir: /tmp/assembly_line_nav_devices
# Each simulated PX4Flow sits at the height of its optic frame in the robot description.
px4flow_noise_sigma_mps: 0.03      # m/s, velocity noise per axis (1 sigma) at full texture
px4flow_rate_hz: 10.0              # Hz, each sensor's BFLOW_RATE at boot (the firmware's default;
                                   # px4flow_node sets its own by PARAM_SET on connect)
# Per sensor {optic_fl: value, ...}; a sensor left out is ideal. px4flow_node does not know these.
px4flow_scale_error: {}            # relative, e.g. 0.095: the flow reads 9.5 % high (focal length)
px4flow_board_yaw_deg: {}          # deg, the board turned about its z axis from its optic frame
texture_quality: 1.0               # 0..1, floor texture seen by the optic-flow sensors
texture_patches: []                # [[x_min, y_min, x_max, y_max, quality], ...] in map
