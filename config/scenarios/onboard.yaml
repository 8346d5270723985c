# onboard: the paper's experiments with the whole on-board loop and no ground truth in it
# (experiments/onboard_sim.launch), a suite of four scenarios: cross the line among cars
# (traverse_onboard), the same while optic-flow sensors fail in turn (traverse_faults_onboard),
# hold fully on the line (hold_on_onboard) and straddling its edge (hold_straddle_onboard). Each part writes results/<part>/; their metrics and targets are
# merged into results/onboard/metrics.json. Format: experiments/README.md.
experiment:
  description: "On-board loop: crossing, crossing with sensor faults, hold on, hold straddling"
  parts: [traverse_onboard, traverse_faults_onboard, hold_on_onboard, hold_straddle_onboard]
