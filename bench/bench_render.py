"""Milliseconds per camera frame: render only, conditions only, and both, at 640x480 and 1280x720.

Usage (from the repository root)::

    PYOPENGL_PLATFORM=egl .venv/bin/python bench/bench_render.py [--frames 100] [--conditions glare noise ...]

Frames are taken along the nominal approach from 300 m to 20 m before the
threshold (the aircraft flies at the approach airspeed, so motion_blur has
real motion).  Prints the median and 90th percentile over the frames.  The
numbers depend on the machine's load: Mesa's software rasteriser uses all
cores.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.camera.approach import approach_state  # noqa: E402
from sim.camera.renderer import CameraRenderer  # noqa: E402
from sim.camera_params import CONDITION_CHOICES  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402


def bench(*, width: int, height: int, frames: int, conditions: tuple[str, ...]) -> dict[str, tuple[float, float]]:
    sc = load_scenario(None, overrides=(f"camera.width={width}", f"camera.height={height}",
                                        "imaging.sun_azimuth_deg=10", "imaging.sun_elevation_deg=12"))
    states = [approach_state(sc, distance_m=d) for d in np.linspace(300.0, 20.0, frames)]
    out: dict[str, list[float]] = {"render": [], "conditions": [], "render+conditions": []}
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(0)) as r:
        r.render(states[0], conditions=conditions)        # warm-up: shader compilation, texture upload
        for st in states:
            R, p = r.camera.pose_in_runway(R_body_to_runway=st.R_body_to_runway, p_body_runway_m=st.p_runway_m)
            t0 = time.perf_counter()
            img = r.render_view(R_cam_to_runway=R, p_cam_runway_m=p)
            t1 = time.perf_counter()
            r.pipeline.apply(img, conditions=conditions, R_cam_to_runway=R, p_cam_runway_m=p, state=st)
            t2 = time.perf_counter()
            r.render(st, conditions=conditions)
            t3 = time.perf_counter()
            out["render"].append(t1 - t0)
            out["conditions"].append(t2 - t1)
            out["render+conditions"].append(t3 - t2)
    return {k: (1e3 * float(np.median(v)), 1e3 * float(np.percentile(v, 90))) for k, v in out.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--conditions", nargs="*", default=None, choices=CONDITION_CHOICES,
                    help="conditions to time together (default: each one separately, then all but motion_blur)")
    args = ap.parse_args(argv)
    if args.conditions is not None:
        sets = [tuple(args.conditions)]
    else:
        sets = [(c,) for c in CONDITION_CHOICES] + [tuple(c for c in CONDITION_CHOICES if c != "motion_blur")]
    for width, height in ((640, 480), (1280, 720)):
        print(f"--- {width}x{height}, {args.frames} frames along the approach; median / p90 ms per frame")
        for conds in sets:
            res = bench(width=width, height=height, frames=args.frames, conditions=conds)
            cells = "  ".join(f"{k} {m:6.2f} / {p:6.2f}" for k, (m, p) in res.items())
            print(f"{'+'.join(conds):<40s} {cells}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
