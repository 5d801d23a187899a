"""The report of a results table: summary tables, figures, and the paper's claims beside ours.

It only reads a results table (``results.parquet``) and writes ``report.md`` with PNG figures
next to it (relative links). Figures are drawn on their own Agg canvases, without
``pyplot``, so no display is needed and the caller's matplotlib state is left alone.

Definitions (per family × setting, over the trials that ran; error rows are counted apart):

- *success*: the goal was reached (``goal_reached``); *collision*: the vehicle's disc touched
  an obstacle or a wall (``collision``); *safe separation* = no collision. Rates carry a
  95% Wilson score interval.
- *final error %*: the distance to the goal when the flight ended, in % of the start-goal
  distance (``final_error_pct``).
- *min clearance*: the smallest gap between the vehicle's disc and any obstacle's over the
  flight (m; negative is a collision).
- *QP failure trials*: trials in which a position or attitude QP failed at least once;
  *barrier slack trials*: trials in which a barrier row was relaxed at least once, in the
  position layer (``delta_p_cbf_steps > 0``: only with a CBF slack setting or a fallback)
  and in the attitude layer (``delta_o_cbf_steps > 0``: the paper's eq. 12 slack);
  *emergency trials*: trials that used the emergency fallback at least once.
- *control step*: one position update and the attitude steps until the next one (the
  trial's median, ``control_period_time_p50_us``); *tick p99*: the 99th percentile of one
  attitude tick (``step_time_p99_us``). Both are wall-clock: machine-dependent.

Verdicts beside the paper's claims carry their uncertainty: rates their 95% Wilson interval
(and the exact Clopper-Pearson one where a claim is "none observed"), medians a 95%
bootstrap interval; comparisons of two settings pair the trials that flew the same field
(same family and field, or seed) and use McNemar's exact test for rates and the Wilcoxon
signed-rank test for values, at the 5% level. Under ``MIN_TRIALS`` trials (or pairs) there
is no verdict: "too few trials" (:func:`low_n_verdict`, applied to every verdict row).

Every summary table gives its ``n`` (``†`` under ``MIN_TRIALS``), rates with their 95%
Wilson interval and medians with a 95% bootstrap interval; every heat-map cell shows its
``n`` (low-n cells marked and outlined). A clearance ECDF per setting shows the near-zero
tail; *collisions × relaxation* splits the collisions by whether the trial had relaxed or
fallback steps (:data:`RELAXATION_COLUMNS`) or feasible QPs throughout; *worst trials*
lists the lowest-clearance trials with their seeds, the ``quadcbf replay`` command that
re-flies each from the results folder (and checks it against the table) and a
``quadcbf run`` command on each trial's resolved scenario (written to ``trial_ID.yaml``
next to the report).
"""


from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from dataclasses import field
from pathlib import Path
from typing import Any

import numpy as np

from quadcbf.experiments.stats import MIN_TRIALS
from quadcbf.experiments.stats import PairedTest
from quadcbf.experiments.stats import Rate
from quadcbf.experiments.stats import bootstrap_median
from quadcbf.experiments.stats import clopper_pearson
from quadcbf.experiments.stats import mcnemar
from quadcbf.experiments.stats import too_few
from quadcbf.experiments.stats import wilcoxon_signed_rank
from quadcbf.experiments.stats import wilson
from quadcbf.experiments.store import read_results

MAX_OVERLAYS = 8

#: the level of the paired tests' verdicts
ALPHA = 0.05

#: The paper's numbers (§III and §IV) that the built-in ``paper`` campaign measures.
PAPER = {
    "safe_separation_pct": 98.5,
    "static_error_pct": 5.0,
    "dynamic_error_pct": 10.0,
    "degradation_beyond": 12,
    "step_ms_10_dynamic": 20.0,
}


@dataclass
class Report:
    """A written report: the markdown file, its figures, and the text of its tables."""

    path: Path
    figures: list[Path] = field(default_factory=list)
    text: str = ""
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)


# ---------------------------------------------------------------------------- helpers


def _bool_count(s: Any) -> int:
    return int(s.fillna(False).astype(bool).sum())


def _finite(s: Any) -> Any:
    x = np.asarray(s.dropna().to_numpy(dtype=float), dtype=float)
    return x[np.isfinite(x)]


