"""Experiments: campaigns of seeded trials, parameter sweeps, their execution and reports.

The chain, one module a step (see ``docs/experiments.md``)::

    spec (YAML) ─► plan: trials (validated scenario + seed, identity hash)
                 ─► executors: serial | local process pool | Dask ─► trial: run() → one row
                 ─► store: one part file a trial, compacted to Parquet + CSV + metadata
                 ─► report: summary tables, figures, the paper's table

Only :mod:`quadcbf.experiments.trial` calls the simulator (through
:func:`quadcbf.runner.run`); the report only reads results tables.
"""
