# Line-aware stand-still halt (node stand_still_halt, ns /base), in place of cob's
# halt_detector stop rule. Halts the drives (driver/halt) only when no twist component has been
# above stop_threshold for stop_timeout_s AND, for that long, every wheel has reported a static
# floor (no wheel's line moving, no stale estimate, surface velocity fresh). Leaving that state
# (a twist above the threshold, the line moving under any wheel, stale or missing surface data)
# recovers at once: driver/recover, then switch_controller starts controllers_after_recover.
# It also halts the drives at once when the wheel commands that reach our velocity controller
# stop for command_timeout_s (a dead bridge; the controller would hold its last command), and
# recovers when they flow again. See src/assembly_line_nav/control/halt_policy.py.
stop_threshold: 0.001            # m/s or rad/s, issue 11: raw3's halt_detector value
stop_timeout_s: 10.0             # s, issue 11: raw3's halt_detector value
surface_timeout_s: 0.5           # s, older surface velocity = unknown floor = no halt
command_timeout_s: 0.5           # s, no wheel command this long -> halt (bridge: >= 20 Hz)
retry_s: 2.0                     # s, a failed halt/recover/switch is retried after this
controllers_after_recover: [joint_state_controller, wheel_velocity_controller]
