name: throughput
description: >-
  Issue 13's throughput campaign: 1000 seeded trials of the 15-mover dynamic field
  (built-in dynamic15), 10 s flights, the default settings. Timed with
  `quadcbf campaign docs/experiments/throughput.yaml --engine compiled --workers 2`.
trials: 1000
seed: 0
set:
  planner.kind: none  # the reactive safety filter alone
  duration: 10.0
families:
  - name: dynamic15
    scenario: dynamic15
settings:
  - name: default