def _num(x: float, fmt: str = ".2f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def _num_pair(x: float, y: float, fmt: str) -> str:
    """``"x / y"``, each as :func:`_num` writes it."""
    return f"{_num(x, fmt)} / {_num(y, fmt)}"


def _pctl(x: Any, q: float) -> float:
    return float(np.percentile(x, q)) if len(x) else math.nan


def _median(x: Any) -> float:
    return float(np.median(x)) if len(x) else math.nan


def _mean(x: Any) -> float:
    return float(np.mean(x)) if len(x) else math.nan


def _col(df: Any, name: str) -> Any:
    import pandas as pd

    if name in df.columns:
        return df[name]
    return pd.Series([None] * len(df), index=df.index, dtype=object)


def markdown_table(rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    """A GitHub markdown table of ``rows`` (dicts), columns in order."""
    if not rows:
        return "_(no rows)_"
    cols = list(columns or rows[0].keys())
    out = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for r in rows:
        out.append("| " + " | ".join(str(r.get(c, "")) for c in cols) + " |")
    return "\n".join(out)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_") or "x"


def _ok(df: Any) -> Any:
    return df[df["status"] == "ok"] if "status" in df.columns else df


def _groups(df: Any) -> list[tuple[str, str, Any]]:
    """(family, setting, rows) in first-appearance order of the families and settings."""
    out = []
    fams = list(dict.fromkeys(df["family"]))
    sets = list(dict.fromkeys(df["setting"]))
    for f in fams:
        for s in sets:
            g = df[(df["family"] == f) & (df["setting"] == s)]
            if len(g):
                out.append((f, s, g))
    return out


def _order_by_plan(df: Any, meta: dict[str, Any]) -> Any:
    """Rows in plan order (families, then settings as the spec lists them, then index)."""
    fam_order = {f: i for i, f in enumerate(meta.get("families") or [])}
    spec = meta.get("spec") or {}
    set_order = {s["name"]: i for i, s in enumerate(spec.get("settings") or [])}
    key_f = df["family"].map(lambda f: fam_order.get(f, len(fam_order)))
    key_s = _col(df, "base_setting").map(lambda s: set_order.get(s, len(set_order)))
    point = _col(df, "point").fillna(-1)
    out = df.assign(_kf=key_f, _ks=key_s, _kp=point)
    sort = ["_kf", "_ks", "_kp", "setting", "index"] if "index" in df.columns else \
        ["_kf", "_ks", "_kp", "setting"]
    return out.sort_values(sort, kind="stable").drop(columns=["_kf", "_ks", "_kp"])


# ---------------------------------------------------------------------------- summaries


def group_stats(g: Any) -> dict[str, Any]:
    """The numbers of one group of trials (see the module docstring for definitions)."""
    ok = _ok(g)
    n = len(ok)
    errors = len(g) - n
    succ = wilson(_bool_count(_col(ok, "goal_reached")), n)
    coll = wilson(_bool_count(_col(ok, "collision")), n)
    err = _finite(_col(ok, "final_error_pct"))
    clr = _finite(_col(ok, "min_clearance_m"))
    clr_all = _finite(_col(ok, "min_clearance_all_m"))
    fails = (_col(ok, "position_qp_failures").fillna(0).astype(float)
             + _col(ok, "attitude_qp_failures").fillna(0).astype(float))
    solves = (_col(ok, "position_solves").fillna(0).astype(float)
              + _col(ok, "attitude_solves").fillna(0).astype(float))
    emerg = (_col(ok, "position_emergency").fillna(0).astype(float)
             + _col(ok, "attitude_emergency").fillna(0).astype(float))
    slack = _col(ok, "position_barrier_relaxed_steps").fillna(0).astype(float)
    slack_p = _col(ok, "delta_p_cbf_steps").fillna(0).astype(float)
    slack_o = _col(ok, "delta_o_cbf_steps").fillna(0).astype(float)
    period = _finite(_col(ok, "control_period_time_p50_us")) / 1000.0
    tick50 = _finite(_col(ok, "step_time_p50_us"))
    tick99 = _finite(_col(ok, "step_time_p99_us"))
    solve99 = _finite(_col(ok, "position_solve_time_p99_us"))
    total_solves = float(solves.sum())
    # the avoidability oracle's verdicts (issue 8): collided rows only; older tables have none
    hit = _col(ok, "collision").fillna(False).astype(bool)
    verdict = _col(ok, "collision_avoidable")
    known = verdict.notna() & hit
    avoidable = int(verdict[known].astype(bool).sum())
    return {
        "collision_avoidable": avoidable,
        "collision_not_found": int(known.sum()) - avoidable,
        "collision_unclassified": int(hit.sum()) - int(known.sum()),
        "n": n,
        "errors": errors,
        "success": succ,
        "collision": coll,
        "safe": wilson(n - coll.k, n),
        "error_mean": _mean(err),
        "error_median": _median(err),
        "error_median_ci": bootstrap_median(err),
        "error_p95": _pctl(err, 95),
        "clearance_min": float(np.min(clr)) if len(clr) else math.nan,
        "clearance_p5": _pctl(clr, 5),
        "clearance_median": _median(clr),
        "clearance_median_ci": bootstrap_median(clr),
        "clearance_all_min": float(np.min(clr_all)) if len(clr_all) else math.nan,
        "qp_fail": wilson(int((fails > 0).sum()), n),
        "qp_fail_per_1k": 1000.0 * float(fails.sum()) / total_solves if total_solves else math.nan,
        "slack": wilson(int((slack > 0).sum()), n),
        "slack_position": wilson(int((slack_p > 0).sum()), n),
        "slack_attitude": wilson(int((slack_o > 0).sum()), n),
        "emergency": wilson(int((emerg > 0).sum()), n),
        "period_ms_median": _median(period),
        "period_ms_median_ci": bootstrap_median(period),
        "period_ms_p99": _pctl(period, 99),
        "tick_us_p50": _median(tick50),
        "tick_us_p99": _pctl(tick99, 99),
        "solve_us_p99": _pctl(solve99, 99),
        "roll_rate_rms": _mean(_finite(_col(ok, "roll_rate_rms"))),
        "u2_tv": _mean(_finite(_col(ok, "u2_total_variation"))),
    }


#: marks a group of fewer than ``MIN_TRIALS`` trials in every table and heat-map cell
LOW_N_MARK = "†"


def n_cell(n: int) -> str:
    """A table's ``n``: ``"12 †"`` under ``MIN_TRIALS`` trials (low n), else ``"40"``."""
    return f"{n} {LOW_N_MARK}" if n < MIN_TRIALS else str(n)


def _ci_text(ci: tuple[float, float, float], fmt: str) -> str:
    med, low, high = ci
    return "-" if math.isnan(med) else f"{med:{fmt}} [{low:{fmt}}, {high:{fmt}}]"


def summary_rows(df: Any) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Two tables per family × setting: outcomes, and solver health and timing. Each row
    has its ``n`` (marked under ``MIN_TRIALS``), rates with their 95% Wilson interval and
    medians with their 95% bootstrap interval."""
    outcomes, solver = [], []
    for fam, setting, g in _groups(df):
        s = group_stats(g)
        outcomes.append({
            "family": fam, "setting": setting, "n": n_cell(s["n"]), "errors": s["errors"],
            "success": s["success"].pct(), "collision": s["collision"].pct(),
            "final error % mean": _num(s["error_mean"]),
            "final error % median [95% CI]": _ci_text(s["error_median_ci"], ".2f"),
            "min clearance m: min / p5": _num_pair(s["clearance_min"], s["clearance_p5"], ".3f"),
            "min clearance m median [95% CI]": _ci_text(s["clearance_median_ci"], ".3f"),
            "min clearance m, walls too": _num(s["clearance_all_min"], ".3f"),
            "collisions avoidable / no escape found": (
                f"{s['collision_avoidable']} / {s['collision_not_found']}"
                + (f" ({s['collision_unclassified']} unclassified)"
                   if s["collision_unclassified"] else "")
            ),
        })
        solver.append({
            "family": fam, "setting": setting, "n": n_cell(s["n"]),
            "QP failure trials": s["qp_fail"].pct(),
            "QP failures / 1k solves": _num(s["qp_fail_per_1k"], ".2f"),
            "barrier slack trials: position": s["slack_position"].pct(),
            "barrier slack trials: attitude": s["slack_attitude"].pct(),
            "emergency trials": s["emergency"].pct(),
            "roll-rate RMS rad/s": _num(s["roll_rate_rms"], ".3f"),
            "control step ms median [95% CI]": _ci_text(s["period_ms_median_ci"], ".2f"),
            "control step ms p99": _num(s["period_ms_p99"], ".2f"),
            "tick us p50 / p99": _num_pair(s["tick_us_p50"], s["tick_us_p99"], ".0f"),
            "position solve us p99": _num(s["solve_us_p99"], ".0f"),
        })
    return outcomes, solver


# ---------------------------------------------------------------------------- collisions


#: the trial metrics that say a layer left its plain, feasible QP at least once: the
#: position layer's RELAXED fallback, barrier rows that gave (walls among them), re-solve
#: caps that sent a layer to its full QP, the emergency fallback, the backup manoeuvre and
#: failed QPs
RELAXATION_COLUMNS: dict[str, tuple[str, ...]] = {
    "relaxed fallback": ("position_relaxed", "attitude_relaxed"),
    "rows gave": ("position_rows_gave_steps", "attitude_rows_gave_steps"),
    "walls gave": ("position_wall_gave_steps", "attitude_wall_gave_steps"),
    "full QP": ("position_full_qp_steps", "attitude_full_qp_steps"),
    "emergency": ("position_emergency", "attitude_emergency"),
    "backup": ("position_backup",),  # issue 8: the position layer's backup manoeuvre
    "QP failed": ("position_qp_failures", "attitude_qp_failures"),
}


def _any_positive(df: Any, columns: Sequence[str]) -> Any:
    out = np.zeros(len(df), dtype=bool)
    for c in columns:
        out |= _col(df, c).fillna(0).astype(float).to_numpy() > 0
    return out


def relaxed_trials(df: Any) -> Any:
    """Per row: whether the trial had any relaxed or fallback step
    (:data:`RELAXATION_COLUMNS`); the others had feasible QPs throughout."""
    return _any_positive(df, [c for cols in RELAXATION_COLUMNS.values() for c in cols])


def relaxation_rows(df: Any) -> list[dict[str, Any]]:
    """Collisions × relaxation per family × setting (and all trials): the collisions of
    trials that had relaxed or fallback steps (a flight ends at contact, so those steps
    came before it) against those whose QPs were feasible throughout, the collision rate
    in each kind of trial (95% Wilson) and the collisions by kind of step."""
    rows = []
    ok = _ok(df)
    groups = [*_groups(ok)]
    if len(groups) > 1:
        groups.append(("all", "all", ok))
    for fam, setting, g in groups:
        relaxed = relaxed_trials(g)
        hit = _col(g, "collision").fillna(False).astype(bool).to_numpy()
        n_rel, n_feas = int(relaxed.sum()), int((~relaxed).sum())
        row: dict[str, Any] = {
            "family": fam, "setting": setting, "n": n_cell(len(g)),
            "collisions": int(hit.sum()),
            "after relaxed/fallback steps": int((hit & relaxed).sum()),
            "with feasible QPs": int((hit & ~relaxed).sum()),
            "collision rate, relaxed trials": (
                f"{wilson(int((hit & relaxed).sum()), n_rel).pct()} of {n_rel}"),
            "collision rate, feasible trials": (
                f"{wilson(int((hit & ~relaxed).sum()), n_feas).pct()} of {n_feas}"),
        }
        kinds = [f"{name} {int((hit & _any_positive(g, cols)).sum())}"
                 for name, cols in RELAXATION_COLUMNS.items()]
        row["collisions by step kind"] = ", ".join(kinds)
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------- worst trials


WORST_TRIALS = 10


def _clearance_key(df: Any) -> str:
    return "min_clearance_all_m" if "min_clearance_all_m" in df.columns else "min_clearance_m"


def worst_rows(df: Any, k: int = WORST_TRIALS) -> Any:
    """The ``k`` trials of lowest clearance (obstacles and walls; ties by trial id)."""
    ok = _ok(df)
    key = _clearance_key(ok)
    if key not in ok.columns or not len(ok):
        return ok.iloc[:0]
    ok = ok[np.isfinite(_col(ok, key).astype(float))]
    return ok.sort_values([key, "trial_id"], kind="stable").head(k)


def resolved_scenarios(meta: dict[str, Any], ids: Sequence[str],
                       folder: Path | None = None) -> tuple[dict[str, dict[str, Any]], str]:
    """The resolved scenarios (as a trial flies them) of trials ``ids``, re-planned from
    the spec in the results' metadata; and why not, when the spec cannot be re-planned."""
    from quadcbf.errors import QuadcbfError
    from quadcbf.experiments.plan import plan
    from quadcbf.experiments.spec import CampaignSpec
    from quadcbf.experiments.spec import SweepSpec

    spec = meta.get("spec")
    if not spec:
        return {}, "the results carry no spec"
    model = SweepSpec if meta.get("kind") == "sweep" else CampaignSpec
    if folder is None and meta.get("spec_folder"):
        folder = Path(meta["spec_folder"])  # where the campaign read the spec's scenarios
    try:
        trials = plan(model.model_validate(spec), folder).trials
    except (QuadcbfError, ValueError, OSError) as exc:
        return {}, f"the spec could not be re-planned ({' '.join(str(exc).split())[:200]})"
    want = set(ids)
    found = {t.trial_id: t.scenario for t in trials if t.trial_id in want}
    missing = len(want - set(found))
    return found, (f"{missing} trials are not in today's plan of the spec" if missing else "")


def worst_trials_rows(df: Any, meta: dict[str, Any], dest: Path | None,
                      folder: Path | None = None,
                      k: int = WORST_TRIALS,
                      results: Path | None = None) -> tuple[list[dict[str, Any]], str]:
    """The worst trials (lowest clearance) with their seeds and the commands that re-fly
    each: ``quadcbf replay RESULTS ID`` (with ``results``, the results folder) and
    ``quadcbf run`` on the trial's resolved scenario, written to ``dest/trial_ID.yaml``
    (``dest`` None: nothing written, no command)."""
    import yaml

    from quadcbf.results.atomic import atomic_write_text

    worst = worst_rows(df, k)
    if not len(worst):
        return [], ""
    ids = [str(t) for t in worst["trial_id"]]
    scenarios, why = resolved_scenarios(meta, ids, folder) if dest is not None else ({}, "")
    relaxed = relaxed_trials(worst)
    key = _clearance_key(worst)
    rows = []
    for rank, (i, (_, r)) in enumerate(zip(range(len(worst)), worst.iterrows(),
                                           strict=True), start=1):
        tid = str(r["trial_id"])
        command = replay = "-"
        if dest is not None and tid in scenarios:
            if results is not None:
                replay = f"`quadcbf replay {results} {tid[:16]}`"
            path = dest / f"trial_{tid[:16]}.yaml"
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path, yaml.safe_dump(scenarios[tid], sort_keys=False))
            command = f"`quadcbf run {path} --out runs/trial_{tid[:16]}`"
        clear_obs = r.get("min_clearance_m")
        rows.append({
            "rank": rank, "trial": tid[:16], "family": r["family"], "setting": r["setting"],
            "seed": int(r["seed"]) if r.get("seed") is not None else "-",
            "min clearance m": _num(float(r[key]), ".4f"),
            "obstacles only": _num(float(clear_obs) if clear_obs is not None else math.nan,
                                   ".4f"),
            "collision": "yes" if bool(r.get("collision")) else "no",
            "relaxed/fallback steps": "yes" if relaxed[i] else "no",
            "replay": replay,
            "re-fly": command,
        })
    return rows, why


def error_rows(df: Any) -> list[dict[str, Any]]:
    """The error messages, grouped: message, count, families, an example trial id."""
    if "status" not in df.columns:
        return []
    bad = df[df["status"] == "error"]
    out = []
    for msg, g in bad.groupby(_col(bad, "message").fillna("(no message)"), sort=True):
        out.append({
            "count": len(g), "families": ", ".join(sorted(set(g["family"]))),
            "example trial": str(g["trial_id"].iloc[0])[:16], "message": str(msg),
        })
    return sorted(out, key=lambda r: -int(r["count"]))


def equal_work(df: Any) -> dict[str, Any] | None:
    """Whether every setting of a family flew the same obstacle field for a given seed
    (one ``field_id`` per family and seed). ``None`` when the table has no field ids."""
    ok = _ok(df)
    if "field_id" not in ok.columns or not len(ok):
        return None
    n_fields = ok.groupby(["family", "seed"])["field_id"].nunique()
    return {"pairs": len(n_fields), "identical": int((n_fields == 1).sum()),
            "families_differing": sorted({f for (f, _s), k in n_fields.items() if k > 1})}


# ---------------------------------------------------------------------------- figures


def _save(fig: Any, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from quadcbf.results.atomic import atomic_target

    FigureCanvasAgg(fig)
    with atomic_target(path, keep_suffix=True) as tmp:  # never a half-written figure
        fig.savefig(tmp, dpi=110)
    return path


def _panels(n: int, width: float = 4.2, height: float = 3.2) -> tuple[Any, list[Any]]:
    from matplotlib.figure import Figure

    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(width * cols, height * rows), layout="constrained")
    axes = [fig.add_subplot(rows, cols, i + 1) for i in range(n)]
    return fig, axes


def histogram_figure(df: Any, column: str, xlabel: str, path: Path,
                     marker: float | None = None) -> Path | None:
    """One panel per family; the distribution of ``column`` for each setting."""
    ok = _ok(df)
    if column not in ok.columns:
        return None
    fams = [f for f in dict.fromkeys(ok["family"]) if len(_finite(ok[ok["family"] == f][column]))]
    if not fams:
        return None
    fig, axes = _panels(len(fams))
    for ax, fam in zip(axes, fams, strict=True):
        g = ok[ok["family"] == fam]
        values = _finite(g[column])
        lo, hi = float(np.min(values)), float(np.max(values))
        if hi <= lo:
            hi = lo + 1e-3
        bins = np.linspace(lo, hi, 31)
        settings = list(dict.fromkeys(g["setting"]))
        if len(settings) > MAX_OVERLAYS:
            ax.hist(values, bins=bins, color="tab:blue", alpha=0.8,
                    label=f"all {len(settings)} settings")
        else:
            for s in settings:
                ax.hist(_finite(g[g["setting"] == s][column]), bins=bins, histtype="step",
                        linewidth=1.5, label=s)
        if marker is not None and lo <= marker <= hi:
            ax.axvline(marker, color="tab:red", linestyle="--", linewidth=1)
        ax.set_title(fam)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("trials")
        ax.legend(fontsize="small")
    return _save(fig, path)


def ecdf(x: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The empirical CDF of the finite values of ``x``: sorted values and ``P(X <= x_i)``
    (ties share the highest fraction)."""
    data = np.sort(np.asarray(x, dtype=float)[np.isfinite(np.asarray(x, dtype=float))])
    n = data.size
    if not n:
        return data, np.zeros(0)
    # for ties, the fraction of values <= the value itself
    frac = np.searchsorted(data, data, side="right") / n
    return data, frac


MAX_ECDF_FIGURES = 12


def ecdf_figure(df: Any, setting: str, path: Path,
                column: str = "min_clearance_m") -> Path | None:
    """The ECDF of the trials' min clearance under one ``setting``, one line per family
    (n in the legend): the whole distribution, and its near-zero tail on a log scale
    (down to ``1/n``, one trial)."""
    fig = _ecdf_fig(df, setting, column)
    return None if fig is None else _save(fig, path)


def _ecdf_fig(df: Any, setting: str, column: str = "min_clearance_m") -> Any:
    ok = _ok(df)
    if column not in ok.columns:
        return None
    ok = ok[ok["setting"] == setting]
    lines = []
    for fam in dict.fromkeys(ok["family"]):
        x, p = ecdf(_finite(ok[ok["family"] == fam][column]))
        if len(x):
            lines.append((fam, x, p))
    if not lines:
        return None
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.8), layout="constrained")
    full, tail = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    allx = np.concatenate([x for _, x, _ in lines])
    lo = float(np.min(allx))
    hi_tail = max(float(np.quantile(allx, 0.25)), lo + 0.02)
    for fam, x, p in lines[:MAX_OVERLAYS]:
        mark = f" {LOW_N_MARK}" if len(x) < MIN_TRIALS else ""
        label = f"{fam} (n = {len(x)}{mark})"
        for ax in (full, tail):
            ax.step(np.r_[x[0], x], np.r_[0.0, p], where="post", label=label)
    for ax in (full, tail):
        ax.axvline(0.0, color="tab:red", linestyle="--", linewidth=1)
        ax.set_xlabel("min clearance [m] (negative: contact)")
        ax.grid(alpha=0.3)
    full.set_ylabel("fraction of trials ≤ x")
    full.set_title(f"{setting}: min clearance ECDF")
    tail.set_yscale("log")
    n_min = min(len(x) for _, x, _ in lines)
    tail.set_ylim(0.5 / max(n_min, 1), 1.05)
    tail.set_xlim(min(lo, 0.0) - 0.01, hi_tail)
    tail.set_title("near-zero tail (log scale)")
    full.legend(fontsize="small")
    if any(len(x) < MIN_TRIALS for _, x, _ in lines):
        fig.suptitle(f"{LOW_N_MARK} fewer than {MIN_TRIALS} trials", fontsize=9)
    return fig


def _rate_by(ok: Any, by: str, col: str) -> tuple[list[float], list[Rate]]:
    xs, rates = [], []
    for x, g in ok.groupby(by, sort=True):
        xs.append(float(x))
        rates.append(wilson(_bool_count(g[col]), len(g)))
    return xs, rates


def rate_curve_figure(df: Any, by: str, xlabel: str, path: Path,
                      kinds: Sequence[str] | None = None) -> Path | None:
    """Success and collision rates (95% Wilson bars) against ``by``, one line for each
    field kind and setting that has at least two values of ``by``."""
    ok = _ok(df)
    if by not in ok.columns or "cfg.field_kind" not in ok.columns:
        return None
    ok = ok[ok[by].notna()]
    if kinds is not None:
        ok = ok[ok["cfg.field_kind"].isin(kinds)]
    lines = []
    for (kind, setting), g in ok.groupby(["cfg.field_kind", "base_setting"], sort=False):
        if g[by].nunique() >= 2:
            lines.append((f"{setting} ({kind})", g))
    if not lines:
        return None
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.6), layout="constrained")
    axes = [fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)]
    for ax, col, title in ((axes[0], "goal_reached", "success rate"),
                           (axes[1], "collision", "collision rate")):
        for label, g in lines[:MAX_OVERLAYS]:
            xs, rates = _rate_by(g, by, col)
            y = np.array([r.value for r in rates])
            err = np.array([[r.value - r.low for r in rates], [r.high - r.value for r in rates]])
            ax.errorbar(xs, 100 * y, yerr=100 * err, marker="o", capsize=3, label=label)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"{title} [%]")
        ax.set_ylim(-3, 103)
        ax.set_title(f"{title} (95% Wilson interval)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    return _save(fig, path)


HEAT_PANELS: tuple[tuple[str, str, str], ...] = (
    ("safe", "safety: safe-separation rate [%]", "RdYlGn"),
    ("roll_rate_rms", "smoothness: roll-rate RMS [rad/s] (lower is smoother)", "viridis_r"),
    ("success", "success rate [%]", "RdYlGn"),
)


def heatmap_cells(g: Any, key: str) -> tuple[list[float], list[float], Any, Any]:
    """``(alphas, betas, values, counts)`` of one heat-map panel: per (β, α) cell the
    number (``key`` of :data:`HEAT_PANELS`: a rate in %, or the mean roll-rate RMS) and
    ``n``, the trials it stands on (NaN and 0 for an empty cell)."""
    ok = _ok(g)
    alphas = sorted(set(_finite(_col(g, "cfg.alpha"))) | set(_finite(_col(ok, "cfg.alpha"))))
    betas = sorted(set(_finite(_col(g, "cfg.beta"))))
    grid = np.full((len(betas), len(alphas)), np.nan)
    counts = np.zeros((len(betas), len(alphas)), dtype=int)
    for i, b in enumerate(betas):
        for j, a in enumerate(alphas):
            cell = ok[(ok["cfg.alpha"] == a) & (ok["cfg.beta"] == b)]
            if not len(cell):
                continue
            counts[i, j] = len(cell)
            if key == "roll_rate_rms":
                grid[i, j] = _mean(_finite(cell["roll_rate_rms"]))
            else:
                grid[i, j] = 100 * group_stats(cell)[key].value
    return alphas, betas, grid, counts


def heat_label(value: float, n: int, key: str) -> str:
    """A heat-map cell's text: the number, then ``n = 12``, with the low-n mark under
    ``MIN_TRIALS`` trials."""
    head = f"{value:.2f}" if key == "roll_rate_rms" else f"{value:.0f}"
    return f"{head}\nn = {n}" + (f" {LOW_N_MARK}" if n < MIN_TRIALS else "")


def heatmap_figure(g: Any, title: str, path: Path) -> Path | None:
    """Safety, smoothness and success over the (α, β) grid of one family and setting;
    each cell shows its n, low-n cells are marked (and outlined, dashed); grid cells
    refused by validation (β² < 4α) are hatched."""
    fig = _heatmap_fig(g, title)
    return None if fig is None else _save(fig, path)


def _heatmap_fig(g: Any, title: str) -> Any:
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    alphas, betas, _, _ = heatmap_cells(g, HEAT_PANELS[0][0])
    if len(alphas) < 2 or len(betas) < 2:
        return None
    fig = Figure(figsize=(5.0 * len(HEAT_PANELS), 0.55 * len(betas) + 3.4), layout="constrained")
    low_any = False
    for k, (key, label, cmap) in enumerate(HEAT_PANELS):
        ax = fig.add_subplot(1, len(HEAT_PANELS), k + 1)
        _, _, grid, counts = heatmap_cells(g, key)
        masked = np.ma.masked_invalid(grid)
        vmin, vmax = (0.0, 100.0) if key != "roll_rate_rms" else (None, None)
        im = ax.imshow(masked, origin="lower", cmap=cmap, aspect="auto", vmin=vmin, vmax=vmax)
        fig.colorbar(im, ax=ax, shrink=0.85)
        for i, b in enumerate(betas):
            for j, a in enumerate(alphas):
                if not math.isnan(grid[i, j]):
                    n = int(counts[i, j])
                    r, g_, b_, _ = im.cmap(im.norm(grid[i, j]))
                    dark = 0.299 * r + 0.587 * g_ + 0.114 * b_ < 0.45
                    ax.text(j, i, heat_label(grid[i, j], n, key), ha="center", va="center",
                            fontsize=7, color="white" if dark else "black")
                    if n < MIN_TRIALS:
                        low_any = True
                        ax.add_patch(Rectangle((j - 0.48, i - 0.48), 0.96, 0.96, fill=False,
                                               linestyle="--", edgecolor="0.15", linewidth=1))
                elif b * b < 4 * a:
                    ax.add_patch(_hatch(j, i))
                    ax.text(j, i, "β²<4α", ha="center", va="center", fontsize=7, color="0.3")
        ax.set_xticks(range(len(alphas)), [f"{a:g}" for a in alphas])
        ax.set_yticks(range(len(betas)), [f"{b:g}" for b in betas])
        ax.set_xlabel("α")
        ax.set_ylabel("β")
        ax.set_title(label, fontsize=9)
    note = f" ({LOW_N_MARK}, dashed: fewer than {MIN_TRIALS} trials)" if low_any else ""
    fig.suptitle(title + note)
    return fig


def _hatch(j: int, i: int) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="///", edgecolor="0.6")


# ---------------------------------------------------------------------------- the paper


def _subset(df: Any, families: Sequence[str] | None = None, settings: Sequence[str] | None = None,
            kinds: Sequence[str] | None = None) -> Any:
    ok = _ok(df)
    if families is not None:
        ok = ok[ok["family"].isin(families)]
    if settings is not None:
        ok = ok[ok["base_setting"].isin(settings)]
    if kinds is not None:
        ok = ok[_col(ok, "cfg.field_kind").isin(kinds)]
    return ok


MAIN_FAMILIES = ("sparse", "dense", "dynamic")


def paired(a: Any, b: Any, column: str) -> tuple[Any, Any]:
    """The values of ``column`` of the trials of ``a`` and ``b`` that flew the same field
    (same family and ``field_id``, or seed where there is no field id), in matching order."""
    key = ["family", "field_id"] if "field_id" in a and "field_id" in b else ["family", "seed"]
    if any(k not in a or k not in b for k in key):
        return np.zeros(0), np.zeros(0)
    left = a[[*key, column]].dropna(subset=key).drop_duplicates(subset=key)
    right = b[[*key, column]].dropna(subset=key).drop_duplicates(subset=key)
    both = left.merge(right, on=key, suffixes=("_a", "_b"))
    return both[f"{column}_a"].to_numpy(), both[f"{column}_b"].to_numpy()


def _median_ci(x: Any, fmt: str = ".3f") -> str:
    med, low, high = bootstrap_median(x)
    return f"{_num(med, fmt)} [{_num(low, fmt)}, {_num(high, fmt)}]"


def paired_verdict(test: PairedTest, a_more: bool, expected_a_more: bool) -> str:
    """``consistent (McNemar exact, 200 pairs, p = 0.001)``, ``not significant (...)``,
    ``opposite (...)`` or ``too few trials``; ``a_more``: the measured direction."""
    low = too_few(test.n)
    if low:
        return low
    if test.p_value >= ALPHA:
        return f"no significant difference ({test.text()})"
    return f"{'consistent' if a_more == expected_a_more else 'opposite'} ({test.text()})"


def low_n_verdict(n: int, verdict: str) -> str:
    """The low-n rule, for every verdict of a report: under ``MIN_TRIALS`` trials the
    verdict is "too few trials" whatever was computed (a row that gives no verdict, "—",
    stays so)."""
    if verdict in ("—", ""):
        return verdict
    return too_few(n) or verdict


def paper_rows(df: Any) -> list[dict[str, Any]]:
    """The paper's §III/§IV claims beside our numbers (the ``paper`` campaign's names:
    families ``sparse``, ``dense``, ``dynamic`` and ``dynamic_N``; settings ``tuned``,
    ``strict``, ``lenient``, ``time_invariant``). A row whose trials are missing says so."""
    rows: list[dict[str, Any]] = []

    def add(claim: str, paper: str, ours: str, n: int, verdict: str) -> None:
        rows.append({"claim": claim, "paper": paper, "ours": ours, "trials": n,
                     "verdict": low_n_verdict(n, verdict) if n else "not measured"})

    main = _subset(df, MAIN_FAMILIES, ["tuned"])
    s = group_stats(main) if len(main) else None
    if s is not None:
        safe: Rate = s["safe"]
        p = PAPER["safe_separation_pct"] / 100
        verdict = too_few(s["n"]) or (
            "consistent (the paper's rate is inside our 95% interval)"
            if safe.low <= p <= safe.high
            else ("better than the paper" if safe.value > p else "below the paper"))
        add("safe separation (no contact), tuned, sparse + dense + dynamic", "98.5% of trials",
            safe.pct(), s["n"], verdict)
    else:
        add("safe separation (no contact)", "98.5% of trials", "-", 0, "")
    for label, kinds, bound in (("static", ("sparse", "dense"), PAPER["static_error_pct"]),
                                ("dynamic", ("dynamic",), PAPER["dynamic_error_pct"])):
        g = _subset(df, MAIN_FAMILIES, ["tuned"], kinds)
        err = _finite(_col(g, "final_error_pct"))
        ours = (f"mean {_num(_mean(err))}%, median {_median_ci(err, '.2f')}%, "
                f"p95 {_num(_pctl(err, 95))}%") if len(err) else "-"
        add(f"tracking error, {label} fields (final distance to goal, % of start-goal)",
            f"< {bound:g}% (average)", ours, len(err),
            too_few(len(err))
            or ("consistent" if _mean(err) < bound else "above the paper's bound"))
    g = _subset(df, ["dynamic"], ["tuned"])
    if len(g):
        c = group_stats(g)["collision"]
        exact = clopper_pearson(c.k, c.n)
        add("TV-CBF among 10 moving obstacles: collisions", "none observed",
            f"{c.pct()}; exact {100 * exact.low:.1f}-{100 * exact.high:.1f}%", c.n,
            too_few(c.n) or (
                f"consistent (none in {c.n}; the rate is below {100 * exact.high:.1f}% at 95%)"
                if c.k == 0 else f"{c.k} collisions"))
    else:
        add("TV-CBF among 10 moving obstacles: collisions", "none observed", "-", 0, "")
    tv, ti = _subset(df, ["dynamic"], ["tuned"]), _subset(df, ["dynamic"], ["time_invariant"])
    if len(tv) and len(ti):
        a, b = group_stats(tv), group_stats(ti)
        ca, cb = a["collision"], b["collision"]
        hit_tv, hit_ti = paired(tv, ti, "collision")
        test = mcnemar(hit_tv.astype(bool), hit_ti.astype(bool))
        verdict = paired_verdict(test, ca.value > cb.value, expected_a_more=False)
        add("time-varying vs time-invariant CBF, 10 moving obstacles: collision rate",
            "TV-CBF anticipates, TI is reactive and may fail", f"TV {ca.pct()} vs TI {cb.pct()}",
            ca.n + cb.n, verdict)
        add("time-varying vs time-invariant CBF: success rate", "(not given)",
            f"TV {a['success'].pct()} vs TI {b['success'].pct()}", ca.n + cb.n, "—")
    else:
        add("time-varying vs time-invariant CBF", "TV safer", "-", 0, "")
    st, le = _subset(df, MAIN_FAMILIES, ["strict"]), _subset(df, MAIN_FAMILIES, ["lenient"])
    if len(st) and len(le):
        a, b = group_stats(st), group_stats(le)

        def median_row(claim: str, paper: str, column: str) -> None:
            """``column``'s medians under strict and lenient, and the Wilcoxon signed-rank
            test of the paired trials (expected: strict's values larger)."""
            on_st, on_le = paired(st, le, column)
            test = wilcoxon_signed_rank(on_st, on_le)
            add(claim, paper,
                f"strict {_median_ci(_finite(_col(st, column)))} vs lenient "
                f"{_median_ci(_finite(_col(le, column)))}", a["n"] + b["n"],
                paired_verdict(test, float(np.median(on_st - on_le)) > 0 if len(on_st) else False,
                               expected_a_more=True))

        median_row("strict (8, 7) vs lenient (1, 2.5): min clearance, median [m]",
                   "strict keeps a conservative distance; lenient passes very close",
                   "min_clearance_m")
        median_row("strict vs lenient: roll-rate RMS [rad/s] (oscillation)",
                   "strict oscillates (roll, moment); lenient is smoother", "roll_rate_rms")
        hit_st, hit_le = paired(st, le, "collision")
        hits = mcnemar(hit_st.astype(bool), hit_le.astype(bool))
        add("strict vs lenient: collision rate", "lenient risked collisions",
            f"strict {a['collision'].pct()} vs lenient {b['collision'].pct()}", a["n"] + b["n"],
            paired_verdict(hits, a["collision"].value > b["collision"].value,
                           expected_a_more=False))
    else:
        add("strict vs lenient", "strict safer, lenient smoother", "-", 0, "")
    dyn = _subset(df, None, ["tuned"], ["dynamic"])
    if len(dyn) and dyn["cfg.n_obstacles"].nunique() >= 2:
        by_n = {int(n): group_stats(g) for n, g in dyn.groupby("cfg.n_obstacles", sort=True)}
        text = ", ".join(f"{n}: {s['success'].pct(ci=False)}" for n, s in by_n.items())
        limit = PAPER["degradation_beyond"]
        low = [s["success"] for n, s in by_n.items() if n <= limit]
        high = [s["success"] for n, s in by_n.items() if n > limit]
        if low and high and min(sum(r.n for r in low), sum(r.n for r in high)) < MIN_TRIALS:
            verdict = too_few(min(sum(r.n for r in low), sum(r.n for r in high))) or ""
        elif low and high:
            lo_rate = wilson(sum(r.k for r in low), sum(r.n for r in low))
            hi_rate = wilson(sum(r.k for r in high), sum(r.n for r in high))
            if hi_rate.high < lo_rate.low:
                verdict = f"consistent: {hi_rate.pct(False)} beyond {limit} vs {lo_rate.pct(False)}"
            elif hi_rate.value < lo_rate.value:
                verdict = (f"lower beyond {limit} ({hi_rate.pct(False)} vs {lo_rate.pct(False)}), "
                           "intervals overlap")
            else:
                verdict = f"no degradation beyond {limit} measured"
        else:
            verdict = f"needs counts on both sides of {limit}"
        add("success rate by number of moving obstacles (tuned)",
            f"degrades beyond {limit} moving obstacles", text, len(dyn), verdict)
        coll = ", ".join(f"{n}: {s['collision'].pct(ci=False)}" for n, s in by_n.items())
        add("collision rate by number of moving obstacles (tuned)", "(not given)", coll,
            len(dyn), "—")
    else:
        add("scaling with the number of moving obstacles", "degrades beyond 12", "-", 0, "")
    g10 = dyn[dyn["cfg.n_obstacles"] == 10] if len(dyn) else dyn
    period = _finite(_col(g10, "control_period_time_p50_us")) / 1000.0
    if len(period):
        bound = PAPER["step_ms_10_dynamic"]
        add("compute time per control step, 10 moving obstacles (1 position + 10 attitude QPs "
            "and plant steps; trials' medians)", f"< {bound:g} ms",
            f"median {_num(_median(period))} ms, worst trial {_num(float(np.max(period)))} ms",
            len(period), too_few(len(period))
            or ("consistent" if float(np.max(period)) < bound else "above the bound"))
    else:
        add("compute time per control step, 10 moving obstacles", "< 20 ms", "-", 0, "")
    return rows


# ---------------------------------------------------------------------------- the report


def _provenance(df: Any, meta: dict[str, Any], results: Path) -> list[str]:
    lines = [f"- results: `{results}`"]
    if meta:
        lines += [
            f"- {meta.get('kind', 'campaign')} `{meta.get('name', '?')}`, quadcbf "
            f"{meta.get('quadcbf_version', '?')}, spec sha256 "
            f"`{str(meta.get('spec_sha256', ''))[:16]}`",
            f"- trials: {meta.get('trials_in_table', len(df))} in the table of "
            f"{meta.get('trials_planned', '?')} planned"
            + ("" if meta.get("complete", True) else " — **incomplete: rerun the campaign**")
            + f"; {meta.get('trials_failed', 0)} error rows",
            f"- written {meta.get('written_at', '?')} on {meta.get('platform', '?')}, "
            f"executor {meta.get('executor', '?')}",
        ]
        versions = meta.get("versions_in_table") or []
        if len(versions) > 1:
            lines.append(f"- **rows from several quadcbf versions: {', '.join(versions)}**")
    return lines


def _sections(df: Any, meta: dict[str, Any], results: Path, out: Path,
              figures: list[Path], tables: dict[str, list[dict[str, Any]]]) -> list[str]:
    spec = meta.get("spec") or {}
    name = meta.get("name") or spec.get("name") or "results"
    md = [f"# Report: {name}", ""]
    if spec.get("description"):
        md += [str(spec["description"]), ""]
    md += [*_provenance(df, meta, results), ""]

    outcomes, solver = summary_rows(df)
    tables["outcomes"], tables["solver"] = outcomes, solver
    low = (f"{LOW_N_MARK}: fewer than {MIN_TRIALS} trials (wide intervals, no verdict).")
    md += ["## Outcomes per family and setting", "",
           "Success = goal reached; collision = the vehicle's disc touched an obstacle or a "
           "wall; rates with 95% Wilson intervals, medians with 95% bootstrap intervals. "
           + low, "", markdown_table(outcomes), ""]
    md += ["## Solver health and timing", "",
           "Rates of trials with 95% Wilson intervals, medians with 95% bootstrap intervals. "
           "Wall-clock times depend on the machine and its load. " + low, "",
           markdown_table(solver), ""]
    relax = relaxation_rows(df)
    if relax:
        tables["relaxation"] = relax
        md += ["## Collisions × relaxation", "",
               "A trial had relaxed or fallback steps when a layer used its RELAXED fallback, "
               "a barrier row gave (walls among them), a re-solve cap sent a layer to its full "
               "QP, the emergency fallback or the backup manoeuvre ran or a QP failed, at least "
               "once; the other trials "
               "had feasible QPs throughout. A flight ends at contact, so those steps came "
               "before the collision. Rates with 95% Wilson intervals. " + low, "",
               markdown_table(relax), ""]
    worst, why = worst_trials_rows(df, meta, out, results=results)
    if worst:
        tables["worst"] = worst
        md += ["## Worst trials", "",
               f"The {len(worst)} trials of lowest clearance (to obstacles and walls; "
               "negative: contact). Each re-flies exactly with `quadcbf replay` (from the "
               "results folder, checked column by column against the table) or with "
               "`quadcbf run` on its resolved scenario (written next to this report as "
               "`trial_ID.yaml`)."
               + (f" No re-fly command: {why}." if why else ""), "",
               markdown_table(worst), ""]

    if spec.get("paper_comparison"):
        rows = paper_rows(df)
        tables["paper"] = rows
        md += ["## The paper's claims beside ours", "", markdown_table(rows), ""]

    skipped = meta.get("skipped_points") or []
    if skipped:
        rows = [{"point": s["point"], "settings": s["label"], "why": s["message"]}
                for s in skipped]
        tables["skipped"] = rows
        md += ["## Sweep points not flown", "",
               "Validation refused these points; they have no rows.", "",
               markdown_table(rows), ""]

    eq = equal_work(df)
    if eq is not None and df["setting"].nunique() > 1:
        md += ["## Equal work", ""]
        if eq["families_differing"]:
            md.append(
                f"{eq['identical']} of {eq['pairs']} (family, seed) pairs flew one obstacle "
                f"field under every setting; in {', '.join(eq['families_differing'])} the "
                "settings change the field itself (obstacle count, speed, ...)."
            )
        else:
            md.append(f"All {eq['pairs']} (family, seed) pairs flew the same obstacle field "
                      "under every setting.")
        md.append("")

    figs: list[tuple[str, Path | None]] = []
    ok = _ok(df)
    if meta.get("kind") == "sweep" and _col(ok, "cfg.alpha").nunique() >= 2 \
            and _col(ok, "cfg.beta").nunique() >= 2:
        for (fam, base), g in df.groupby(["family", "base_setting"], sort=False):
            title = f"{fam}" + (f", {base}" if base and base != "default" else "")
            other = [c for c in df.columns if c.startswith("param.")
                     and not c.endswith((".alpha", ".beta")) and g[c].nunique() > 1]
            if other:
                title += " (averaged over " + ", ".join(c[6:] for c in other) + ")"
            figs.append((f"(α, β) heat map: {title}",
                         heatmap_figure(g, title, out / f"heatmap_{_slug(fam)}_{_slug(base)}.png")))
    figs.append(("minimum clearance to obstacles",
                 histogram_figure(df, "min_clearance_m", "min clearance [m]",
                                  out / "clearance_hist.png", marker=0.0)))
    settings = [x for x in dict.fromkeys(ok["setting"])]
    figs += [(f"min clearance ECDF: {setting}",
              ecdf_figure(df, setting, out / f"clearance_ecdf_{_slug(setting)}.png"))
             for setting in settings[:MAX_ECDF_FIGURES]]
    figs += [
        ("final error",
         histogram_figure(df, "final_error_pct", "final error [% of start-goal]",
                          out / "error_hist.png")),
        ("success and collision vs number of obstacles",
         rate_curve_figure(df, "cfg.n_obstacles", "number of obstacles",
                           out / "success_vs_obstacles.png")),
        ("success and collision vs obstacle speed",
         rate_curve_figure(df, "cfg.speed_max", "obstacle speed, upper end [m/s]",
                           out / "success_vs_speed.png", kinds=["dynamic"])),
    ]
    drawn = [(t, p) for t, p in figs if p is not None]
    if drawn:
        md += ["## Figures", ""]
        if len(settings) > MAX_ECDF_FIGURES:
            md += [f"Clearance ECDFs of the first {MAX_ECDF_FIGURES} of {len(settings)} "
                   "settings only.", ""]
        for title, p in drawn:
            figures.append(p)
            md += [f"### {title[0].upper() + title[1:]}", "", f"![{title}]({p.name})", ""]

    errs = error_rows(df)
    if errs:
        tables["errors"] = errs
        md += ["## Trials that raised", "", markdown_table(errs), ""]
    return md


def write_report(results: str | Path, out: str | Path | None = None) -> Report:
    """Write ``report.md`` and its figures for a results folder or table."""
    df, meta, folder = read_results(results)
    from quadcbf.errors import QuadcbfError

    for col in ("family", "setting", "status"):
        if col not in df.columns:
            raise QuadcbfError(f"results: '{results}' has no '{col}' column: not a campaign table")
    if "base_setting" not in df.columns:
        df["base_setting"] = df["setting"]
    df = _order_by_plan(df, meta)
    dest = Path(out) if out is not None else folder / "report"
    try:
        dest.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise QuadcbfError(f"--out: cannot create '{dest}': {exc.strerror}") from None
    from quadcbf.results.atomic import atomic_write_text
    from quadcbf.results.atomic import clean_temporaries

    clean_temporaries(dest)  # what a killed earlier report left
    figures: list[Path] = []
    tables: dict[str, list[dict[str, Any]]] = {}
    path = dest / "report.md"
    try:
        md = _sections(df, meta, Path(results), dest, figures, tables)
        atomic_write_text(path, "\n".join(md))
    except OSError as exc:
        where = exc.filename or dest
        raise QuadcbfError(f"--out: cannot write '{where}': {exc.strerror or exc}") from None
    return Report(path=path, figures=figures, text=_console(tables), tables=tables)


def _console(tables: dict[str, list[dict[str, Any]]]) -> str:
    parts = []
    titles: dict[str, str] = {"outcomes": "Outcomes", "solver": "Solver health and timing",
                              "paper": "The paper's claims beside ours",
                              "relaxation": "Collisions x relaxation", "worst": "Worst trials",
                              "skipped": "Sweep points not flown", "errors": "Trials that raised"}
    for key, title in titles.items():
        if key in tables:
            parts += [title, markdown_table(tables[key]), ""]
    return "\n".join(parts)

