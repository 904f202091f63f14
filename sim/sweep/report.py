"""The sweep's plots (matplotlib, PNG) and DIR/report.html, a self-contained page (images as base64)."""
from __future__ import annotations

import base64
import html
import io
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from sim.sweep.stats import SUCCESS

MAX_TRACES = 400   # runs drawn in the height / cross-track figure (all of them up to this many)
OUTCOME_COLOURS = {"landed": "tab:green", "hard_landing": "tab:orange", "short": "tab:purple", "long": "tab:blue",
                   "excursion": "tab:brown", "crashed": "tab:red", "go_around": "tab:cyan", "timeout": "tab:gray",
                   "aborted": "black", "error": "magenta", "wall_limit": "olive"}
TRACE_COLUMNS = ["x_m", "y_m", "alt_agl_m", "glide_path_error_m"]


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    _plt().close(fig)
    return buf.getvalue()


def _colour(outcome: str) -> str:
    return OUTCOME_COLOURS.get(outcome, "gray")


def _first_outcome_json(runs_dir: Path, table: pd.DataFrame) -> dict | None:
    for run_id in table.loc[~table["failed"], "run_id"] if len(table) else []:
        path = runs_dir / str(run_id) / "outcome.json"
        if path.exists():
            return json.loads(path.read_text(encoding="utf-8"))
    return None


def touchdown_figure(table: pd.DataFrame, *, outcome_json: dict | None, summary: dict) -> bytes:
    """Touchdown points over the runway outline, its markers, the touchdown box and the 95 % ellipse."""
    from matplotlib.patches import Circle, Ellipse, Rectangle

    from sim.params import build
    from sim.scenario import RunwayParams
    from vision.layout import MarkerLayout

    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 3.6))
    if outcome_json is not None:
        runway = build(RunwayParams, outcome_json["scenario"]["runway"])
        ax.add_patch(Rectangle((0.0, -runway.width_m / 2), runway.length_m, runway.width_m, fill=True,
                               facecolor="0.85", edgecolor="0.3", label="runway"))
        try:
            for m in MarkerLayout.from_runway(runway).markers:
                ax.add_patch(Circle(m.p_runway_m[:2], m.diameter_m / 2, color=m.color, alpha=0.8))
        except Exception:  # noqa: BLE001 - a layout that does not fit is drawn without markers
            pass
        lim = outcome_json["limits"]
        ax.add_patch(Rectangle((lim["box_start_m"], -lim["lateral_m"]), lim["box_end_m"] - lim["box_start_m"],
                               2 * lim["lateral_m"], fill=False, edgecolor="tab:green", linestyle="--",
                               label="touchdown box"))
        aim = outcome_json["scenario"]["guidance"]["aim_point_m"]
        ax.axvline(aim, color="k", linewidth=0.8, linestyle=":", label=f"aim point {aim:g} m")
        ax.set_xlim(min(-10.0, np.nanmin(table["td_x_m"]) - 5) if table["td_x_m"].notna().any() else -10.0,
                    runway.length_m + 10)
        ax.set_ylim(-runway.width_m, runway.width_m)
    td = table.dropna(subset=["td_x_m"])
    for outcome, group in td.groupby("outcome"):
        ax.scatter(group["td_x_m"], group["td_y_m"], s=14, color=_colour(outcome), label=f"{outcome} ({len(group)})",
                   zorder=3, edgecolors="k", linewidths=0.3)
    e = (summary.get("touchdown") or {}).get("ellipse_95")
    if e is not None:
        ax.add_patch(Ellipse((e["centre_x_m"], e["centre_y_m"]), 2 * e["semi_major_m"], 2 * e["semi_minor_m"],
                             angle=e["angle_deg"], fill=False, edgecolor="tab:red", label="95 % ellipse", zorder=4))
    ax.set_xlabel("x along the runway from the threshold (m)")
    ax.set_ylabel("y, + right of the centreline (m)")
    ax.set_title("Touchdown points")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=7, ncol=2)
    return _png(fig)


