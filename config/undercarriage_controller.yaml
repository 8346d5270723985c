# Parameters of the surface-aware undercarriage controller (node twist_controller, ns /base).
# SI units. Defaults are the Rob@Work 3 values; a missing key takes the default in
# src/assembly_line_nav/control/undercarriage_controller.py (ControllerConfig). Read by
# control/controller_params.py (read_config): every value is type- and bound-checked (numbers are
# numbers, booleans true/false), and an unknown key at any depth (a mistyped group) stops the
# node at start-up with one line naming it (exit status 2).

# Algorithm 1: subtract the absolute surface velocity under each wheel. false = nominal cob
# behaviour (the surface velocity topic is not subscribed).
compensate: true

# Steering loop: cob "virtual" spring-damper (raw3_base_controller.yaml gains).
# omega_n = sqrt(spring / virt_mass) = 12.2 rad/s, zeta = damp / (2 sqrt(spring virt_mass)) = 1.12
steer_ctrl:
  spring: 15.0          # steering stiffness
  damp: 2.75            # steering damping
  virt_mass: 0.1        # virtual inertia
  d_phi_max: 12.0       # rad/s, loop velocity cap
  dd_phi_max: 40.0      # rad/s^2, acceleration cap of the loop and of the whole steering command
  # Feed the steering target's own rate forward (not in cob): target rates up to this are added
  # to the loop's output, so wheels follow a turning target (edge crossings) without lag.
  # Faster target jumps are left to the loop. 0 disables it. rad/s, below the 12 rad/s motors.
  steer_feedforward_max: 10.0

limits:
  max_linear_speed: 1.2       # m/s, on the norm of (vx, vy): the robot's maximum
  max_angular_speed: 1.5      # rad/s
  max_linear_accel: 1.0       # m/s^2
  max_angular_accel: 2.0      # rad/s^2
  max_wheel_accel: 2.0        # m/s^2, slew of each wheel's velocity command (edge crossings,
                              # line start/stop); 2 m/s^2 needs ~5 N m per drive, limit 40 N m
  align_full_speed_error: 0.5 # rad, wheels drive at full speed up to this steering error
  align_zero_speed_error: 1.3 # rad, ... and not at all from this one
  align_weight_speed: 0.05    # m/s, a wheel's steering error counts in proportion to its speed
                              # up to this (a wheel riding with the belt at a few mm/s must not
                              # slow the base); 0: every moving wheel's error in full
  wheel_deadband: 0.002       # m/s, a wheel with a smaller command holds its angle and stops
  wheel_start_speed: 0.005    # m/s, ... and a standing wheel starts only above this one
  start_align_error: 0.05     # rad, a start from rest drives once every wheel that is to move
                              # is this close to its steering angle (0: drive while turning)
  twist_deadband: 0.0001      # m/s, rad/s
  max_surface_speed: 1.0      # m/s, a surface velocity faster than this at any wheel is refused
                              # (5x the fastest line, 0.20 m/s): the last plausible one is kept
                              # until surface_timeout_s, then the wheels brake as for stale data

safety:
  cmd_timeout_s: 0.5            # s, no twist for this long -> zero twist (hold position)
  surface_timeout_s: 0.25       # s, surface velocity older than this is stale
  stale_hold_s: 0.5             # s, stale surface velocity: the base stops (zero twist) still
                                # compensating with the last trustworthy one for up to this long
                                # after it, then brakes (on a moving line braking at once hands
                                # the belt-side wheels to the belt); 0: brake at once
  joint_state_timeout_s: 0.2    # s, no joint states for this long -> zero wheel commands
