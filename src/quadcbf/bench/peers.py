"""Peer benchmark: cbfpy's ``safety_filter`` on the position layer's barrier rows.

What is compared
----------------
The position layer (:mod:`quadcbf.kernels.position`) treats the vehicle as a double
integrator, position ``p = (y, z)``, velocity ``v``, control ``a = (a_y, a_z)``, and imposes
for every barrier ``h`` the high-order condition (:mod:`quadcbf.kernels.barriers`)

    ḧ + β ḣ + α h >= 0                                        (α, β = settings.cbf)

* obstacle ``j`` with centre ``o_j(t)`` and ``R_j = r_j + collision_radius + safety_margin``:
  ``h = |p - o|² - R²``, ``ḣ = 2(p - o)ᵀ(v - ȯ)``, ``ḧ = 2|v - ȯ|² + 2(p - o)ᵀ(a - ö)``,
  so the row is ``2(p - o)ᵀ a >= 2(p - o)ᵀö - 2|v - ȯ|² - βḣ - αh``;
* arena side with inward normal ``n`` and offset ``d``: ``h = nᵀp - d - inflation``,
  ``ḣ = nᵀv``, ``ḧ = nᵀa``, the row ``nᵀa >= -βnᵀv - αh``.

Both sides solve the same *safety-filter* QP

    minimise |a - u_nom|²   subject to   G a >= c  (the rows above),   lb <= a <= ub,

where ``u_nom`` is the LQR law the position CLF is built from (:func:`nominal_input`) and
the box is the outer box of the layer's actuator polytope (:func:`actuator_box`; cbfpy takes
only box limits, so the tilt rows ``±a_y - tan φ_max a_z <= tan φ_max g`` are replaced, on
both sides, by the box they imply at full thrust).

How cbfpy is made to see the time-varying barrier exactly
---------------------------------------------------------
cbfpy differentiates ``h`` along ``ż = f(z) + g(z)u`` only (no ``∂h/∂t``). Its state is
therefore augmented with the obstacles' states, ``z = (p, v, o_1..o_N, ȯ_1..ȯ_N)`` of
dimension ``4 + 4N``, with ``f(z) = (v, 0, ȯ, ö)`` (``ö`` passed as a non-differentiated
argument, the snapshot's acceleration) and ``g(z) = (0, I, 0, 0)``. Then its Lie derivatives
are the total time derivatives above. Its relative-degree-2 condition is
``Ḣ₁ + k₁H₁ >= 0`` with ``H₁ = ḣ + k₂h`` (``alpha = k₁·``, ``alpha_2 = k₂·``), i.e.
``ḧ + (k₁ + k₂)ḣ + k₁k₂h >= 0``; choosing ``k₁,₂ = (β ∓ √(β² - 4α))/2`` (real since the
settings demand ``β² >= 4α``) gives ``k₁ + k₂ = β`` and ``k₁k₂ = α``: our rows exactly.

Answers are checked against an exact active-set solve (DAQP) of the same QP, its rows
built by the NumPy code of :mod:`quadcbf.bench.cvxpy_baseline`; cbfpy's solvers are
iterative (``qpax``: a primal-dual interior point method, hard constraints; ``elastiqp``: an
L1-elastic QP, exact when every multiplier is below its penalty), so they agree to about
their tolerance ``solver_tol``. Timings are wall-clock ``perf_counter`` per call around a
``block_until_ready``'d result, after a warm-up that includes JIT compilation; every call
does the full work (cbfpy: Lie derivatives by autodiff, QP data and solve). Our side is
timed three ways on the same states: the position layer as shipped
(``HierarchicalController.step(..., part="position")``: kernel rows, position QP, mapping;
the denominator of ``ratio``), the same safety-filter QP with the kernel rows
(:func:`quadcbf.kernels.barriers.barrier_rows`) and DAQP (:func:`layer_filter`), and the
NumPy rows with DAQP.
"""

from __future__ import annotations

