# Parameters of car_tracker (SI units; angles in degrees where the name says so). Missing keys
# take the defaults in src/assembly_line_nav/perception/car_fitting.py (FitConfig) and
# car_tracking.py (TrackConfig); an unknown key, a wrong type or value stops the node at
# start-up with one line naming it (exit status 2). ~world_file is set by the launch file.
scan_topics: [scan_front, scan_rear]   # remapped by launch/car_tracker.launch
map_frame: map
base_frame: base_footprint
odom_frame: odom                 # /tf is read for odom -> base_footprint and map -> odom only
tf_timeout_s: 0.05               # s, wait for map <- base_footprint at a scan's stamp
footprint_margin_m: 0.05         # m, growth of the body planform (the robot's own points)
range_min_m: 0.05                # m
marker_period_s: 0.2             # s, rviz markers (cars/markers) at most this often
line_velocity_topic: ''          # the belt's velocity (a car rides it): on board the estimator's
                                 # /surface_velocity_estimator/line_velocity; '' = not used
line_velocity_type: twist_with_covariance   # or twist_stamped (/ground_truth/line_velocity)
line_velocity_std_mps: 0.01      # m/s, its sigma (the floor of the message's covariance)

fit:                             # perception.car_fitting.FitConfig: one scan's car fits
  line_margin_m: 0.05            # m, points within the line grown by this are car points
  cluster_gap_m: 0.5             # m, consecutive points farther apart start a new cluster
  max_beam_skip: 8               # beams without a car point before a new cluster
  min_points: 8                  # smaller clusters are dropped
  min_extent_m: 0.25             # m, shorter clusters are dropped
  coarse_step_deg: 2.0           # deg, heading search step over the window, then
  fine_step_deg: 0.1             # deg, around the best coarse heading
  heading_window_deg: 30.0       # deg, the search around the line's direction (90: every heading)
  heading_max_points: 120        # the heading search subsamples larger clusters
  closeness_floor_m: 0.01        # m, d0 of the closeness criterion
  edge_band_m: 0.06              # m, points this close to an edge belong to it
  min_face_points: 4             # an end face (the L's short leg) needs this many points
  range_noise_m: 0.01            # m, sigma of one reading (the S300: 1 cm)
  occlusion_margin_m: 0.1        # m, a neighbour beam this much nearer occludes an end
  max_end_gap_m: 0.25            # m, a free end with a wider beam spacing is not fixed
  spike_m: 0.1                   # m, an isolated point this far from both neighbours is dropped
  static_margin_m: 0.1           # m, points in the hall's walls and obstacles grown by this are no car
  along_floor_m: 0.005           # m, sigma floor of a fixed end (its points, quantization)
  across_floor_m: 0.002          # m, sigma floor of the seen side's offset
  edge_rank: 2                   # [ADVANCED] the side's edge ignores this many outermost points
  size_min_incidence_deg: 20.0   # deg, a free end seen at a more grazing angle to its edge
                                 # measures no length / width (the noise lies along the edge)

track:                           # perception.car_tracking.TrackConfig
  gate_m: 1.0                    # m, an observation farther from every track starts a new one
  confirm_hits: 3                # updates before a track is published
  timeout_s: 1.5                 # s without an update before a track is deleted
  tentative_timeout_s: 0.5       # s, the same for a track not yet confirmed
  accel_along_std: 0.5           # m/s^2, white acceleration along the line (it starts, stops)
  accel_across_std: 0.02         # m/s^2, across it
  yaw_accel_std: 0.02            # rad/s^2
  across_velocity_std_mps: 0.005 # m/s, the prior "a car moves along the line"
  initial_velocity_std_mps: 0.3  # m/s, a new track's velocity sigma (it starts at 0)
  nominal_size_m: [3.0, 0.8]     # m, [length, width] of a car before it is measured
  size_gain: 0.1                 # smoothing gain of the size estimate per observation
  extent_margin_m: 0.03          # m, an extent this far over the size pushes it up
  max_tracks: 32
  line_speed_timeout_s: 0.3      # s, an older belt speed is not used
