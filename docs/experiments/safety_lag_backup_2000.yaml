name: safety_lag_backup_2000
description: >-
  Issue 8: 2000 seeded dynamic fields of 15 moving obstacles (dynamic15), 40 s flights,
  default gains with the lag compensation (predictive) and the escape backup on at the
  backup_gap of its time (0.05 m). Its first 1000 seeds pair with safety_backup_gap.
trials: 2000
seed: 1000
set: {planner.kind: none}  # the reactive safety filter alone
families:
  - name: dynamic_15
    scenario: dynamic15
settings:
  - name: predictive_escape
    set: {controller.position.lag_compensation: predictive, controller.position.backup: escape,
          controller.position.backup_gap: 0.05}
