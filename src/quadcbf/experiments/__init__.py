"""Experiments: campaigns of seeded trials, parameter sweeps, their execution and reports."""
