"""The tables of the governor campaigns (docs/planner.md): one row per setting, the goal
rate with its 95 % Wilson interval, collisions, the smallest true-geometry clearance, the
path against the field's shortest, the time to goal, escapes and the governor's delay.

Run after a campaign: python docs/experiments/planner_governor_table.py runs/planner_governor
(a run folder), or on a stored table: ... docs/experiments/results/planner_governor_100.csv
(``--columns``: write the columns this table reads, from a run folder to a CSV file:
``... runs/X --columns docs/experiments/results/X.csv``).
"""

import sys

import pandas as pd

from quadcbf.experiments.report import relaxed_trials
from quadcbf.experiments.stats import wilson

COLUMNS = [
    "trial_id", "setting", "seed", "field_id", "status", "outcome", "goal_reached",
    "collision", "min_clearance_all_m", "min_clearance_m", "final_error_m", "path_length_m",
    "shortest_path_m", "path_length_ratio", "time_to_goal", "t_end", "planner_replans",
    "planner_deadlock_escapes", "planner_failures", "planner_conflicts_unresolved",
    "planner_time_p50_ms", "planner_governor_delay_s", "planner_governor_max_error_m",
    "position_relaxed", "attitude_relaxed", "position_rows_gave_steps",
    "attitude_rows_gave_steps", "position_wall_gave_steps", "attitude_wall_gave_steps",
    "position_full_qp_steps", "attitude_full_qp_steps", "position_emergency",
    "attitude_emergency", "position_backup", "position_qp_failures", "attitude_qp_failures",
]
source = sys.argv[1] if len(sys.argv) > 1 else "runs/planner_governor"
if source.endswith(".csv"):
    df = pd.read_csv(source)
else:
    df = pd.read_parquet(f"{source}/results.parquet")
    if "--columns" in sys.argv:
        keep = df[[c for c in COLUMNS if c in df]].sort_values(["setting", "seed"])
        keep.to_csv(sys.argv[sys.argv.index("--columns") + 1], index=False)
errors = int((df["status"] != "ok").sum())
df = df[df["status"] == "ok"]
print("| setting | goal reached [95 % Wilson] | collisions | min clearance (all) "
      "| path / shortest: mean (reached) | time to goal: mean (max) | not reached "
      "| escapes | relaxed / backup / failed-QP trials | governor delay: mean |")
print("|---|---|---|---|---|---|---|---|---|---|")
for name, g in df.groupby("setting"):
    n = len(g)
    goal = int(g["goal_reached"].sum())
    hits = int(g["collision"].sum())
    reached = g[g["goal_reached"]]
    missed = g[~g["goal_reached"]]
    why = ", ".join(f"{o} ×{c}" for o, c in missed["outcome"].value_counts().items()) or "-"
    relaxed = int(relaxed_trials(g).sum())
    backup = int((g["position_backup"] > 0).sum())
    failed = int(((g["position_qp_failures"] + g["attitude_qp_failures"]) > 0).sum())
    delay = g["planner_governor_delay_s"] if "planner_governor_delay_s" in g else None
    delay_text = "-" if delay is None or delay.isna().all() else f"{delay.mean():.1f} s"
    print(
        f"| {name} | {goal}/{n} = {wilson(goal, n).pct()} | {hits} "
        f"| {g['min_clearance_all_m'].min():.3f} m "
        f"| {g['path_length_ratio'].mean():.3f} ({reached['path_length_ratio'].mean():.3f}) "
        f"| {reached['time_to_goal'].mean():.1f} s ({reached['time_to_goal'].max():.1f} s) "
        f"| {why} | {int(g['planner_deadlock_escapes'].sum())} "
        f"| {relaxed} / {backup} / {failed} | {delay_text} |"
    )
if errors:
    print(f"\n{errors} trial(s) with status other than ok (not in the table)")