def traces_figure(table: pd.DataFrame, *, runs_dir: Path) -> tuple[bytes, int]:
    """Height above the runway, cross-track error and glide-path error against x, one line per run."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    drawn = 0
    for _, row in table.iterrows():
        if drawn >= MAX_TRACES:
            break
        steps = runs_dir / str(row["run_id"]) / "steps"
        if not steps.is_dir() or not any(steps.glob("part-*.parquet")):
            continue
        log = pd.read_parquet(steps, columns=TRACE_COLUMNS)
        colour = _colour(row["outcome"])
        kw = {"color": colour, "linewidth": 0.6, "alpha": 0.6}
        axes[0].plot(log["x_m"], log["alt_agl_m"], **kw)
        axes[1].plot(log["x_m"], log["y_m"], **kw)
        axes[2].plot(log["x_m"], log["glide_path_error_m"], **kw)
        drawn += 1
    axes[0].set_ylabel("height above runway (m)")
    axes[1].set_ylabel("cross-track error y (m)")
    axes[2].set_ylabel("glide-path error (m)")
    axes[2].set_xlabel("x along the runway from the threshold (m); the approach is at x < 0")
    axes[0].set_title(f"Approach of {drawn} runs (colour = outcome)")
    for ax in axes:
        ax.grid(True, linewidth=0.3)
    return _png(fig), drawn


def sink_figure(table: pd.DataFrame, *, outcome_json: dict | None) -> bytes:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    td = table.dropna(subset=["td_x_m"])
    for outcome, group in td.groupby("outcome"):
        ax.scatter(group["td_x_m"], group["td_sink_rate_mps"], s=14, color=_colour(outcome), label=outcome)
    if outcome_json is not None:
        ax.axhline(outcome_json["limits"]["limit_sink_mps"], color="tab:orange", linestyle="--",
                   label="limit sink (14 CFR 23.473)")
    ax.set_xlabel("touchdown x (m)")
    ax.set_ylabel("sink rate at touchdown (m/s)")
    ax.set_title("Sink rate against touchdown point")
    ax.grid(True, linewidth=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    return _png(fig)


def outcome_by_variable_figure(table: pd.DataFrame, *, key: str) -> bytes:
    """Outcome counts against one drawn variable (histogram bins for numbers, bars for choices)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    outcomes = sorted(table["outcome"].unique())
    values = table[key]
    numeric = pd.api.types.is_float_dtype(values)
    if numeric:
        edges = np.histogram_bin_edges(values.to_numpy(float), bins=min(12, max(3, int(math.sqrt(len(table))))))
        bottom = np.zeros(len(edges) - 1)
        for outcome in outcomes:
            counts, _ = np.histogram(values[table["outcome"] == outcome].to_numpy(float), bins=edges)
            ax.bar(edges[:-1], counts, width=np.diff(edges), bottom=bottom, align="edge", color=_colour(outcome),
                   label=outcome, edgecolor="k", linewidth=0.3)
            bottom += counts
    else:
        cats = sorted(values.astype(str).unique())
        bottom = np.zeros(len(cats))
        for outcome in outcomes:
            counts = np.array([((values.astype(str) == c) & (table["outcome"] == outcome)).sum() for c in cats])
            ax.bar(cats, counts, bottom=bottom, color=_colour(outcome), label=outcome, edgecolor="k", linewidth=0.3)
            bottom += counts
    ax.set_xlabel(key)
    ax.set_ylabel("runs")
    ax.set_title(f"Outcome by {key}")
    ax.legend(fontsize=7)
    return _png(fig)


def write_html(path: Path, *, title: str, text: str, figures: list[tuple[str, bytes]]) -> None:
    """A self-contained page: a preformatted summary and the PNGs embedded as base64."""
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title></head>",
             f"<body style='font-family:sans-serif;max-width:1000px'><h1>{html.escape(title)}</h1>",
             f"<pre>{html.escape(text)}</pre>"]
    for caption, png in figures:
        data = base64.b64encode(png).decode("ascii")
        parts.append(f"<figure><img alt='{html.escape(caption)}' src='data:image/png;base64,{data}' "
                     f"style='max-width:100%'><figcaption>{html.escape(caption)}</figcaption></figure>")
    parts.append("</body></html>")
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text("\n".join(parts), encoding="utf-8")
    tmp.replace(path)


def write_sweep_report(out_dir: Path, *, table: pd.DataFrame, summary: dict, text: str, vary_keys: list[str],
                       title: str) -> Path:
    """Draw every sweep figure from the table and the runs' step logs and write DIR/report.html."""
    runs_dir = out_dir / "runs"
    outcome_json = _first_outcome_json(runs_dir, table)
    figures = [("Touchdown points over the runway, its markers and the touchdown box",
                touchdown_figure(table, outcome_json=outcome_json, summary=summary))]
    traces, drawn = traces_figure(table, runs_dir=runs_dir)
    figures.append((f"Height, cross-track and glide-path error against x for {drawn} runs", traces))
    figures.append(("Sink rate against touchdown x", sink_figure(table, outcome_json=outcome_json)))
    for key in vary_keys:
        figures.append((f"Outcome by {key}", outcome_by_variable_figure(table, key=key)))
    path = out_dir / "report.html"
    write_html(path, title=title, text=text, figures=figures)
    return path


__all__ = ["write_sweep_report", "write_html", "SUCCESS"]
