"""The path-parameter governor (issue 10): the rate's shape against its formula and finite
differences; ``p_ref``, ``v_ref``, ``a_ref`` continuous and consistent (finite differences)
while a vehicle lags and catches up; a reference that waits for a stuck vehicle (never
more than the stop distance ahead) and still lets the stall detector escape; a slow but
moving vehicle that is not taken for a stall; and ``governor: false`` = the planner flights
of the code before the governor (``fixtures/planner``: the same outcomes, lengths and
planner counters, and every logged state and input to 1e-6)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from quadcbf.cli import main
from quadcbf.errors import QuadcbfError
from quadcbf.planning.governor import Governor
from quadcbf.planning.governor import governor_rate
from quadcbf.planning.planner import PlannedReference
from quadcbf.planning.planner import PlannerOptions
from quadcbf.runner import run
from quadcbf.scenarios import load_scenario
from quadcbf.scenarios import validate
from quadcbf.world import ConstantVelocity
from quadcbf.world import Obstacle
from quadcbf.world import ObstacleField
from quadcbf.world import Static
from quadcbf.world.obstacles import Disc

FLIGHTS = Path(__file__).parent / "fixtures" / "planner" / "main_flights.json"
COLUMNS = ("t", "y", "vy", "z", "vz", "phi", "omega", "u1", "u2")
EVERY = 100  # the fixture keeps every 100th row of each column
SEED8 = {  # the lenient planner flight of planner_dense.yaml, seed 8 (three escapes)
    "start": [1.0, 1.0], "goal": [9.0, 9.0], "duration": 30.0, "seed": 8,
    "random_obstacles": {"kind": "dense", "count": 12, "radius": [0.3, 0.5]},
    "controller": {"position": {"cbf": {"alpha": 1.0, "beta": 2.5}}},
    "planner": {"kind": "grid_astar"},
}


def _scenarios(governor: bool | None) -> dict[str, object]:
    """The ``gate`` built-in (movers: replans, blends) and :data:`SEED8` (escapes), with
    ``planner.governor`` set (``None``: not written, as before the governor)."""
    # the mover settings of the planner of before (since changed: horizon 1, window 6, keep)
    before = {"tracking": "time_law", "horizon": 4.0, "stall_window": 3.0,
              "conflict_rule": "latest", "replan_from": "rest"}
    extra = [f"planner.{k}={v}" for k, v in before.items()]
    extra += [] if governor is None else [f"planner.governor={str(governor).lower()}"]
    planner = {"kind": "grid_astar", **before,
               **({} if governor is None else {"governor": governor})}
    return {"gate": load_scenario("gate", extra),
            "lenient_dense_seed8": validate({**SEED8, "planner": planner})}


def flights(governor: bool | None) -> dict[str, dict[str, object]]:
    """Outcome, length, planner counters and every ``every``-th row of each logged column
    (python engine)."""
    out: dict[str, dict[str, object]] = {}
    for name, scenario in _scenarios(governor).items():
        r = run(scenario, engine="python")  # type: ignore[arg-type]
        m = r.metrics
        out[name] = {
            "outcome": str(m["outcome"]), "ticks": len(r.log),
            "planner": {k: m[k] for k in ("planner_replans", "planner_deadlock_escapes",
                                          "planner_failures", "planner_conflicts_unresolved")},
            "columns": {c: np.asarray(r.log[c], dtype=np.float64)[::EVERY] for c in COLUMNS},
        }
    return out


# ------------------------------------------------------------------------------ the rate

@pytest.mark.parametrize("seed", range(3))
def test_rate_is_one_then_falls_smoothly_to_zero(seed: int) -> None:
    rng = np.random.default_rng(seed)
    e0 = float(rng.uniform(0.0, 0.5))
    e1 = e0 + float(rng.uniform(0.2, 1.5))
    errors = np.linspace(0.0, e1 + 0.5, 4001)
    sigma = np.array([governor_rate(float(e), e0, e1)[0] for e in errors])
    dsigma = np.array([governor_rate(float(e), e0, e1)[1] for e in errors])
    assert np.all(sigma[errors <= e0] == 1.0) and np.all(sigma[errors >= e1] == 0.0)
    assert np.all(np.diff(sigma) <= 0.0) and sigma.min() >= 0.0
    # the formula's value at the middle (h(1/2) = 1/2) and σ' by central differences
    assert governor_rate(0.5 * (e0 + e1), e0, e1)[0] == pytest.approx(0.5, abs=1e-12)
    h = errors[1] - errors[0]
    np.testing.assert_allclose((sigma[2:] - sigma[:-2]) / (2 * h), dsigma[1:-1], atol=2e-3)
    # σ' is continuous and vanishes at both ends (the rate meets 1 and 0 without a kink)
    assert abs(dsigma[np.argmin(np.abs(errors - e0))]) < 1e-3
    assert abs(dsigma[np.argmin(np.abs(errors - e1))]) < 1e-3
    assert np.abs(np.diff(dsigma)).max() < 20 * h / (e1 - e0) ** 2


@pytest.mark.parametrize(("error_m", "stop_m", "field"), [
    (0.5, 0.5, "governor_stop_m"), (0.5, 0.2, "governor_stop_m"),
    (float("nan"), 1.0, "governor_error_m"), (-0.1, 1.0, "governor_error_m"),
    (0.3, float("inf"), "governor_stop_m"),
])
def test_bad_governor_settings_are_refused(error_m: float, stop_m: float, field: str) -> None:
    with pytest.raises(QuadcbfError, match=field):
        Governor(error_m, stop_m)
    with pytest.raises(ValueError, match="governor"):
        validate({"planner": {"kind": "grid_astar", "governor": True,
                              "governor_error_m": error_m, "governor_stop_m": stop_m}})


@pytest.mark.parametrize(("setting", "expected"), [
    ("planner.governor_stop_m=0.1", "planner: governor_stop_m must exceed governor_error_m"),
    ("planner.governor=maybe", "planner.governor:"),
    ("planner.governor_error_m=nan", "planner.governor_error_m: must be a finite number"),
])
def test_cli_refuses_bad_governor_settings_in_one_line(
    setting: str, expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", "gate", "--set", setting, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err, err


# ------------------------------------------------------------------- flights of a point

def _reference(governor: bool = True, **options: float) -> PlannedReference:
    field = ObstacleField([Obstacle(Disc(0.6), Static(np.array([5.0, 5.0])))])
    return PlannedReference(np.array([1.0, 1.0]), np.array([9.0, 9.0]), field,
                            (0.0, 10.0, 0.0, 10.0), 0.1, 0.05,
                            PlannerOptions(governor=governor, tracking="time_law", **options))


def _fly(ref: PlannedReference, duration: float, dt: float, vehicle: object
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A kinematic point, ``velocity = vehicle(t, p, p_ref, v_ref)`` (Euler), that the
    reference observes every ``dt``: times, positions, ``p_ref``, ``v_ref``, ``a_ref``."""
    p = ref.start.copy()
    v = np.zeros(2)
    rows = []
    for k in range(round(duration / dt) + 1):
        t = k * dt
        ref.observe(t, np.array([p[0], v[0], p[1], v[1], 0.0, 0.0]))
        pr, vr, ar = ref.state(t)
        rows.append((t, *p, *pr, *vr, *ar))
        v = vehicle(t, p, pr, vr)  # type: ignore[operator]
        p = p + dt * v
    out = np.array(rows)
    return out[:, 0], out[:, 1:3], out[:, 3:5], out[:, 5:7], out[:, 7:9]