import importlib.util
import math
import os
import sys
import time
from collections.abc import Callable
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcbf.bench.cvxpy_baseline import barrier_rows as numpy_rows
from quadcbf.bench.harness import time_calls
from quadcbf.controllers.hierarchical import HierarchicalController
from quadcbf.controllers.params import controller_params
from quadcbf.controllers.reference import Reference
from quadcbf.controllers.reference import SetPoint
from quadcbf.kernels.barriers import barrier_rows as kernel_rows
from quadcbf.kernels.layout import Memory
from quadcbf.settings import ControllerSettings
from quadcbf.settings import PositionSettings
from quadcbf.settings import Rates
from quadcbf.settings import VehicleParams
from quadcbf.world.arena import Arena
from quadcbf.world.obstacles import ObstacleSnapshot

Array = NDArray[np.float64]

ROW_NAME = "cbfpy safety_filter (position rows)"
INSTALL_HINT = "the peer benchmark needs cbfpy (and JAX): pip install 'quadcbf[peers]'"
BACKENDS = ("elastiqp", "qpax")
DEFAULT_TOL = 1e-6
_BIG = 1e30  # DAQP's "no bound"


# -- the problem, as our position layer states it ------------------------------------
@dataclass(frozen=True)
class FilterProblem:
    """The safety-filter QP of one state: ``min |a - u_nom|²`` s.t. ``G a >= c``,
    ``lb <= a <= ub`` (``G`` is M×2, obstacle rows first, then the four walls)."""

    G: Array
    c: Array
    lb: Array
    ub: Array
    u_nom: Array

    @property
    def rows(self) -> int:
        """Number of barrier rows."""
        return int(self.c.shape[0])


def hocbf_gains(alpha: float, beta: float) -> tuple[float, float]:
    """``(k₁, k₂)`` with ``k₁ + k₂ = β`` and ``k₁k₂ = α``: the roots of
    ``s² - βs + α``, so that cbfpy's ``Ḣ₁ + k₁H₁ >= 0``, ``H₁ = ḣ + k₂h`` is our
    ``ḧ + βḣ + αh >= 0``."""
    disc = beta * beta - 4.0 * alpha
    if disc < 0.0:
        raise ValueError("the HOCBF needs beta^2 >= 4 alpha")
    root = math.sqrt(disc)
    return 0.5 * (beta - root), 0.5 * (beta + root)


def inflation(settings: PositionSettings, vehicle: VehicleParams) -> float:
    """What is added to every obstacle radius and taken off every wall distance."""
    return vehicle.collision_radius + settings.safety_margin


def actuator_box(
    settings: PositionSettings, vehicle: VehicleParams
) -> tuple[Array, Array] | None:
    """The box of ``a`` that cbfpy's ``u_min``/``u_max`` can state: ``-g <= a_z <=
    (u1_max/m) cos φ_max - g`` (the layer's thrust bounds) and ``|a_y| <= tan φ_max ·
    (u1_max/m) cos φ_max`` (its tilt rows at full thrust). ``None`` for unlimited thrust."""
    g = vehicle.gravity
    az_max = 2.0 * vehicle.max_rotor_force / vehicle.mass * math.cos(settings.max_tilt) - g
    if not math.isfinite(az_max):
        return None
    ay_max = math.tan(settings.max_tilt) * (az_max + g)
    return np.array([-ay_max, -g]), np.array([ay_max, az_max])


def _box_bounds(box: tuple[Array, Array] | None) -> tuple[Array, Array]:
    """``box`` as ``(lb, ub)``, or the unbounded box ``(-∞, ∞)²`` for ``None`` (unlimited
    thrust, :func:`actuator_box`)."""
    return box if box is not None else (np.full(2, -math.inf), np.full(2, math.inf))


def _unsolved_error(flag: int) -> ValueError:
    """The error raised when DAQP ends with exit ``flag`` other than 1 or 2 (solved)."""
    return ValueError(f"the safety-filter QP was not solved (DAQP exit flag {flag})")


