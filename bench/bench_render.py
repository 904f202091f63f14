"""Milliseconds per camera frame: render only, conditions only, and both, at 640x480, 1280x720 and 1280x960.

Usage (from the repository root)::

    PYOPENGL_PLATFORM=egl .venv/bin/python bench/bench_render.py [--frames 100] [--conditions glare noise ...]
                                                                  [--stages] [--sizes 640x480 ...] [--set K=V ...]
                                                                  [--no-scenarios]

Frames are taken along the nominal approach from 300 m to 20 m before the
threshold (the aircraft flies at the approach airspeed, so motion_blur has
real motion).  Prints the median and 90th percentile over the frames.  The
rows: each condition with the default parameters and the sun low ahead, the
nine conditions but motion blur stacked, all ten, then (unless ``--no-scenarios``)
each shipped ``scenarios/conditions/*.toml`` as it is: its own parameters (the
motion-blur scenario's exposure is twice the default), sun and schedule.  The
numbers depend on the machine's load (printed before and after): Mesa's
software rasteriser uses all cores (``LP_NUM_THREADS`` threads, default one
per core), so on a 2-core machine with other work a frame can take twice as
long as on an idle one.

Before the table it prints a reference for the host, measured in the same run: a trivial pyrender scene (a
``trimesh`` unit box, one directional light, pyrender's own ``OffscreenRenderer.render`` with its default
flags, colour and depth read back) at each size, and each row's render + conditions as a multiple of it, so
that runs on different hosts can be compared where the milliseconds alone cannot.  The issue that set the 8 ms
target measured "a trivial pyrender scene" at 18-22 ms per 640x480 frame with the default flags on its
machine; its scene is not specified further, so the ratio to that machine is indicative only.

``--stages`` splits the plain render (no conditions) into its stages, with a
glFinish after each so that the rasteriser's threads are done: Python and GL
submission on the calling thread (``submit``), rasterisation of the scene
(``raster``), the 4x MSAA resolve blit (``resolve``) and the read-back into the
returned array (``read``); then, for the same frames, the raster time with
each scene layer hidden in turn (what that layer costs).  The synchronisation
adds a little; ``total`` is the sum as measured this way.  With
``camera.antialiasing_region = markers`` (the default) the 1-sample pass is
rasterised while the 4-sample box pass is submitted, so ``submit`` then holds
part of the raster time; compare totals.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import types
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.camera.approach import approach_state  # noqa: E402
from sim.camera.renderer import FULL_FRAME, CameraRenderer  # noqa: E402
from sim.camera_params import CONDITION_CHOICES  # noqa: E402
from sim.heap import policy_line, retain_freed_memory  # noqa: E402
from sim.regression import scenario_files  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402

CONDITION_SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios" / "conditions"


def _scenario(width: int, height: int, overrides: tuple[str, ...], path: Path | None = None):
    """The default scenario with the sun low ahead (flare and glare in view), or the scenario file ``path`` as it
    is; either at ``width`` x ``height`` with ``overrides``."""
    sun = ("imaging.sun_azimuth_deg=10", "imaging.sun_elevation_deg=12") if path is None else ()
    return load_scenario(path, overrides=(f"camera.width={width}", f"camera.height={height}", *sun, *overrides))


def bench(*, width: int, height: int, frames: int, conditions: tuple[str, ...] | None,
          overrides: tuple[str, ...] = (), path: Path | None = None) -> dict[str, tuple[float, float]]:
    """Median and 90th-percentile ms of the three timings (see the module docstring) for ``conditions``, or, with
    ``conditions`` None, those the scenario (the file ``path``) schedules at each frame, as a run would."""
    sc = _scenario(width, height, overrides, path)
    states = [approach_state(sc, distance_m=d) for d in np.linspace(300.0, 20.0, frames)]
    out: dict[str, list[float]] = {"render": [], "conditions": [], "render+conditions": []}
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(0)) as r:
        r.render(states[0], conditions=conditions)        # warm-up: shader compilation, texture upload
        for st in states:
            R, p = r.camera.pose_in_runway(R_body_to_runway=st.R_body_to_runway, p_body_runway_m=st.p_runway_m)
            conds = conditions if conditions is not None else r.pipeline.conditions_at(p_cam_runway_m=p, t_s=st.t_s)
            t0 = time.perf_counter()
            img = r.render_view(R_cam_to_runway=R, p_cam_runway_m=p)
            t1 = time.perf_counter()
            r.pipeline.apply(img, conditions=conds, R_cam_to_runway=R, p_cam_runway_m=p, state=st)
            t2 = time.perf_counter()
            r.render(st, conditions=conditions)
            t3 = time.perf_counter()
            out["render"].append(t1 - t0)
            out["conditions"].append(t2 - t1)
            out["render+conditions"].append(t3 - t2)
    return {k: (1e3 * float(np.median(v)), 1e3 * float(np.percentile(v, 90))) for k, v in out.items()}


def trivial_reference_ms(*, width: int, height: int, frames: int) -> float:
    """Median ms per frame of a one-box pyrender scene rendered with pyrender's default pass (the issue's reference)."""
    from sim.camera.gl import make_offscreen_renderer, import_pyrender
    from sim.camera.renderer import _delete_offscreen
    import trimesh                                # pyrender's own dependency
    pyrender = import_pyrender()
    scene = pyrender.Scene()
    scene.add(pyrender.Mesh.from_trimesh(trimesh.creation.box(extents=(1.0, 1.0, 1.0))))
    pose = np.eye(4)
    pose[2, 3] = 3.0
    scene.add(pyrender.PerspectiveCamera(yfov=np.pi / 3.0), pose=pose)
    scene.add(pyrender.DirectionalLight(intensity=3.0), pose=pose)
    renderer = make_offscreen_renderer(width_px=width, height_px=height)
    try:
        renderer.render(scene)                      # warm-up: shader compilation
        ts = []
        for _ in range(frames):
            t0 = time.perf_counter()
            renderer.render(scene)
            ts.append(time.perf_counter() - t0)
    finally:
        _delete_offscreen(renderer)
    return 1e3 * float(np.median(ts))


def stages(*, width: int, height: int, frames: int, overrides: tuple[str, ...] = ()) -> tuple[dict, dict]:
    """Median ms of each stage of render_view, and median raster ms with each layer hidden (see the docstring)."""
    from OpenGL.GL import (GL_COLOR_BUFFER_BIT, GL_DRAW_FRAMEBUFFER, GL_LINEAR, GL_READ_FRAMEBUFFER,
                           glBindFramebuffer, glBlitFramebuffer, glFinish)
    sc = _scenario(width, height, overrides)
    states = [approach_state(sc, distance_m=d) for d in np.linspace(300.0, 20.0, frames)]
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(0)) as r:
        inner = r._renderer._renderer
        read = inner._read_main_framebuffer
        mark: dict[str, float] = {}

        def timed_read(self, scene, flags):
            mark["submitted"] = time.perf_counter()
            glFinish()
            mark["rastered"] = time.perf_counter()
            fb_ms = self._main_fb_ms
            box = getattr(self, "_msaa_box", FULL_FRAME)      # camera.antialiasing_region = markers: the box only
            if fb_ms != self._main_fb and box is not None:
                w, h = self._main_fb_dims
                x0, y0, x1, y1 = (0, 0, w, h) if box is FULL_FRAME else box
                glBindFramebuffer(GL_READ_FRAMEBUFFER, fb_ms)
                glBindFramebuffer(GL_DRAW_FRAMEBUFFER, self._main_fb)
                glBlitFramebuffer(x0, h - y1, x1, h - y0, x0, h - y1, x1, h - y0, GL_COLOR_BUFFER_BIT, GL_LINEAR)
                glFinish()
            mark["resolved"] = time.perf_counter()
            self._main_fb_ms = self._main_fb      # resolved already: the read-back only reads
            try:
                return read(scene, flags)
            finally:
                self._main_fb_ms = fb_ms

        inner._read_main_framebuffer = types.MethodType(timed_read, inner)
        poses = [r.camera.pose_in_runway(R_body_to_runway=st.R_body_to_runway, p_body_runway_m=st.p_runway_m)
                 for st in states]
        r.render_view(R_cam_to_runway=poses[0][0], p_cam_runway_m=poses[0][1])
        out: dict[str, list[float]] = {k: [] for k in ("submit", "raster", "resolve", "read", "total")}
        hidden: dict[str, list[float]] = {layer: [] for layer in r.layers}
        for R, p in poses:
            t0 = time.perf_counter()
            r.render_view(R_cam_to_runway=R, p_cam_runway_m=p)
            t1 = time.perf_counter()
            out["submit"].append(mark["submitted"] - t0)
            out["raster"].append(mark["rastered"] - mark["submitted"])
            out["resolve"].append(mark["resolved"] - mark["rastered"])
            out["read"].append(t1 - mark["resolved"])
            out["total"].append(t1 - t0)
            for layer in hidden:
                r.set_layer_visible(layer, False)
                r.render_view(R_cam_to_runway=R, p_cam_runway_m=p)
                r.set_layer_visible(layer, True)
                hidden[layer].append(mark["rastered"] - mark["submitted"])
    med = {k: 1e3 * float(np.median(v)) for k, v in out.items()}
    return med, {k: 1e3 * float(np.median(v)) for k, v in hidden.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--conditions", nargs="*", default=None, choices=CONDITION_CHOICES,
                    help="conditions to time together (default: each one separately, then all but motion_blur, "
                         "then all)")
    ap.add_argument("--sizes", nargs="*", default=["640x480", "1280x720", "1280x960"], metavar="WxH")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override, e.g. camera.antialiasing_samples=1 (repeatable)")
    ap.add_argument("--no-scenarios", action="store_true",
                    help="leave out the rows of the shipped condition scenarios (scenarios/conditions/*.toml)")
    ap.add_argument("--stages", action="store_true",
                    help="only the plain render, split into stages, and the raster cost of each layer")
    args = ap.parse_args(argv)
    print(policy_line(retain_freed_memory()))
    sizes = [tuple(int(v) for v in s.lower().split("x")) for s in args.sizes]
    overrides = tuple(args.overrides)
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
          f"LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'unset')}" + (f"; {' '.join(overrides)}" if overrides else ""))
    if args.stages:
        for width, height in sizes:
            med, hidden = stages(width=width, height=height, frames=args.frames, overrides=overrides)
            print(f"--- {width}x{height}, {args.frames} frames, median ms: " + "  ".join(f"{k} {v:.2f}" for k, v in med.items()))
            print("    raster with one layer hidden: " + "  ".join(f"-{k} {v:.2f}" for k, v in hidden.items()))
        print(f"load average after: {os.getloadavg()[0]:.2f}")
        return 0
    if args.conditions is not None:
        sets, files = [tuple(args.conditions)], []
    else:
        sets = ([(c,) for c in CONDITION_CHOICES] + [tuple(c for c in CONDITION_CHOICES if c != "motion_blur")]
                + [tuple(CONDITION_CHOICES)])
        files = [] if args.no_scenarios else scenario_files(CONDITION_SCENARIOS)
    for width, height in sizes:
        ref = trivial_reference_ms(width=width, height=height, frames=args.frames)
        print(f"--- {width}x{height}, {args.frames} frames along the approach; median / p90 ms per frame; "
              f"reference (one-box pyrender scene, default flags): {ref:.2f} ms"
              + (" (the issue's machine: 18-22 ms)" if (width, height) == (640, 480) else ""))
        rows = [("+".join(conds), conds, None) for conds in sets] + [(f"scenario {f.stem}", None, f) for f in files]
        for label, conds, path in rows:
            res = bench(width=width, height=height, frames=args.frames, conditions=conds, overrides=overrides,
                        path=path)
            cells = "  ".join(f"{k} {m:6.2f} / {p:6.2f}" for k, (m, p) in res.items())
            print(f"{label:<40s} {cells}  (x{res['render+conditions'][0] / ref:.2f} reference)", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
