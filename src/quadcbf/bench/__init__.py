"""Benchmarks: control-step latency against obstacle count per QP path, the cvxpy baseline,
and campaign throughput (``quadcbf bench``)."""
