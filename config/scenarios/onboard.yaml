# onboard: the paper's experiments with the whole on-board loop and no ground truth in it
# (experiments/onboard_sim.launch), a suite of three scenarios: cross the line among cars
# (traverse_onboard), hold fully on the line (hold_on_onboard) and straddling its edge
# (hold_straddle_onboard). Each part writes results/<part>/; their metrics and targets are
# merged into results/onboard/metrics.json. Format: experiments/README.md.
experiment:
  description: "On-board loop: crossing, hold on, hold straddling (localization + optic flow)"
  parts: [traverse_onboard, hold_on_onboard, hold_straddle_onboard]
