"""Landing regression checks: a scenario, its envelope, and its committed reference outcome.

Beside every scenario file ``NAME.toml`` stand

* ``NAME.envelope.toml``: what counts as acceptable (written by hand; format below);
* ``NAME.reference.json``: the outcome of the last accepted run with the scenario's fixed seed
  (``outcome.json`` without its wall time), rewritten only by ``autoland check --update``.

A check runs the scenario with its own seed and fails when the outcome leaves the envelope or when
it differs from the reference at all: any change of behaviour shows up as a diff, and is accepted
on purpose with ``--update``.

Envelope format (every key optional; units in the names)::

    outcome = ["landed"]              # allowed outcomes; with "go_around" in it, a run that went around
                                      # without touching down passes the touchdown, stop and navigation
                                      # bounds below (they bound the landings only)
    touchdown_x_m = [30.0, 60.0]      # touchdown beyond the threshold, inclusive range
    touchdown_abs_y_max_m = 1.0       # |y| at touchdown
    sink_rate_max_mps = 1.2           # sink rate at touchdown
    stop_x_max_m = 200.0              # where the rollout ended
    nav_error_touchdown_max_m = 1.0   # estimate's position error at touchdown (vision runs)
    reference_exact = true            # false: a reference diff is reported, not failed (for a scenario of
                                      # your own that is not bit-reproducible; every shipped one is)
"""
from __future__ import annotations

import json
import math
import tempfile
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from sim.params import ParamError

ENVELOPE_KEYS = ("outcome", "touchdown_x_m", "touchdown_abs_y_max_m", "sink_rate_max_mps", "stop_x_max_m",
                 "nav_error_touchdown_max_m", "reference_exact")
VOLATILE_KEYS = ("wall_time_s",)
FLOAT_TOLERANCE = 1e-6   # references are written rounded; compare numbers to this absolute tolerance


class CheckInterrupted(RuntimeError):
    """SIGINT or SIGTERM ended a check's run: the check stops, and no reference is written from that run."""


@dataclass
class CheckResult:
    scenario: Path
    passed: bool
    outcome: str
    failures: list[str] = field(default_factory=list)
    reference: str = "same"      # same, differs, missing, updated
    notes: list[str] = field(default_factory=list)
    summary: dict | None = None


def envelope_path(scenario: Path) -> Path:
    return scenario.with_name(scenario.stem + ".envelope.toml")


def reference_path(scenario: Path) -> Path:
    return scenario.with_name(scenario.stem + ".reference.json")


def scenario_files(root: Path) -> list[Path]:
    """Every scenario under ``root`` (envelopes and other TOML helpers excluded)."""
    return sorted(p for p in root.rglob("*.toml") if not p.name.endswith(".envelope.toml"))


def load_envelope(scenario: Path) -> dict:
    path = envelope_path(scenario)
    if not path.is_file():
        raise ParamError(f"{scenario}: no envelope {path.name} beside it; write one (see sim/regression.py "
                         f"for the format)")
    try:
        env = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ParamError(f"{path}: not valid TOML ({exc})") from None
    unknown = sorted(set(env) - set(ENVELOPE_KEYS))
    if unknown:
        raise ParamError(f"{path}: unknown key {unknown[0]!r}; allowed keys are {', '.join(ENVELOPE_KEYS)}")
    return env


