# Parameters of the odometry node (eq. 3). SI units.
odom_frame: odom
base_frame: base_footprint
publish_tf: true                 # odom -> base_footprint; exactly one node may own it
encoder_velocity_std_mps: 0.005  # per-wheel velocity noise from the encoders
stale_surface_std_mps: 0.5       # std of a stale surface velocity under a wheel on the line
surface_timeout_s: 0.25          # older surface velocity is not used
unrectified_std_mps: 0.3         # twist std added while no surface velocity is available