def nominal_input(
    state: Array, settings: PositionSettings, reference: Reference, t: float = 0.0
) -> Array:
    """``u_nom = a_ref - k_p (p - p_ref) - k_d (v - v_ref)``: the LQR law of the double
    integrator whose Riccati solution is the position CLF, ``k_p = √(q_pos/r)``,
    ``k_d = √(q_vel/r + 2k_p)``."""
    clf = settings.clf
    kp = math.sqrt(clf.q_pos / clf.r)
    kd = math.sqrt(clf.q_vel / clf.r + 2.0 * kp)
    p_ref, v_ref, a_ref = reference.state(t)
    p = np.array([state[0], state[2]])
    v = np.array([state[1], state[3]])
    return np.asarray(a_ref - kp * (p - p_ref) - kd * (v - v_ref), dtype=float)


def filter_problem(
    state: Array,
    snapshot: ObstacleSnapshot,
    settings: PositionSettings,
    vehicle: VehicleParams,
    arena: Arena | None,
    u_nom: Array,
    box: tuple[Array, Array] | None = None,
) -> FilterProblem:
    """The rows at ``state``, built by NumPy (:func:`quadcbf.bench.cvxpy_baseline.barrier_rows`):
    the time-varying disc barriers and (when the settings impose them) the wall barriers,
    with the box of :func:`actuator_box` unless ``box`` is given."""
    walls = arena if settings.wall_barrier else None
    G, c = numpy_rows(
        state, snapshot, walls, inflation(settings, vehicle), settings.cbf.alpha,
        settings.cbf.beta,
    )
    if box is None:
        box = actuator_box(settings, vehicle)
    lb, ub = _box_bounds(box)
    return FilterProblem(G, c, lb, ub, np.asarray(u_nom, dtype=float))


def layer_filter(
    settings: PositionSettings,
    vehicle: VehicleParams,
    arena: Arena | None,
    box: tuple[Array, Array] | None,
) -> Callable[[Array, ObstacleSnapshot, Array], Array]:
    """Our side of the same safety-filter QP: ``(state, snapshot, u_nom) -> a`` with the
    rows filled by the position layer's own kernel
    (:func:`quadcbf.kernels.barriers.barrier_rows`, constraint selection off so that every
    row is in) and the QP solved by DAQP (no reference: ``u_nom`` is given)."""
    import daqp

    full = ControllerSettings(position=settings.model_copy(update={"selection": False}))
    params, flags = controller_params(full, vehicle, arena, Rates(), None, True, False)
    lb, ub = _box_bounds(box)
    lb = np.maximum(lb, -_BIG)
    ub = np.minimum(ub, _BIG)
    H = 2.0 * np.eye(2)
    buffers: dict[int, tuple[Array, Array, Array, NDArray[np.int64]]] = {}

    def solve(state: Array, snapshot: ObstacleSnapshot, u_nom: Array) -> Array:
        table = snapshot.table
        cap = table.shape[0] + 4
        if cap not in buffers:
            buffers[cap] = (
                np.zeros((cap, 2)), np.zeros(cap), np.zeros(cap), np.zeros(cap, dtype=np.int64)
            )
        G, c, h, keep = buffers[cap]
        m = kernel_rows(state, table, params, flags, math.inf, G, c, h, keep)
        upper = np.full(2 + m, _BIG)
        upper[:2] = ub
        lower = np.empty(2 + m)
        lower[:2] = lb
        lower[2:] = c[:m]
        sense = np.zeros(2 + m, dtype=np.int32)
        x, _fval, flag, _info = daqp.solve(H, -2.0 * u_nom, G[:m], upper, lower, sense)
        if flag not in (1, 2):
            raise _unsolved_error(flag)
        return np.asarray(x)

    return solve


def position_layer(
    settings: PositionSettings,
    vehicle: VehicleParams,
    arena: Arena | None,
    reference: Reference,
) -> Callable[[float, Array, ObstacleSnapshot], Array]:
    """Our position layer as shipped: ``(t, state, snapshot) -> a`` by
    ``HierarchicalController.step(t, state, snapshot, part="position")`` (kernel rows,
    constraint selection, position QP on the compiled solver, mapping). Each call may go
    back in time (the controller's last time is forgotten first)."""
    ctrl = HierarchicalController(ControllerSettings(position=settings), vehicle, reference, arena)
    memory = ctrl.memory

    def solve(t: float, state: Array, snapshot: ObstacleSnapshot) -> Array:
        memory[Memory.LAST_TIME] = -math.inf
        return ctrl.step(t, state, snapshot, "position").a

    return solve


