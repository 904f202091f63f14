"""``autoland tune``: search scenario keys (guidance gains) with Optuna, each trial scored on a small sweep.

Every trial flies the same ``M`` dispersed runs (the sweep plan of the tune seed: common random
numbers, so two trials differ only by their gains) with its suggested values as ``--set`` overrides,
and is scored by

    J = F + S / (M + 1)

* F, the failure rate: the fraction of the M runs whose outcome is not ``landed`` (runs that raised
  or passed the wall-time limit count as failures);
* S in [0, 1), the mean, over the runs that touched down, of the mean of the terms they report:
  d / (d + 10 m) with d the touchdown distance from the aim point, s / (s + 1 m/s) with s the sink
  rate at touchdown, and e / (e + 1 m) with e a navigation estimate error (outcome.json
  ``navigation``, columns ``nav_*error*_m``) when the runs report one; S = 1 when none touched down.

S / (M + 1) < 1 / M, so one failure less always beats any improvement of the other terms: failure
rate first, then touchdown distance, sink rate and estimate error.  Lower is better.

The study lives in ``DIR/study.db`` (SQLite): rerunning the command resumes it, and several processes
given the same DIR share it (``--trials`` is the number of completed trials the study should reach).
"""
from __future__ import annotations

import json
import math
import shutil
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from sim.params import ParamError
from sim.scenario import load_scenario
from sim.sweep.backends import SweepError
from sim.sweep.dist import _key_field, toml_literal
from sim.sweep.runner import make_spec, run_sweep

STUDY_NAME = "autoland-tune"
DISTANCE_SCALE_M = 10.0
SINK_SCALE_MPS = 1.0
ESTIMATE_SCALE_M = 1.0


@dataclass(frozen=True)
class TuneParam:
    key: str
    lo: float
    hi: float
    log: bool
    integer: bool


@dataclass(frozen=True)
class TuneOptions:
    scenario: str
    params: tuple[str, ...]
    trials: int
    runs_per_trial: int
    vary: tuple[str, ...] = ()
    overrides: tuple[str, ...] = ()
    seed: int = 1
    workers: int = 1
    timeout_s: float | None = None
    keep_runs: bool = False


@dataclass(frozen=True)
class TuneResult:
    best_params: dict
    best_value: float
    completed: int
    text: str
    interrupted: bool


def parse_param(text: str, *, scenario: str | None, overrides: tuple[str, ...]) -> TuneParam:
    """``KEY=LO:HI`` or ``KEY=LO:HI:log``, validated against the key's type and range."""
    if "=" not in text:
        raise ParamError(f"--param {text!r}: expected KEY=LO:HI, e.g. guidance.height_kp_mps_per_m=0.05:1.5")
    key, rng = (s.strip() for s in text.split("=", 1))
    tp, _meta = _key_field(key, flag="--param")
    parts = rng.split(":")
    log = len(parts) == 3 and parts[2] == "log"
    if len(parts) not in (2, 3) or (len(parts) == 3 and not log):
        raise ParamError(f"--param {text}: expected KEY=LO:HI or KEY=LO:HI:log")
    if tp not in (int, float):
        raise ParamError(f"--param {text}: {key} is not a number; only numeric keys can be tuned")
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise ParamError(f"--param {text}: LO and HI must be numbers") from None
    if not lo < hi:
        raise ParamError(f"--param {text}: needs LO < HI")
    if log and lo <= 0:
        raise ParamError(f"--param {text}: a log range needs LO > 0")
    integer = tp is int
    for probe in (lo, hi):
        value = int(probe) if integer else probe
        try:
            load_scenario(scenario, overrides=(*overrides, f"{key}={toml_literal(value)}"))
        except ParamError as exc:
            raise ParamError(f"--param {text}: {exc}") from None
    return TuneParam(key=key, lo=lo, hi=hi, log=log, integer=integer)


def _soft(values: np.ndarray, scale: float) -> np.ndarray:
    return values / (values + scale)