def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def _lagging(t: float, p: np.ndarray, pr: np.ndarray, vr: np.ndarray) -> np.ndarray:
    """Tracks the reference, but slows to 10 % between 2 and 6 s (it lags), then catches up."""
    g = 1.0 - 0.9 * _smoothstep((t - 1.5) / 1.0) * (1.0 - _smoothstep((t - 6.0) / 1.0))
    return g * (vr + 2.0 * (pr - p))


def test_governed_reference_is_continuous_while_the_vehicle_lags_and_catches_up() -> None:
    dt = 1e-3
    ref = _reference(governor_error_m=0.2, governor_stop_m=0.7)
    times, p, pr, vr, ar = _fly(ref, 20.0, dt, _lagging)
    error = np.linalg.norm(p - pr, axis=1)
    rate = np.array([governor_rate(float(e), 0.2, 0.7)[0] for e in error])
    # both regimes happened: held back hard while lagging, at full rate after catching up
    assert rate.min() < 0.2 and rate[times > 12.0].min() == 1.0
    assert ref.governor is not None and ref.governor.delay > 1.0
    # no jumps and consistent derivatives: v ≈ dp/dt, a ≈ dv/dt (central differences)
    assert np.abs(np.diff(pr, axis=0)).max() < 1e-3
    assert np.abs(np.diff(vr, axis=0)).max() < 5e-3
    assert np.abs(np.diff(ar, axis=0)).max() < 0.05
    np.testing.assert_allclose((pr[2:] - pr[:-2]) / (2 * dt), vr[1:-1], atol=5e-3)
    # (without the chain-rule term P'τ̈ of a_ref, this is off by more than 0.05)
    np.testing.assert_allclose((vr[2:] - vr[:-2]) / (2 * dt), ar[1:-1], atol=0.03)
    # the reference still gets there, and waited instead of running off
    assert np.allclose(pr[-1], ref.goal) and error.max() < 0.7 + 1e-3
    assert ref.stats.escapes == 0


