"""Statistics of a sweep's table: success rate with its Wilson interval, touchdown dispersion and its
95 % ellipse, sink-rate percentiles, outcome counts, and detection-range statistics when the runs
report them (outcome.json ``navigation`` section, flattened to ``nav_*`` columns)."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

Z_95 = 1.959963984540054          # standard normal quantile for a two-sided 95 % interval
CHI2_2DOF_95 = -2.0 * math.log(0.05)  # chi-square quantile, 2 degrees of freedom, 0.95 (= 5.991)
SUCCESS = "landed"
SINK_PERCENTILES = (5, 50, 95)


def wilson_interval(successes: int, n: int, *, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (Wilson 1927): the p0 with |p_hat - p0| = z sqrt(p0 (1-p0) / n)."""
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= successes <= n:
        raise ValueError(f"successes {successes} outside 0..{n}")
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    lo = 0.0 if successes == 0 else max(0.0, centre - half)   # exact at the ends, where the bound is 0 or 1
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return (lo, hi)


def ellipse_95(x_m: np.ndarray, y_m: np.ndarray) -> dict | None:
    """95 % ellipse of a bivariate normal fitted to (x, y): centre, semi-axes (m) and the major axis's
    angle from +x (deg).  None with fewer than three points."""
    if len(x_m) < 3:
        return None
    cov = np.cov(np.vstack([x_m, y_m]))
    eigval, eigvec = np.linalg.eigh(cov)   # ascending
    eigval = np.clip(eigval, 0.0, None)
    major = eigvec[:, 1]
    return {"centre_x_m": float(np.mean(x_m)), "centre_y_m": float(np.mean(y_m)),
            "semi_major_m": float(math.sqrt(CHI2_2DOF_95 * eigval[1])),
            "semi_minor_m": float(math.sqrt(CHI2_2DOF_95 * eigval[0])),
            "angle_deg": float(math.degrees(math.atan2(major[1], major[0])))}


def _describe(values: np.ndarray) -> dict:
    return {"n": int(len(values)), "mean": float(np.mean(values)), "std": float(np.std(values, ddof=1))
            if len(values) > 1 else math.nan, "min": float(np.min(values)), "max": float(np.max(values))}


def summarize(table: pd.DataFrame) -> dict:
    """The sweep's statistics as plain data (summary.json)."""
    n = len(table)
    outcomes = table["outcome"].value_counts().to_dict() if n else {}
    k = int((table["outcome"] == SUCCESS).sum()) if n else 0
    lo, hi = wilson_interval(k, n)
    out: dict = {"runs": n, "failed_runs": int(table["failed"].sum()) if n else 0,
                 "outcomes": {str(a): int(b) for a, b in sorted(outcomes.items())},
                 "success": {"outcome": SUCCESS, "count": k, "rate": k / n if n else math.nan,
                             "wilson_95": [lo, hi]}}
    td = table.dropna(subset=["td_x_m", "td_y_m"]) if n and "td_x_m" in table else table.iloc[0:0]
    if len(td):
        x, y = td["td_x_m"].to_numpy(float), td["td_y_m"].to_numpy(float)
        out["touchdown"] = {"x_m": _describe(x), "y_m": _describe(y), "ellipse_95": ellipse_95(x, y)}
        if "aim_point_m" in td:
            d = np.abs(x - td["aim_point_m"].to_numpy(float))
            out["touchdown"]["from_aim_point_m"] = _describe(d[np.isfinite(d)]) if np.isfinite(d).any() else None
        sink = td["td_sink_rate_mps"].to_numpy(float)
        out["sink_rate_mps"] = {f"p{q}": float(np.percentile(sink, q)) for q in SINK_PERCENTILES}
        out["sink_rate_mps"]["max"] = float(np.max(sink))
    else:
        out["touchdown"] = None
        out["sink_rate_mps"] = None
    detection = {}
    for col in sorted(c for c in table.columns if c.startswith("nav_") and "detection" in c and c.endswith("_m")):
        values = table[col].to_numpy(float)
        values = values[np.isfinite(values)]
        if len(values):
            detection[col[len("nav_"):]] = {**_describe(values), "p5": float(np.percentile(values, 5)),
                                           "p50": float(np.percentile(values, 50))}
    out["detection"] = detection or None
    wall = table["wall_time_s"].to_numpy(float) if n else np.array([])
    out["wall_time_s"] = {"total_run": float(np.nansum(wall)), "mean_run": float(np.nanmean(wall))} if n else None
    return out


def format_summary(summary: dict) -> str:
    """The printed summary, a few lines."""
    s = summary
    lines = []
    succ = s["success"]
    if s["runs"]:
        lo, hi = succ["wilson_95"]
        lines.append(f"runs: {s['runs']} ({s['failed_runs']} failed to run); {SUCCESS}: {succ['count']} = "
                     f"{100 * succ['rate']:.1f} % (95 % Wilson interval {100 * lo:.1f} to {100 * hi:.1f} %)")
    else:
        lines.append("runs: 0")
    lines.append("outcomes: " + ", ".join(f"{k} {v}" for k, v in s["outcomes"].items()))
    td = s["touchdown"]
    if td is not None:
        lines.append(f"touchdown x: mean {td['x_m']['mean']:.1f} m, std {td['x_m']['std']:.2f} m; "
                     f"y: mean {td['y_m']['mean']:+.2f} m, std {td['y_m']['std']:.2f} m (n {td['x_m']['n']})")
        e = td["ellipse_95"]
        if e is not None:
            lines.append(f"touchdown 95 % ellipse: semi-axes {e['semi_major_m']:.2f} x {e['semi_minor_m']:.2f} m, "
                         f"major axis at {e['angle_deg']:.1f} deg from the runway axis")
        sk = s["sink_rate_mps"]
        lines.append("sink rate at touchdown: " + ", ".join(f"{k} {v:.2f}" for k, v in sk.items()) + " m/s")
    else:
        lines.append("touchdown: none of the runs touched down")
    if s["detection"]:
        for name, d in s["detection"].items():
            lines.append(f"{name}: mean {d['mean']:.1f} m, p5 {d['p5']:.1f} m, min {d['min']:.1f} m (n {d['n']})")
    else:
        lines.append("detection range: not reported by these runs (no navigation section in outcome.json)")
    return "\n".join(lines)
