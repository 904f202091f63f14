"""End to end: every shipped scenario flies to its outcome on true-state navigation.

Asserted on the values: where the wheels touched, how fast the aircraft sank,
where it stopped.
"""
import json
import math
from pathlib import Path

import pandas as pd
import pytest

from sim.loop import run_scenario
from sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]

# scenario: (|y| bound at touchdown m, sink bound m/s)
LANDS = {
    "nominal": (1.0, 1.2),
    "offset": (1.5, 1.2),
    "high": (1.0, 1.2),
    "short_runway": (1.0, 1.2),
    "crosswind": (1.5, 1.2),
    "gusty": (2.0, 1.5),
    "c172p": (3.0, 1.5),
}


def _run(name, tmp_path):
    sc = load_scenario(ROOT / "scenarios" / f"{name}.toml")
    result = run_scenario(sc, out_dir=tmp_path / name)
    return sc, result.summary, result.out_dir


@pytest.mark.parametrize("name", sorted(LANDS))
def test_scenario_lands_in_the_touchdown_box(name, tmp_path):
    sc, s, out = _run(name, tmp_path)
    y_bound, sink_bound = LANDS[name]
    assert s["outcome"] == "landed", s["phases"]
    td, lim = s["touchdown"], s["limits"]
    assert lim["box_start_m"] <= td["x_m"] <= lim["box_end_m"]
    assert sc.guidance.aim_point_m - 5.0 <= td["x_m"]  # not short of the aim point
    assert abs(td["y_m"]) < y_bound
    assert 0.0 < td["sink_rate_mps"] < sink_bound
    assert td["pitch_deg"] > 0.0            # main wheels first, nose up
    assert abs(td["roll_deg"]) < 5.0
    assert s["stop"]["x_m"] < sc.runway.length_m and abs(s["stop"]["y_m"]) < 1.5
    phases = [p["to"] for p in s["phases"]]
    assert phases == ["flare", "touchdown", "rollout", "stopped"]
    log = pd.read_parquet(out / "steps")
    assert len(log) == s["log"]["rows"] and log["t_s"].is_monotonic_increasing
    assert (log["phase"] == "flare").any() and log["weight_on_wheels"].iloc[-1]


def test_gusty_over_seeds_lands_or_goes_around_never_crashes(tmp_path):
    """Moderate turbulence is a dispersion: over seeds 1-10, measured 6 landed and 4 went around."""
    outcomes = []
    for seed in range(1, 11):
        sc = load_scenario(ROOT / "scenarios" / "gusty.toml", seed=seed)
        outcomes.append(run_scenario(sc, out_dir=tmp_path / f"s{seed}").summary["outcome"])
    assert set(outcomes) <= {"landed", "go_around"}, outcomes
    assert outcomes.count("landed") >= 5, outcomes


def _step_log_bytes(out_dir):
    return [p.read_bytes() for p in sorted((out_dir / "steps").glob("part-*.parquet"))]


def test_same_seed_same_outcome(tmp_path):
    sc = load_scenario(ROOT / "scenarios" / "gusty.toml")
    a = run_scenario(sc, out_dir=tmp_path / "a").summary
    b = run_scenario(sc, out_dir=tmp_path / "b").summary
    a.pop("wall_time_s"), b.pop("wall_time_s")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert _step_log_bytes(tmp_path / "a") == _step_log_bytes(tmp_path / "b")
    c = run_scenario(load_scenario(ROOT / "scenarios" / "gusty.toml", seed=99), out_dir=tmp_path / "c").summary
    c.pop("wall_time_s")
    assert c["sim_time_s"] != a["sim_time_s"] or c["touchdown"] != a["touchdown"]


def test_same_seed_same_vision_run_twice_in_one_process(tmp_path):
    # Two runs, two renderers in one process: the scene's draw order must not follow object addresses
    # (it did, and these two runs differed).  From 250 m out, where the markers come into view, to save time.
    sc = load_scenario(ROOT / "scenarios" / "vision" / "occluded_dim.toml",
                       overrides=("initial.distance_m=250", "initial.altitude_m=26.3"))
    a = run_scenario(sc, out_dir=tmp_path / "a").summary
    b = run_scenario(sc, out_dir=tmp_path / "b").summary
    a.pop("wall_time_s"), b.pop("wall_time_s")
    assert a["navigation"]["frames_with_detections"] > 0
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert _step_log_bytes(tmp_path / "a") == _step_log_bytes(tmp_path / "b")