def solve_exact(problem: FilterProblem) -> tuple[Array, Array]:
    """The answer of :class:`FilterProblem` by DAQP (a dual active-set method, exact up to
    round-off) and the multipliers of ``[box; rows]``. Raises ``ValueError`` if the QP
    is not solved (infeasible)."""
    import daqp

    H = 2.0 * np.eye(2)
    f = -2.0 * problem.u_nom
    upper = np.concatenate([np.minimum(problem.ub, _BIG), np.full(problem.rows, _BIG)])
    lower = np.concatenate([np.maximum(problem.lb, -_BIG), problem.c])
    sense = np.zeros(upper.shape[0], dtype=np.int32)
    x, _fval, flag, info = daqp.solve(H, f, np.ascontiguousarray(problem.G), upper, lower, sense)
    if flag not in (1, 2):
        raise _unsolved_error(flag)
    return np.asarray(x, dtype=float), np.asarray(info["lam"], dtype=float)


# -- the same problem for cbfpy -------------------------------------------------------
def augmented_state(state: Array, snapshot: ObstacleSnapshot) -> tuple[Array, Array]:
    """cbfpy's state ``z = (y, z, ẏ, ż, o_1..o_N, ȯ_1..ȯ_N)`` (``4 + 4N``) and the
    argument ``ö`` (``2N``, row-major), from our ``x = [y, ẏ, z, ż, φ, φ̇]``."""
    head = np.array([state[0], state[2], state[1], state[3]], dtype=float)
    z = np.concatenate([head, snapshot.position.ravel(), snapshot.velocity.ravel()])
    return z, np.ascontiguousarray(snapshot.acceleration, dtype=float).ravel()


def configure_jax() -> None:
    """cbfpy's recommended CPU settings: before JAX is first imported, default
    ``JAX_PLATFORMS=cpu``, ``JAX_ENABLE_X64=1``, single-threaded Eigen
    (``XLA_FLAGS=--xla_cpu_multi_thread_eigen=false``) and ``OPENBLAS_NUM_THREADS=1``
    (variables already set are left alone); in any case switch JAX to float64."""
    if "jax" not in sys.modules:
        os.environ.setdefault("JAX_PLATFORMS", "cpu")
        os.environ.setdefault("JAX_ENABLE_X64", "1")
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        flags = os.environ.get("XLA_FLAGS", "")
        if "xla_cpu_multi_thread_eigen" not in flags:
            os.environ["XLA_FLAGS"] = (flags + " --xla_cpu_multi_thread_eigen=false").strip()
    import jax

    jax.config.update("jax_enable_x64", True)


def require_cbfpy() -> None:
    """Configure JAX (:func:`configure_jax`) and import cbfpy, or raise ``ImportError``
    naming the extra that installs it."""
    try:
        configure_jax()
        import cbfpy  # noqa: F401
    except ImportError as exc:
        raise ImportError(INSTALL_HINT) from exc


def available_backends() -> tuple[str, ...]:
    """The cbfpy backends installed here (``elastiqp`` is an extra of cbfpy's own)."""
    return tuple(b for b in BACKENDS if importlib.util.find_spec(b) is not None)