def check_envelope(summary: dict, env: dict) -> list[str]:
    """The ways ``summary`` (an outcome.json) leaves the envelope; empty when it is inside."""
    fails = []
    if "outcome" in env and summary["outcome"] not in env["outcome"]:
        fails.append(f"outcome {summary['outcome']} not in {env['outcome']}")
    td = summary.get("touchdown")
    # a go-around the envelope allows, flown before any touchdown, has no landing to bound
    went_around = summary["outcome"] == "go_around" and "go_around" in env.get("outcome", ()) and td is None
    needs_td = [k for k in ("touchdown_x_m", "touchdown_abs_y_max_m", "sink_rate_max_mps") if k in env]
    if needs_td and td is None and not went_around:
        fails.append("no touchdown")
    if td is not None:
        if "touchdown_x_m" in env:
            lo, hi = env["touchdown_x_m"]
            if not lo <= td["x_m"] <= hi:
                fails.append(f"touchdown x {td['x_m']:.2f} m outside [{lo}, {hi}]")
        if "touchdown_abs_y_max_m" in env and abs(td["y_m"]) > env["touchdown_abs_y_max_m"]:
            fails.append(f"touchdown |y| {abs(td['y_m']):.2f} m > {env['touchdown_abs_y_max_m']}")
        if "sink_rate_max_mps" in env and td["sink_rate_mps"] > env["sink_rate_max_mps"]:
            fails.append(f"sink {td['sink_rate_mps']:.2f} m/s > {env['sink_rate_max_mps']}")
    if "stop_x_max_m" in env and not went_around:
        stop = summary.get("stop")
        if stop is None or stop["x_m"] > env["stop_x_max_m"]:
            fails.append(f"stop {None if stop is None else round(stop['x_m'], 2)} beyond {env['stop_x_max_m']} m")
    if "nav_error_touchdown_max_m" in env and not went_around:
        err = (summary.get("navigation") or {}).get("error_at_touchdown_m")
        if err is None or err > env["nav_error_touchdown_max_m"]:
            fails.append(f"navigation error at touchdown {err} m > {env['nav_error_touchdown_max_m']}")
    return fails


def comparable(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in VOLATILE_KEYS}


def diff(a, b, *, path: str = "") -> list[str]:
    """Paths at which two JSON documents differ (numbers within FLOAT_TOLERANCE are equal)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            sub = f"{path}.{k}" if path else k
            if k not in a or k not in b:
                out.append(f"{sub}: {'added' if k not in a else 'removed'}")
            else:
                out.extend(diff(a[k], b[k], path=sub))
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items -> {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in diff(x, y, path=f"{path}[{i}]")]
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return [] if math.isclose(a, b, rel_tol=0.0, abs_tol=FLOAT_TOLERANCE) else [f"{path}: {a} -> {b}"]
    return [] if a == b else [f"{path}: {a!r} -> {b!r}"]


def check_scenario(scenario: Path, *, update: bool = False, out_dir: Path | None = None) -> CheckResult:
    """Run ``scenario`` with its own seed and check it against its envelope and reference."""
    from sim.loop import run_scenario
    from sim.scenario import load_scenario

    scenario = Path(scenario)
    env = load_envelope(scenario)
    sc = load_scenario(scenario)
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = out_dir if out_dir is not None else Path(tmp) / "run"
        summary = run_scenario(sc, out_dir=run_dir).summary
    if summary.get("aborted_by"):
        raise CheckInterrupted(f"{summary['aborted_by']} stopped the check during {scenario}; its reference and "
                               f"those of the scenarios after it are unchanged: run the check again")
    result = CheckResult(scenario=scenario, passed=True, outcome=summary["outcome"], summary=summary)
    result.failures = check_envelope(summary, env)
    ref = reference_path(scenario)
    current = comparable(summary)
    if update:
        ref.write_text(json.dumps(current, indent=2, sort_keys=True) + "\n", encoding="utf-8")
        result.reference = "updated"
    elif not ref.is_file():
        result.reference = "missing"
        result.failures.append(f"no reference {ref.name}; run autoland check --update to write it")
    else:
        changes = diff(json.loads(ref.read_text(encoding="utf-8")), current)
        if changes:
            result.reference = "differs"
            shown = "; ".join(changes[:5]) + (f"; and {len(changes) - 5} more" if len(changes) > 5 else "")
            if env.get("reference_exact", True):
                result.failures.append(f"differs from {ref.name}: {shown}")
            else:
                result.notes.append(f"differs from {ref.name} (not exact for this scenario): {shown}")
    result.passed = not result.failures
    return result


def format_table(results: list[CheckResult]) -> str:
    rows = [("scenario", "result", "outcome", "touchdown x (m)", "|y| (m)", "sink (m/s)", "reference")]
    for r in results:
        td = (r.summary or {}).get("touchdown") or {}
        rows.append((str(r.scenario), "PASS" if r.passed else "FAIL", r.outcome,
                     f"{td['x_m']:.1f}" if td else "-", f"{abs(td['y_m']):.2f}" if td else "-",
                     f"{td['sink_rate_mps']:.2f}" if td else "-", r.reference))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths)) for row in rows]
    for r in results:
        for f in r.failures:
            lines.append(f"{r.scenario}: {f}")
        for n in r.notes:
            lines.append(f"{r.scenario}: note: {n}")
    return "\n".join(lines)
