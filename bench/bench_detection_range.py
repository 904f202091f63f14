"""Detection range on the project's renderer: per imaging condition and marker size, how far out every marker is found.

    PYOPENGL_PLATFORM=egl python bench/bench_detection_range.py [--frames 20] [--sizes 3 5 8] [--width 640 --height 480]
        [--pitch-deg -10] [--conditions normal glare ...] [--seed 0]

For each scenario in scenarios/conditions/*.toml (with the file's own
occlusion, and with 40 % occlusion of all four markers), each marker diameter,
and each distance before the threshold on the glide path (body pitch -1.5 deg),
``--frames`` frames with pose jitter from a seeded Generator
(``vision/render_eval.py``, PoseJitter: 2 m along, 1.5 m across, 0.5 m height,
2/1/1.5 deg roll/pitch/yaw).  A frame counts as a success when every *scored*
marker (whole ellipse inside the image, >= 4 px) is detected; frames with no
scored marker do not count.  Printed per cell:

* ``range``: the farthest distance at which >= 95 % of the frames succeed;
* ``from td``: the farthest distance D such that every sampled distance from
  the flare (2-5 m high, pitch 0-8 deg; the frames at "F") up to D succeeds in
  >= 95 % of frames (the range over which vision can be the navigation source);
* FP: false positives per frame.

``--hint camera`` gives the detector the camera model and the frame's true
attitude (``DetectionHint(camera=, R_body_to_runway=)``), as the closed loop
does while it acquires the markers (blobs must then have a ground disc's shape
at their pixel and lie below the horizon); the default ``none`` detects on the
plain frame.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.camera.renderer import CameraRenderer  # noqa: E402
from sim.regression import scenario_files  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402
from vision.camera_model import PinholeCamera  # noqa: E402
from vision.detector import DetectionHint, MarkerDetector  # noqa: E402
from vision.evaluate import score_image  # noqa: E402
from vision.render_eval import flare_state, frame_truths, glide_path_state  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DISTANCES_M = (0, 10, 20, 30, 45, 60, 80, 100, 125, 150, 175, 200, 250, 300, 350, 400)
MIN_SUCCESS = 0.95


def run_cell(*, scenario, detector: MarkerDetector, frames: int, rng: np.random.Generator, with_camera: bool):
    """{distance or 'F': (successes, counted frames)}, false positives, frames; ``with_camera``: the camera
    and the true attitude as the detector's hint."""
    camera = PinholeCamera.from_params(scenario.camera)
    out: dict = {}
    fp = n = 0
    with CameraRenderer.from_scenario(scenario, rng=np.random.default_rng(int(rng.integers(2**31)))) as r:
        for d in ("F",) + DISTANCES_M:
            ok = cnt = 0
            for _ in range(frames):
                if d == "F":
                    st = flare_state(scenario, x_runway_m=float(rng.uniform(-10.0, 40.0)),
                                     height_m=float(rng.uniform(2.0, 5.0)), pitch_deg=float(rng.uniform(0.0, 8.0)),
                                     rng=rng)
                else:
                    st = glide_path_state(scenario, distance_m=float(d), rng=rng)
                fr = r.render(st)
                truths = frame_truths(scenario, fr)
                hint = DetectionHint(camera=camera, R_body_to_runway=st.R_body_to_runway) if with_camera else None
                s = score_image(detector.detect(fr.image_rgb, hint=hint), truths)
                fp += s.n_false_positives
                n += 1
                req = [f for t, f in zip(truths, s.found) if t.scored]
                if req:
                    cnt += 1
                    ok += all(req)
            out[d] = (ok, cnt)
    return out, fp, n


def summarise(cell: dict) -> tuple[float | None, float | None]:
    good = {d: cnt > 0 and ok / cnt >= MIN_SUCCESS for d, (ok, cnt) in cell.items()}
    far = max((d for d in DISTANCES_M if good[d]), default=None)
    from_td = None
    if good["F"]:
        from_td = -1.0
        for d in DISTANCES_M:
            if not good[d]:
                break
            from_td = d
    return far, from_td


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--sizes", type=float, nargs="+", default=[3.0, 5.0, 8.0])
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--pitch-deg", type=float, default=-10.0)
    ap.add_argument("--conditions", nargs="*", default=None, help="scenario stems in scenarios/conditions")
    ap.add_argument("--occlusions", type=float, nargs="+", default=[-1.0, 0.4],
                    help="-1: the scenario file's own occlusion")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--detail", action="store_true", help="print successes per distance")
    ap.add_argument("--hint", choices=("none", "camera"), default="none",
                    help="camera: the camera model and true attitude as the detector's hint (the closed loop's "
                         "acquisition)")
    a = ap.parse_args(argv)
    files = scenario_files(ROOT / "scenarios" / "conditions")   # not the envelopes beside them
    if a.conditions:
        files = [f for f in files if f.stem in a.conditions]
    det = MarkerDetector()
    rng = np.random.default_rng(a.seed)
    print(f"{a.width}x{a.height}, camera pitch {a.pitch_deg} deg, {a.frames} frames per distance, seed {a.seed}, "
          f"hint {a.hint}; "
          f"range / from-touchdown range (m; '-' none) / FP per frame")
    print(f"{'condition':16s} {'occl':>5s} " + " ".join(f"{f'{s:g} m marker':>22s}" for s in a.sizes))
    t0 = time.time()
    for f in files:
        for occ in a.occlusions:
            if occ >= 0.0 and f.stem == "occlusion":
                continue                          # the file is already the 40 % case
            cells = []
            for size in a.sizes:
                ov = (f"camera.width={a.width}", f"camera.height={a.height}", f"camera.pitch_deg={a.pitch_deg}",
                      f"runway.marker_diameter_m={size}")
                if occ >= 0.0:
                    ov += (f"imaging.occlusion={occ}",)
                sc = load_scenario(f, overrides=ov)
                cell, fp, n = run_cell(scenario=sc, detector=det, frames=a.frames, rng=rng,
                                       with_camera=a.hint == "camera")
                far, td = summarise(cell)
                cells.append(f"{'-' if far is None else far:>5} / {'-' if td is None else ('F' if td < 0 else td):>4}"
                             f" / {fp / n:4.2f}")
                if a.detail:
                    print(f"    {f.stem} {size:g} m occ {sc.imaging.occlusion}: "
                          + " ".join(f"{d}:{ok}/{cnt}" for d, (ok, cnt) in cell.items()))
            print(f"{f.stem:16s} {sc.imaging.occlusion:5.2f} " + " ".join(f"{c:>22s}" for c in cells), flush=True)
    print(f"({time.time() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