def test_reference_waits_for_a_stuck_vehicle_and_the_stall_is_still_escaped() -> None:
    def stuck(t: float, p: np.ndarray, pr: np.ndarray, vr: np.ndarray) -> np.ndarray:
        return np.zeros(2)

    stop = 0.8
    governed = _reference(governor_error_m=0.3, governor_stop_m=stop)
    _, p, pr, _, _ = _fly(governed, 12.0, 0.01, stuck)
    ahead = np.linalg.norm(pr - p, axis=1)
    assert ahead.max() <= stop + 1e-3  # it waits, never more than the stop distance ahead
    assert ahead.max() > 0.5 * (0.3 + stop)  # and it did move off and wait
    # the vehicle makes no progress, so the stall detector escapes (the wait is no progress)
    assert governed.stats.escapes >= 1
    # without the governor the same reference runs away from the vehicle
    free = _reference(governor=False)
    _, p, pr, _, _ = _fly(free, 12.0, 0.01, stuck)
    assert np.linalg.norm(pr - p, axis=1).max() > 2.0 * stop


def test_slow_but_moving_vehicle_is_followed_not_escaped() -> None:
    def slow(t: float, p: np.ndarray, pr: np.ndarray, vr: np.ndarray) -> np.ndarray:
        step = pr - p  # at most 0.2 m/s towards the reference (a quarter of its speed)
        n = float(np.linalg.norm(step))
        return step * min(2.0, 0.2 / n) if n > 1e-12 else np.zeros(2)

    ref = _reference(governor_error_m=0.3, governor_stop_m=1.0)
    _, p, pr, _, _ = _fly(ref, 60.0, 0.01, slow)
    # the reference slowed to the vehicle's pace: no escape, no lag beyond the stop
    assert ref.stats.escapes == 0 and ref.stats.replans == 1
    assert np.linalg.norm(pr - p, axis=1).max() <= 1.0 + 1e-3
    assert ref.governor is not None and ref.governor.delay > 20.0
    assert np.linalg.norm(p[-1] - ref.goal) < 0.05


def test_space_time_check_sees_the_reference_where_the_governor_will_have_it() -> None:
    mark = np.array([5.0, 5.0])  # a mover that stands still on the start-goal diagonal
    field = ObstacleField([Obstacle(Disc(0.3), ConstantVelocity(mark, np.zeros(2)))])
    ref = PlannedReference(np.array([1.0, 1.0]), np.array([9.0, 9.0]), field,
                           (0.0, 10.0, 0.0, 10.0), 0.1, 0.05, PlannerOptions(governor=True,
                                                                     tracking="time_law",
                                                                     horizon=4.0))
    plan = ref._timed(np.array([[1.0, 1.0], [9.0, 9.0]]), 0.0)
    assert ref.governor is not None
    ref.governor.t, ref.governor.tau = 10.0, 4.0  # the reference has waited 6 s so far
    # independently: when the plan, on its own clock, first comes within the safe distance
    # plus the mover inflation of the disc
    clock = np.arange(0.0, plan.t_end, 0.01)
    gap = np.linalg.norm(plan.sample(clock) - mark, axis=1) - 0.3 - ref.safe
    tau_hit = float(clock[np.argmax(gap < ref.options.mover_inflation)])
    assert 4.5 < tau_hit < 8.0  # within the 4 s horizon from τ = 4, not from τ = 10
    assert ref._first_conflict(plan, 10.0) == pytest.approx(10.0 + tau_hit - 4.0, abs=0.1)


# ------------------------------------------------------------------------- off = before

def test_governor_off_flies_the_planner_of_before() -> None:
    # recorded at the commit before the governor as SHA-256 digests of every column, and
    # re-recorded once since, when the CLF row was written once for both layers (the two
    # flights moved by at most 1.8e-13). Digests proved to depend on the CPU: at the commit
    # that last recorded them (2491350) this machine (AMD EPYC, no AVX-512) gave other
    # digests for the states and inputs, with the same outcomes, lengths and planner
    # counters, so the fixture now keeps the columns' values (recorded from that commit)
    stored = json.loads(FLIGHTS.read_text())
    flown = flights(False)
    assert flown.keys() == stored.keys()
    for name, got in flown.items():
        want = stored[name]
        assert want["every"] == EVERY
        for key in ("outcome", "ticks", "planner"):
            assert got[key] == want[key], (name, key)
        for c in COLUMNS:
            np.testing.assert_allclose(got["columns"][c], want["columns"][c], rtol=0,  # type: ignore[index]
                                       atol=1e-6, err_msg=f"{name}: {c}")


def test_governor_on_changes_the_lenient_flight_and_is_counted() -> None:
    law = {"kind": "grid_astar", "tracking": "time_law"}
    m = run(validate({**SEED8, "planner": {**law, "governor": True}})).metrics
    assert m["planner_governor_delay_s"] > 0.0 and m["planner_governor_max_error_m"] > 0.0
    assert not m["collision"]
    off = run(validate({**SEED8, "planner": {**law, "governor": False}})).metrics
    assert off["planner_governor_delay_s"] is None
    assert m["path_length_m"] != off["path_length_m"]


if __name__ == "__main__":  # regenerate the fixture (governor off: the flights of before)
    recorded = {name: {**f, "every": EVERY,
                       "columns": {c: v.tolist() for c, v in f["columns"].items()}}  # type: ignore[attr-defined]
                for name, f in flights(False).items()}
    Path(sys.argv[1]).write_text(json.dumps(recorded, indent=1) + "\n")
