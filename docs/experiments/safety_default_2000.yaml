name: safety_default_2000
description: >-
  Issue 8 must-show: 2000 seeded dynamic fields of 15 moving obstacles (dynamic15), 40 s
  flights, the default settings (prioritised relaxation, escape backup with backup_gap 1 m,
  no lag compensation). Its first 1000 seeds are the fields of safety_backup_gap.
trials: 2000
seed: 1000
set: {planner.kind: none}  # the reactive safety filter alone
families:
  - name: dynamic_15
    scenario: dynamic15
settings:
  - name: default