def make_cbfpy_filter(
    radius: Array,
    settings: PositionSettings,
    vehicle: VehicleParams,
    arena: Arena | None,
    backend: str = "elastiqp",
    solver_tol: float = DEFAULT_TOL,
) -> Any:
    """cbfpy's ``CBF`` for the obstacles of ``radius`` (N,), the walls of ``arena`` and the
    box of :func:`actuator_box`, hard constraints with ``qpax`` (``relax_qp=False``) or
    cbfpy's elastic form with ``elastiqp`` (its only form; default penalties 1e3 on the
    barriers and 1e5 on the box). Call it as ``cbf.safety_filter(z, u_nom, acc)`` with
    ``z, acc`` from :func:`augmented_state`. Switches JAX to float64 (our side's precision
    and a requirement of ``elastiqp``)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    require_cbfpy()
    if backend not in available_backends():
        raise ImportError(f"cbfpy's {backend} backend is not installed: {INSTALL_HINT}")
    import jax.numpy as jnp
    from cbfpy import CBF
    from cbfpy import CBFConfig

    n_obs = int(radius.shape[0])
    R = np.asarray(radius, dtype=float) + inflation(settings, vehicle)
    R2 = jnp.asarray(R * R)
    walls = settings.wall_barrier and arena is not None
    if arena is not None:
        normals, offsets = arena.half_planes()
    else:
        normals, offsets = np.zeros((0, 2)), np.zeros(0)
    normals_j = jnp.asarray(normals)
    wall_off = jnp.asarray(offsets + inflation(settings, vehicle))
    k1, k2 = hocbf_gains(settings.cbf.alpha, settings.cbf.beta)
    n = 4 + 4 * n_obs
    g_mat = np.zeros((n, 2))
    g_mat[2:4] = np.eye(2)
    g_j = jnp.asarray(g_mat)
    box = actuator_box(settings, vehicle)
    limits: dict[str, Any] = {}
    if box is not None:
        limits = {"u_min": box[0], "u_max": box[1]}

    class PositionRows(CBFConfig):
        """Double integrator + obstacles' states; obstacle and wall barriers of degree 2."""

        def __init__(self) -> None:
            super().__init__(
                n=n,
                m=2,
                relax_qp=backend != "qpax",
                solver_tol=solver_tol,
                backend=backend,
                init_args=(np.zeros(2 * n_obs),),
                **limits,
            )

        def f(self, z: Any, acc: Any) -> Any:
            # ṗ = v, v̇ = 0 (+ g u), ȯ = ȯ, (ȯ)˙ = ö
            return jnp.concatenate([z[2:4], jnp.zeros(2), z[4 + 2 * n_obs :], acc])

        def g(self, z: Any, acc: Any) -> Any:
            return g_j

        def h_2(self, z: Any, acc: Any) -> Any:
            p = z[0:2]
            d = p[None, :] - z[4 : 4 + 2 * n_obs].reshape(n_obs, 2)
            h_obs = jnp.sum(d * d, axis=1) - R2
            if not walls:
                return h_obs
            return jnp.concatenate([h_obs, normals_j @ p - wall_off])

        def alpha(self, h: Any, acc: Any) -> Any:
            return k1 * h

        def alpha_2(self, h_2: Any, acc: Any) -> Any:
            return k2 * h_2

    return CBF.from_config(PositionRows())


def cbfpy_rows(cbf: Any, z: Array, acc: Array) -> tuple[Array, Array]:
    """cbfpy's barrier rows at ``z`` in our form ``G a >= c`` (its ``G_qp x <= h_qp``
    without the box rows): ``G = L_g H₁``, ``c = -L_f H₁ - k₁H₁``."""
    *_, G, h = cbf.qp_data(z, np.zeros(2), acc)
    m = cbf.num_cbf
    return -np.asarray(G)[:m], -np.asarray(h)[:m]


