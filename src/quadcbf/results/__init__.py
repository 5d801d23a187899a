"""Run results: the step log, its metrics, and the run folder that holds them."""
