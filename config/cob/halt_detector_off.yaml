# cob's halt_detector (cob_base_controller_utils) made inert: it would halt the drives of a robot
# holding its position on a moving line (no twist component above stop_threshold for
# stop_timeout, issue 11) and, on the next twist, switch on cob's twist_controller. Load this into
# the halt_detector's private namespace where the robot's bringup starts it (or do not start it;
# launch/cob_base.launch does not). Our line-aware stand-still halt (stand_still_halt,
# config/cob/stand_still_halt.yaml) takes its place.
# Parameter names: issue 11 (stop_threshold, stop_timeout, stuck_threshold). Values chosen out of
# reach: a ~32-year stop timeout, and a steering error threshold above any wrapped error (pi).
stop_threshold: 0.001     # issue 11: raw3's value, unchanged
stop_timeout: 1.0e+9      # s (raw3: 10 s)
stuck_threshold: 1000.0    # rad (raw3: 0.1745 rad)