# -- timing ---------------------------------------------------------------------------
@dataclass(frozen=True)
class PeerResult:
    """cbfpy's answers and timings on a set of states, beside the exact answers and our
    timings on the same states (microseconds per call): ``ours_us`` our position layer as
    shipped (:func:`position_layer`), ``filter_us`` the same safety-filter QP with the
    kernel rows and DAQP (:func:`layer_filter`), ``ours_numpy_us`` with the NumPy rows."""

    backend: str
    solver_tol: float
    obstacles: int
    answers: Array
    exact: Array
    times_us: Array
    ours_us: Array
    filter_us: Array
    ours_numpy_us: Array
    compile_s: float
    max_multiplier: float
    layer_error: float

    @property
    def max_answer_error(self) -> float:
        """``max |a_cbfpy - a_exact|`` (∞-norm) over the states."""
        return float(np.max(np.abs(self.answers - self.exact)))

    def row(self) -> dict[str, Any]:
        """JSON-ready row: medians (and p90s) in µs of cbfpy's calls (``median_us``), our
        position layer's (``ours_…``: rows + position QP + mapping), our kernel-rows safety
        filter's (``filter_…``: rows + DAQP) and our NumPy-rows filter's (``ours_numpy_…``),
        and cbfpy's median over each of ours (``ratio``, ``ratio_filter``, ``ratio_numpy``)."""
        medians = {
            name: float(np.median(times))
            for name, times in (
                ("median_us", self.times_us),
                ("ours_median_us", self.ours_us),
                ("filter_median_us", self.filter_us),
                ("ours_numpy_median_us", self.ours_numpy_us),
            )
        }
        cbfpy = medians["median_us"]
        return {
            "name": ROW_NAME,
            "backend": self.backend,
            "solver_tol": self.solver_tol,
            "obstacles": self.obstacles,
            "calls": int(self.times_us.shape[0]),
            "median_us": cbfpy,
            "p90_us": float(np.percentile(self.times_us, 90)),
            "ours": "position layer (HierarchicalController.step, part='position')",
            "ours_median_us": medians["ours_median_us"],
            "ours_p90_us": float(np.percentile(self.ours_us, 90)),
            "ratio": cbfpy / medians["ours_median_us"],
            "filter_median_us": medians["filter_median_us"],
            "ratio_filter": cbfpy / medians["filter_median_us"],
            "ours_numpy_median_us": medians["ours_numpy_median_us"],
            "ratio_numpy": cbfpy / medians["ours_numpy_median_us"],
            "max_answer_error": self.max_answer_error,
            "max_multiplier": self.max_multiplier,
            "layer_error": self.layer_error,
            "compile_s": self.compile_s,
        }


def cbfpy_available() -> bool:
    """Whether cbfpy can be imported here (without importing it or JAX)."""
    return importlib.util.find_spec("cbfpy") is not None


