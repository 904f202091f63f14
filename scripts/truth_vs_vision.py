"""Print the README's truth-versus-vision table and its fault table from the committed reference outcomes.

    .venv/bin/python scripts/truth_vs_vision.py

Each row of the first table pairs scenarios/NAME.reference.json (truth navigation) with
scenarios/vision/NAME.reference.json (vision navigation); the second has one row per
scenarios/faults/NAME.reference.json.  The references are the outcomes of the scenarios' fixed seeds,
rewritten by `autoland check --update`.
"""
from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NAMES = ("nominal", "crosswind", "gusty", "offset", "high", "short_runway")
FAULTS = {      # scenarios/faults/NAME.toml: what the fault is, in the README's words (row order)
    "dropped_frames": "30 % of frames dropped",
    "frozen_frames": "2 %/frame, 0.5 s freezes",
    "black_burst": "2 s black from 25 m",
    "lens_smear": "smear r = 12 % width below centre",
    "false_objects": "red car, blue tarpaulin, yellow sign",
    "marker_missing": "marker 0 not on the runway",
    "marker_moved": "marker 1 drawn 3 m further",
    "accel_bias_step": "+0.5 m/s^2 on x at 10 s",
    "gps_loss": "no GPS 0-20 s",
    "baro_drift": "+0.2 m/s from 5 s",
    "attitude_bias_step": "pitch +1 deg, yaw +2 deg at 15 s",
    "wind_shear": "4 m/s tailwind below 15 m",
    "flare_gust": "4 m/s crosswind gust at 3 m wheel height",
}


def _cells(ref: Path) -> list[str]:
    if not ref.is_file():
        return ["-"] * 5
    s = json.loads(ref.read_text())
    td = s.get("touchdown")
    nav = s.get("navigation") or {}
    err = nav.get("error_at_touchdown_m")
    if td is None:
        return [s["outcome"], "-", "-", "-", "-"]
    return [s["outcome"], f"{td['x_m']:.1f}", f"{td['y_m']:+.2f}", f"{td['sink_rate_mps']:.2f}",
            "-" if err is None or nav.get("source") == "truth" else f"{err:.2f}"]


def main() -> None:
    print("| scenario | truth: outcome | x (m) | y (m) | sink (m/s) | vision: outcome | x (m) | y (m) | sink (m/s) "
          "| estimate error at touchdown (m) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in NAMES:
        t = _cells(ROOT / "scenarios" / f"{name}.reference.json")[:4]
        v = _cells(ROOT / "scenarios" / "vision" / f"{name}.reference.json")
        print(f"| {name} | " + " | ".join(t + v) + " |")
    for ref in sorted((ROOT / "scenarios" / "vision").glob("*.reference.json")):
        name = ref.name.removesuffix(".reference.json")
        if name not in NAMES:
            v = _cells(ref)
            print(f"| vision/{name} | - | - | - | - | " + " | ".join(v) + " |")
    print()
    print("| scenario | fault | outcome | touchdown x (m) | y (m) | sink (m/s) | estimate error at touchdown (m) |")
    print("|---|---|---|---|---|---|---|")
    shipped = {ref.name.removesuffix(".reference.json")
               for ref in (ROOT / "scenarios" / "faults").glob("*.reference.json")}
    if shipped != set(FAULTS):
        raise SystemExit(f"scripts/truth_vs_vision.py: FAULTS lists {sorted(set(FAULTS))} but scenarios/faults has "
                         f"references for {sorted(shipped)}; add or remove the fault's row description in FAULTS")
    for name, what in FAULTS.items():
        print(f"| {name} | {what} | " + " | ".join(_cells(ROOT / "scenarios" / "faults" / f"{name}.reference.json"))
              + " |")


if __name__ == "__main__":
    main()
