"""The metrics' own arithmetic against NumPy's, to the bit: the percentiles read from one
partition (``results.metrics.percentiles``) against ``np.percentile``, and the per-step
distance against ``np.linalg.norm(..., axis=1)``; then every metric of real flights against
the same metrics computed with NumPy's calls in their place."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from quadcbf.engine import run_flight
from quadcbf.results import metrics
from quadcbf.results.metrics import compute_metrics
from quadcbf.results.metrics import percentiles
from quadcbf.runner import geometry_of
from quadcbf.scenarios import build
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import resolve


def _arrays() -> list[np.ndarray]:
    rng = np.random.default_rng(7)
    out = [rng.lognormal(-12, 1.0, size) for size in (1, 2, 3, 4, 5, 99, 100, 101, 10001)]
    out.append(np.full(50, 3.25e-6))  # all equal
    out.append(np.repeat(rng.uniform(0, 1, 7), 13))  # many ties
    out.append(rng.normal(0, 1e300, 257))  # large magnitudes of both signs
    return out


@pytest.mark.parametrize("qs", [(50.0, 99.0), (0.0, 100.0), (25.0, 50.0, 75.0, 90.0), (0.5, 99.5)])
def test_percentiles_equal_numpys_to_the_bit(qs: tuple[float, ...]) -> None:
    for x in _arrays():
        expected = [float(v) for v in np.percentile(x, qs)]
        got = percentiles(x, qs)
        assert got == expected, (x.size, qs, got, expected)


def test_percentiles_refuse_what_they_cannot_read() -> None:
    with pytest.raises(ValueError, match="non-empty 1-D"):
        percentiles(np.zeros(0), (50.0,))
    with pytest.raises(ValueError, match="non-empty 1-D"):
        percentiles(np.zeros((3, 2)), (50.0,))


def test_distance_equals_the_norm_to_the_bit() -> None:
    rng = np.random.default_rng(3)
    dy = rng.normal(0, 5, 10001)
    dz = rng.normal(0, 5, 10001)
    dy[:3] = (0.0, 1e-200, 1e150)
    dz[:3] = (0.0, 1e-200, -1e150)
    expected = np.linalg.norm(np.column_stack([dy, dz]), axis=1)
    assert np.array_equal(metrics._distance(dy, dz), expected)


def _numpy_metrics(monkeypatch: pytest.MonkeyPatch, log: Any, geometry: Any, outcome: str) -> Any:
    """The metrics with NumPy's calls in place of the two helpers."""
    with monkeypatch.context() as patch:
        patch.setattr(metrics, "percentiles",
                      lambda x, qs: [float(v) for v in np.percentile(x, qs)])
        patch.setattr(metrics, "_distance",
                      lambda dy, dz: np.linalg.norm(np.column_stack([dy, dz]), axis=1))
        return compute_metrics(log, geometry, outcome, logged_clearance=True)


@pytest.mark.parametrize("name", ["dynamic15", "dense12"])
def test_flight_metrics_equal_those_with_numpys_calls(
    monkeypatch: pytest.MonkeyPatch, name: str
) -> None:
    scenario = resolve(load_scenario(name, ["duration=3.0", "planner.kind=none"]))
    sim = run_flight(build(scenario).simulator, scenario.start_state(), "compiled")
    geometry = geometry_of(scenario)
    ours = compute_metrics(sim.log, geometry, str(sim.outcome), logged_clearance=True)
    theirs = _numpy_metrics(monkeypatch, sim.log, geometry, str(sim.outcome))
    assert ours.keys() == theirs.keys()
    differ = [k for k in ours if not (ours[k] == theirs[k] or (ours[k] != ours[k]
                                                                 and theirs[k] != theirs[k]))]
    assert not differ, {k: (ours[k], theirs[k]) for k in differ}
    assert ours["path_length_m"] > 0 and ours["step_time_p99_us"] >= ours["step_time_p50_us"]