def cbfpy_position_filter(
    states: Sequence[Array],
    snapshots: Sequence[ObstacleSnapshot],
    settings: PositionSettings,
    vehicle: VehicleParams,
    arena: Arena | None,
    reference: Reference,
    *,
    backend: str = "elastiqp",
    solver_tol: float = DEFAULT_TOL,
    rounds: int = 3,
    times: Sequence[float] | None = None,
) -> PeerResult:
    """cbfpy's ``safety_filter`` on the position rows of every ``(state, snapshot)``,
    timed per call, beside the exact answer (NumPy rows + DAQP) and three timings of our
    side on the same states (:class:`PeerResult`).

    All snapshots must have the same obstacle radii (cbfpy compiles for one state size and
    its barrier holds the radii). Only the hard time-varying disc barrier is covered (the
    default settings); ``times`` (default 0) are passed to ``reference`` for ``u_nom`` and
    to our position layer. The ``rounds`` timed passes over the states alternate between
    the sides, so that machine load falls on all alike.
    """
    if not states or len(states) != len(snapshots):
        raise ValueError("need as many snapshots as states, and at least one")
    if settings.obstacle_barrier != "time_varying" or settings.cbf_slack != "none":
        raise ValueError("the peer benchmark covers hard time-varying obstacle barriers only")
    radius = snapshots[0].radius
    if any(not np.array_equal(s.radius, radius) for s in snapshots):
        raise ValueError("every snapshot must hold the same obstacles (radii)")
    cbf = make_cbfpy_filter(radius, settings, vehicle, arena, backend, solver_tol)
    import jax
    import jax.numpy as jnp

    box = actuator_box(settings, vehicle)
    ts = [float(t) for t in times] if times is not None else [0.0] * len(states)
    u_nom = [nominal_input(x, settings, reference, t) for x, t in zip(states, ts, strict=True)]
    solved = [
        solve_exact(filter_problem(x, s, settings, vehicle, arena, u, box))
        for x, s, u in zip(states, snapshots, u_nom, strict=True)
    ]
    exact = np.array([a for a, _ in solved])
    max_lam = max(float(np.max(np.abs(lam), initial=0.0)) for _, lam in solved)
    fast = layer_filter(settings, vehicle, arena, box)
    layer = np.array([fast(x, s, u) for x, s, u in zip(states, snapshots, u_nom, strict=True)])
    shipped = position_layer(settings, vehicle, arena, reference)
    # inputs on the device before timing (a host-to-device copy is not cbfpy's work)
    zs, accs, us = [], [], []
    for x, s, u in zip(states, snapshots, u_nom, strict=True):
        z, acc = augmented_state(x, s)
        zs.append(jax.device_put(jnp.asarray(z)))
        accs.append(jax.device_put(jnp.asarray(acc)))
        us.append(jax.device_put(jnp.asarray(u)))
    filt = cbf.safety_filter
    start = time.perf_counter()
    filt(zs[0], us[0], accs[0]).block_until_ready()
    compile_s = time.perf_counter() - start
    answers = np.array(
        [np.asarray(filt(zs[i], us[i], accs[i]).block_until_ready()) for i in range(len(zs))]
    )

    def theirs(i: int) -> object:
        return filt(zs[i], us[i], accs[i]).block_until_ready()

    def ours(i: int) -> object:
        return shipped(ts[i], states[i], snapshots[i])

    def ours_filter(i: int) -> object:
        return fast(states[i], snapshots[i], u_nom[i])

    def ours_numpy(i: int) -> object:
        pr = filter_problem(states[i], snapshots[i], settings, vehicle, arena, u_nom[i], box)
        return solve_exact(pr)

    index = list(range(len(states)))
    sides = (theirs, ours, ours_filter, ours_numpy)
    for fn in sides:  # warm-up (cbfpy's compile ran above)
        time_calls(fn, index, warmup=1, repeats=0)
    timed: list[list[Array]] = [[] for _ in sides]
    for _ in range(rounds):
        for k, fn in enumerate(sides):
            timed[k].append(time_calls(fn, index, warmup=0, repeats=1))
    return PeerResult(
        backend=backend,
        solver_tol=solver_tol,
        obstacles=snapshots[0].count,
        answers=answers,
        exact=exact,
        times_us=np.concatenate(timed[0]),
        ours_us=np.concatenate(timed[1]),
        filter_us=np.concatenate(timed[2]),
        ours_numpy_us=np.concatenate(timed[3]),
        compile_s=compile_s,
        max_multiplier=max_lam,
        layer_error=float(np.max(np.abs(layer - exact))),
    )


def bench_rows(
    recording: Any, backend: str = "elastiqp", rounds: int = 3, solver_tol: float = DEFAULT_TOL
) -> dict[str, Any]:
    """The peer row of ``quadcbf bench``: cbfpy on the first tick of every recorded period
    of a :class:`quadcbf.bench.suite.Recording` (the states the bench times ours on), with
    the recording's settings, arena and reference."""
    from quadcbf.scenarios.builder import make_arena
    from quadcbf.scenarios.builder import make_reference

    sc = recording.scenario
    periods = recording.periods
    res = cbfpy_position_filter(
        [p.states[0] for p in periods],
        [p.snapshots[0] for p in periods],
        sc.controller.position,
        sc.vehicle,
        make_arena(sc),
        make_reference(sc),
        backend=backend,
        solver_tol=solver_tol,
        rounds=rounds,
        times=[float(p.times[0]) for p in periods],
    )
    return res.row()