def score(table: pd.DataFrame) -> tuple[float, dict]:
    """J of one trial's table (see the module docstring) and its parts."""
    m = len(table)
    if m == 0:
        raise ValueError("a trial needs at least one run")
    failure = float((table["outcome"] != "landed").mean())
    td = table[table["td_x_m"].notna()] if "td_x_m" in table else table.iloc[0:0]
    parts = {"failure_rate": failure, "runs": m, "touched_down": len(td)}
    if len(td):
        terms = [_soft(np.abs(td["td_x_m"].to_numpy(float) - td["aim_point_m"].to_numpy(float)), DISTANCE_SCALE_M),
                 _soft(np.abs(td["td_sink_rate_mps"].to_numpy(float)), SINK_SCALE_MPS)]
        parts["mean_distance_from_aim_m"] = float(np.mean(np.abs(td["td_x_m"] - td["aim_point_m"])))
        parts["mean_sink_rate_mps"] = float(np.mean(td["td_sink_rate_mps"]))
        err_cols = [c for c in td.columns if c.startswith("nav_") and "error" in c and c.endswith("_m")]
        for col in err_cols:
            e = np.abs(td[col].to_numpy(float))
            if np.isfinite(e).all():
                terms.append(_soft(e, ESTIMATE_SCALE_M))
                parts[f"mean_{col}"] = float(np.mean(e))
        secondary = float(np.mean(np.mean(np.vstack(terms), axis=0)))
    else:
        secondary = 1.0
    parts["secondary"] = secondary
    return failure + secondary / (m + 1), parts


def best_toml(params: dict, *, value: float, completed: int, study_path: Path) -> str:
    """The best values as TOML tables by their section (``[guidance]`` for gains), to paste into a scenario."""
    tables: dict[str, list[str]] = {}
    for key, v in params.items():
        section, _, name = key.rpartition(".")
        tables.setdefault(section, []).append(f"{name} = {toml_literal(v)}")
    lines = [f"# autoland tune: best of {completed} completed trials, J = {value:.6g} (lower is better)",
             f"# study {study_path}; paste into a scenario (merge with a [guidance] table it already has)"]
    for section, items in tables.items():
        lines.append("")
        if section:
            lines.append(f"[{section}]")
        lines.extend(items)
    return "\n".join(lines) + "\n"


def _figures(study, out_dir: Path) -> list[tuple[str, bytes]]:
    import optuna

    from sim.sweep.report import _plt, _png

    plt = _plt()
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    fig, ax = plt.subplots(figsize=(7, 3.8))
    numbers = [t.number for t in done]
    values = [t.value for t in done]
    ax.scatter(numbers, values, s=16, label="trial")
    if values:
        ax.step(numbers, np.minimum.accumulate(values), where="post", color="tab:red", label="best so far")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective J (lower is better)")
    ax.set_title("Objective over trials")
    ax.grid(True, linewidth=0.3)
    ax.legend(fontsize=8)
    figures = [("Objective over trials", _png(fig))]
    fig, ax = plt.subplots(figsize=(7, 0.6 + 0.5 * max(1, len(study.best_params) if done else 1)))
    try:
        importance = optuna.importance.get_param_importances(
            study, evaluator=optuna.importance.PedAnovaImportanceEvaluator())
        names = list(importance)[::-1]
        ax.barh(names, [importance[n] for n in names])
        ax.set_xlabel("importance (PED-ANOVA, normalised)")
        caption = "Parameter importance"
    except (ValueError, RuntimeError, ZeroDivisionError) as exc:
        ax.text(0.5, 0.5, f"importance not available: {exc}", ha="center", va="center", fontsize=8)
        ax.set_axis_off()
        caption = "Parameter importance (not available for this study)"
    ax.set_title("Parameter importance")
    figures.append((caption, _png(fig)))
    return figures


