name: safety_backup_gap
description: >-
  Issue 8 ablation: the backup's trigger on 1000 seeded dynamic15 fields (40 s flights,
  default gains): v0.2's brake (the default before the escape backup), and the escape backup
  challenging relaxed answers whose given row is nearer than 0.25 m or 1 m (the default).
trials: 1000
seed: 1000
set: {planner.kind: none}  # the reactive safety filter alone
families:
  - name: dynamic_15
    scenario: dynamic15
settings:
  - name: brake
    set: {controller.position.backup: brake}
  - name: escape_gap_0.25
    set: {controller.position.backup: escape, controller.position.backup_gap: 0.25}
  - name: escape_gap_1
    set: {controller.position.backup: escape, controller.position.backup_gap: 1.0}
