"""Print the README's truth-versus-vision table from the committed reference outcomes.

    .venv/bin/python scripts/truth_vs_vision.py

Each row pairs scenarios/NAME.reference.json (truth navigation) with
scenarios/vision/NAME.reference.json (vision navigation); the references are the outcomes of the
scenarios' fixed seeds, rewritten by `autoland check --update`.
"""
from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NAMES = ("nominal", "crosswind", "gusty", "offset", "high", "short_runway")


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


if __name__ == "__main__":
    main()