def tune(options: TuneOptions, *, out_dir: Path) -> TuneResult:
    """Run (or resume) the study in ``out_dir`` until it has ``options.trials`` completed trials."""
    try:
        import optuna
    except ImportError:
        raise SweepError("autoland tune needs Optuna: pip install -e '.[tune]' (or pip install 'optuna>=3.4')") from None
    from sim.sweep.report import write_html

    if not options.params:
        raise ParamError("autoland tune: give at least one --param KEY=LO:HI, e.g. "
                         "--param guidance.height_kp_mps_per_m=0.05:1.5")
    if options.trials < 1 or options.runs_per_trial < 1:
        raise ParamError("--trials and --runs-per-trial must be at least 1")
    params = [parse_param(t, scenario=options.scenario, overrides=options.overrides) for t in options.params]
    tuned_keys = {p.key for p in params}
    base = make_spec(scenario_path=options.scenario, base_overrides=options.overrides, vary_texts=options.vary,
                     seed=options.seed, runs=options.runs_per_trial)
    clash = tuned_keys & {v.key for v in base.varies}
    if clash:
        raise ParamError(f"--param {sorted(clash)[0]}: also given with --vary; tune or vary a key, not both")
    out_dir = Path(out_dir)
    try:
        (out_dir / "trials").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError(f"cannot write to {str(out_dir)!r} ({exc.strerror}); pass a writable --out") from None
    setup = {"scenario": options.scenario, "set": list(options.overrides), "vary": list(options.vary),
             "param": list(options.params), "seed": options.seed, "runs_per_trial": options.runs_per_trial}
    setup_path = out_dir / "tune.json"
    if setup_path.exists():
        old = json.loads(setup_path.read_text(encoding="utf-8"))
        if old != setup:
            changed = sorted(k for k in setup if old.get(k) != setup[k])
            raise SweepError(f"{out_dir} holds another study (its {', '.join(changed)} differ); rerun with the "
                             f"same options to resume it, or pass another --out")
    else:
        setup_path.write_text(json.dumps(setup, indent=2) + "\n", encoding="utf-8")

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study_path = out_dir / "study.db"
    with warnings.catch_warnings():   # the heartbeat (stale RUNNING trials of a killed process become FAIL) is "experimental"
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        storage = optuna.storages.RDBStorage(f"sqlite:///{study_path.resolve()}", heartbeat_interval=30,
                                             grace_period=120)
    sampler = optuna.samplers.TPESampler(seed=options.seed, n_startup_trials=min(8, max(2, options.trials // 3)))
    study = optuna.create_study(study_name=STUDY_NAME, storage=storage, direction="minimize", sampler=sampler,
                                load_if_exists=True)
    backend = "inline" if options.workers == 1 else "local"

    def objective(trial) -> float:
        sets = []
        for p in params:
            if p.integer:
                v = trial.suggest_int(p.key, int(math.ceil(p.lo)), int(math.floor(p.hi)), log=p.log)
            else:
                v = trial.suggest_float(p.key, p.lo, p.hi, log=p.log)
            sets.append(f"{p.key}={toml_literal(v)}")
        spec = make_spec(scenario_path=options.scenario, base_overrides=(*options.overrides, *sets),
                         vary_texts=options.vary, seed=options.seed, runs=options.runs_per_trial)
        trial_dir = out_dir / "trials" / f"{trial.number:04d}"
        result = run_sweep(spec, out_dir=trial_dir, workers=options.workers, backend=backend,
                           wall_limit_s=options.timeout_s, progress=False)
        if result.interrupted:
            raise KeyboardInterrupt
        value, parts = score(result.table)
        for k, v in parts.items():
            trial.set_user_attr(k, v)
        if not options.keep_runs:
            shutil.rmtree(trial_dir / "runs", ignore_errors=True)
        return value

    def completed() -> int:
        return len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)))

    interrupted = False
    if completed() < options.trials:
        try:
            study.optimize(objective, n_trials=None, catch=(),
                           callbacks=[optuna.study.MaxTrialsCallback(options.trials,
                                                                     states=(optuna.trial.TrialState.COMPLETE,))])
        except KeyboardInterrupt:
            interrupted = True
    n_done = completed()
    if n_done == 0:
        raise SweepError(f"no trial of {out_dir} has completed yet; rerun the command to go on")
    best = study.best_trial
    (out_dir / "best.toml").write_text(best_toml(best.params, value=best.value, completed=n_done,
                                                 study_path=study_path), encoding="utf-8")
    attrs = best.user_attrs
    lines = [f"trials completed: {n_done}; best trial {best.number}: J = {best.value:.6g}",
             "best values: " + ", ".join(f"{k} = {v:.6g}" for k, v in best.params.items()),
             f"its runs: failure rate {attrs.get('failure_rate', math.nan):.2f} of {attrs.get('runs')}, "
             f"touched down {attrs.get('touched_down')}, mean distance from the aim point "
             f"{attrs.get('mean_distance_from_aim_m', math.nan):.1f} m, mean sink rate "
             f"{attrs.get('mean_sink_rate_mps', math.nan):.2f} m/s",
             "as overrides: " + " ".join(f"--set {k}={toml_literal(v)}" for k, v in best.params.items())]
    if interrupted:
        lines.append("interrupted: rerun the same command to resume the study")
    text = "\n".join(lines)
    write_html(out_dir / "report.html", title=f"Tuning {options.scenario}", text=text + "\n\n" + __doc__,
               figures=_figures(study, out_dir))
    return TuneResult(best_params=dict(best.params), best_value=float(best.value), completed=n_done, text=text,
                      interrupted=interrupted)