def test_vision_one_frame_behind_flies_the_same_run(tmp_path):
    """Vision pipelined one camera frame behind (overlapping the next frame's rasterisation) against vision on
    each frame in its own tick: with the fix latency (0.1 s) above the camera period (0.05 s) the filter gets
    every fix at the same tick, so the outcome, the step log (detections included) and the telemetry's
    LANDING_TARGETs are identical; a latency below the period is flown sequentially, and forcing the pipeline
    there is refused."""
    from sim.loop import Simulation, StopFlag
    from sim.params import ParamError
    from sim.telemetry import read_tlog

    sc = load_scenario(ROOT / "scenarios" / "vision" / "occluded_dim.toml",
                       overrides=("initial.distance_m=250", "initial.altitude_m=26.3", "sim.max_time_s=8"))
    runs = {}
    for name, pipelined in (("pipelined", None), ("sequential", False)):
        sim = Simulation(sc, out_dir=tmp_path / name, pipeline_vision=pipelined)
        assert sim.pipelined is (pipelined is None)
        (tmp_path / name).mkdir(exist_ok=True)
        summary = sim.run(stop=StopFlag()).summary
        summary.pop("wall_time_s")
        targets = [(r.msg.time_usec, r.msg.target_num, round(r.msg.angle_x, 6))
                   for r in read_tlog(tmp_path / name / "telemetry.tlog") if r.msg.get_type() == "LANDING_TARGET"]
        runs[name] = (summary, targets)
    (a, targets_a), (b, targets_b) = runs["pipelined"], runs["sequential"]
    assert a["navigation"]["fixes"] > 50
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert _step_log_bytes(tmp_path / "pipelined") == _step_log_bytes(tmp_path / "sequential")
    assert len(targets_a) > 100 and targets_a == targets_b
    quick = load_scenario(ROOT / "scenarios" / "vision" / "nominal.toml", overrides=("sensors.vision.latency_s=0.02",))
    assert not Simulation(quick, out_dir=tmp_path / "quick").pipelined
    with pytest.raises(ParamError, match="latency"):
        Simulation(quick, out_dir=tmp_path / "forced", pipeline_vision=True)


def test_a_pipelined_run_cut_short_by_an_error_still_logs_its_rows(tmp_path):
    """Rows held for the next frame's vision are written when the run fails: every tick before the failing one."""
    from sim.loop import Simulation, StopFlag

    sc = load_scenario(ROOT / "scenarios" / "vision" / "nominal.toml", overrides=("camera.width=320",
                                                                                 "camera.height=240"))
    sim = Simulation(sc, out_dir=tmp_path / "cut")
    assert sim.pipelined
    update = sim.guidance.update

    def failing(nav):
        if nav.t_s >= 1.03:     # between camera ticks (1.0, 1.05): rows from 1.0 on are held
            raise RuntimeError("guidance failed")
        return update(nav)
    sim.guidance.update = failing
    with pytest.raises(RuntimeError, match="guidance failed"):
        sim.run(stop=StopFlag())
    log = pd.read_parquet(tmp_path / "cut" / "steps")
    dt = 1.0 / sc.sim.control_rate_hz
    failed_tick = math.ceil(1.03 / dt - 1e-9)            # the first control tick at or after 1.03 s
    assert len(log) == failed_tick and log.t_s.iloc[-1] == pytest.approx((failed_tick - 1) * dt)
    assert (log.detections >= -1).all() and log.t_s.is_monotonic_increasing


def test_stage_timer_only_when_asked(tmp_path):
    """The benchmarks' per-stage wall times: recorded with time_stages=True (and covering the run), nothing
    otherwise; the flight is the same either way."""
    from sim.loop import Simulation, StopFlag

    sc = load_scenario(ROOT / "scenarios" / "nominal.toml", overrides=("sim.max_time_s=5",))
    timed = Simulation(sc, out_dir=tmp_path / "timed", time_stages=True)
    wall = timed.run(stop=StopFlag()).summary["wall_time_s"]
    plain = Simulation(sc, out_dir=tmp_path / "plain")
    plain.run(stop=StopFlag())
    assert set(timed.timer.seconds) == {"aircraft", "navigation", "guidance", "logging"}
    assert 0.3 * wall < sum(timed.timer.seconds.values()) <= wall
    assert plain.timer.seconds == {}
    assert (pd.read_parquet(tmp_path / "timed" / "steps").equals(pd.read_parquet(tmp_path / "plain" / "steps")))