# -- seeded cases and the entry point -------------------------------------------------
def random_cases(
    n_obstacles: int,
    samples: int,
    seed: int,
    settings: PositionSettings,
    vehicle: VehicleParams,
    arena: Arena,
    goal: Array,
    clearance: float = 0.1,
) -> tuple[list[Array], list[ObstacleSnapshot]]:
    """``samples`` seeded states and snapshots of ``n_obstacles`` discs of one set of radii
    (0.1-0.4 m): the vehicle at least ``clearance`` inside the inflated walls and off every
    inflated obstacle, |v| components up to 1.5 m/s, obstacles at constant velocity (|ȯ|
    components up to 1 m/s, ``ö = 0``). Cases whose safety-filter QP is infeasible are
    drawn again."""
    rng = np.random.default_rng(seed)
    radius = rng.uniform(0.1, 0.4, n_obstacles)
    R = radius + inflation(settings, vehicle)
    lo = np.array([arena.y_min, arena.z_min])
    hi = np.array([arena.y_max, arena.z_max])
    margin = inflation(settings, vehicle) + clearance
    box = actuator_box(settings, vehicle)
    reference = SetPoint(goal)
    states: list[Array] = []
    snaps: list[ObstacleSnapshot] = []
    while len(states) < samples:
        p = rng.uniform(lo + margin, hi - margin)
        v = rng.uniform(-1.5, 1.5, 2)
        x = np.array([p[0], v[0], p[1], v[1], rng.uniform(-0.3, 0.3), rng.uniform(-1, 1)])
        o = np.empty((n_obstacles, 2))
        for j in range(n_obstacles):
            while True:
                o[j] = rng.uniform(lo, hi)
                if np.linalg.norm(p - o[j]) > R[j] + clearance:
                    break
        snap = ObstacleSnapshot(
            o, rng.uniform(-1.0, 1.0, (n_obstacles, 2)), np.zeros((n_obstacles, 2)), radius
        )
        u = nominal_input(x, settings, reference)
        try:
            solve_exact(filter_problem(x, snap, settings, vehicle, arena, u, box))
        except ValueError:
            continue
        states.append(x)
        snaps.append(snap)
    return states, snaps


def run_peer_bench(
    counts: Sequence[int] = (1, 15, 100),
    samples: int = 50,
    seed: int = 0,
    backends: Sequence[str] | None = None,
    solver_tol: float = DEFAULT_TOL,
    rounds: int = 3,
) -> list[dict[str, Any]]:
    """One row per obstacle count and cbfpy backend (default: every one installed;
    default settings, a 10 m × 10 m arena, goal (8, 8)): cbfpy's median and p90 µs per
    call, ours, their ratio and cbfpy's largest answer error against the exact solver.
    Raises ``ImportError`` without cbfpy."""
    require_cbfpy()
    if backends is None:
        backends = available_backends()
    settings = PositionSettings()
    vehicle = VehicleParams()
    arena = Arena()
    goal = np.array([8.0, 8.0])
    rows = []
    for n in counts:
        states, snaps = random_cases(n, samples, seed + n, settings, vehicle, arena, goal)
        for backend in backends:
            res = cbfpy_position_filter(
                states,
                snaps,
                settings,
                vehicle,
                arena,
                SetPoint(goal),
                backend=backend,
                solver_tol=solver_tol,
                rounds=rounds,
            )
            rows.append(res.row())
    return rows


def format_rows(rows: Sequence[dict[str, Any]]) -> str:
    """A plain table of peer rows: cbfpy's median and p90 µs, our position layer's median
    and the ratio, our kernel-rows safety filter's median and the ratio, cbfpy's largest
    answer error against the exact solver."""
    head = (
        f"{'backend':<9} {'N':>4} {'cbfpy µs':>9} {'p90 µs':>8} {'layer µs':>9} "
        f"{'ratio':>6} {'filter µs':>10} {'ratio':>6} {'max |Δa|':>9}"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"{r['backend']:<9} {r['obstacles']:>4} {r['median_us']:>9.1f} {r['p90_us']:>8.1f} "
            f"{r['ours_median_us']:>9.1f} {r['ratio']:>6.1f} {r['filter_median_us']:>10.1f} "
            f"{r['ratio_filter']:>6.1f} {r['max_answer_error']:>9.1e}"
        )
    return "\n".join(lines)


def main() -> None:
    """``python -m quadcbf.bench.peers``: the default rows as a table, then as JSON."""
    import json

    rows = run_peer_bench()
    print(format_rows(rows))
    print(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
