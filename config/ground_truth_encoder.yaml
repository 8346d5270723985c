# Parameters of the ground_truth_encoder node (Arduino sketch in firmware/ground_truth_encoder).
# SI units; a missing key takes the default documented in
# src/assembly_line_nav/nodes/ground_truth_encoder.py. Unknown keys, wrong types and
# out-of-range values stop the node at start-up (exit status 2).

# Serial link; must match BAUD in the sketch.
baud: 115200

# Counts per revolution of the measuring wheel as the sketch counts them: x4 decoding, so 4 x
# the encoder's lines (500-line encoder: 2000).
ticks_per_rev: 2000
# Rolling radius of the measuring wheel, m (calibrate against a known belt length).
wheel_radius_m: 0.025
# 1 or -1 (nothing else) so that the belt's forward motion gives a positive speed.
direction: 1

# Frame whose +x axis is the belt's direction of travel.
frame_id: line_belt

# Speed = counts over at least this much device time, s (0.1 s: 0.79 mm/s per count with the
# values above; the sketch sends 50 lines per second).
window_s: 0.1
# A gap in device time longer than this, or time going backwards (device reset), restarts the
# estimate, s.
max_sample_gap_s: 0.5
# Stamp = receive time - window_s / 2, the middle of the averaging interval (false: receive
# time).
stamp_at_window_centre: true

# Reconnection after unplugging, s.
reconnect_backoff_min_s: 0.1
reconnect_backoff_max_s: 5.0
silence_timeout_s: 2.0
# Period of the /diagnostics report, s.
diagnostic_period: 1.0
