name: thousand
description: >-
  The performance issue's campaign: 1000 seeded trials of 15 moving obstacles, 10 s of
  flight at 100 Hz (position) / 1 kHz (attitude), the tuned default controller.
trials: 1000
seed: 0
set:
  duration: 10.0
  planner.kind: none  # the compiled whole-flight loop
families:
  - name: dynamic_15
    scenario: dynamic15
settings:
  - name: tuned
