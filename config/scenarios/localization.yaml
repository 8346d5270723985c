# localization: the whole localization experiment (issue 5), a suite of three scenarios run one
# after the other, each with its own controller and real-time factor: (a) cross the running line
# among cars and (d) a loop with turns (localization_ad), (b) hold straddling the edge while a car
# passes (localization_straddle), (c) carried on the line between two cars (localization_carried).
# Each part writes results/<part>/ as when run on its own; their metrics and targets are merged
# into results/localization/metrics.json. Format: experiments/README.md.
experiment:
  description: "Localization (a)-(d): crossing, straddle hold, carried, loop"
  parts: [localization_ad, localization_straddle, localization_carried]
