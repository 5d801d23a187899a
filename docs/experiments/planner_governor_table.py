"""The tables of the governor campaigns (docs/planner.md): one row per setting, the goal
rate with its 95 % Wilson interval, collisions, the smallest true-geometry clearance, the
path against the field's shortest, the time to goal, escapes and the governor's delay.

Run after a campaign: python docs/experiments/planner_governor_table.py runs/planner_governor
"""

import sys

import pandas as pd

from quadcbf.experiments.stats import wilson

folder = sys.argv[1] if len(sys.argv) > 1 else "runs/planner_governor"
df = pd.read_parquet(f"{folder}/results.parquet")
errors = int((df["status"] != "ok").sum())
df = df[df["status"] == "ok"]
print("| setting | goal reached [95 % Wilson] | collisions | min clearance (all) "
      "| path / shortest: mean (reached) | time to goal: mean (max) | not reached "
      "| escapes | governor delay: mean |")
print("|---|---|---|---|---|---|---|---|---|")
for name, g in df.groupby("setting", sort=False):
    n = len(g)
    goal = int(g["goal_reached"].sum())
    hits = int(g["collision"].sum())
    reached = g[g["goal_reached"]]
    missed = g[~g["goal_reached"]]
    why = ", ".join(f"{o} ×{c}" for o, c in missed["outcome"].value_counts().items()) or "-"
    delay = g["planner_governor_delay_s"] if "planner_governor_delay_s" in g else None
    delay_text = "-" if delay is None or delay.isna().all() else f"{delay.mean():.1f} s"
    print(
        f"| {name} | {goal}/{n} = {wilson(goal, n).pct()} | {hits} "
        f"| {g['min_clearance_all_m'].min():.3f} m "
        f"| {g['path_length_ratio'].mean():.3f} ({reached['path_length_ratio'].mean():.3f}) "
        f"| {reached['time_to_goal'].mean():.1f} s ({reached['time_to_goal'].max():.1f} s) "
        f"| {why} | {int(g['planner_deadlock_escapes'].sum())} | {delay_text} |"
    )
if errors:
    print(f"\n{errors} trial(s) with status other than ok (not in the table)")
