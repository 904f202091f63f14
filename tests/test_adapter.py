"""Physical invariants of the JSBSim adapter and sanity of the project UAV model."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from aircraft.adapter import JSBSimAircraft, RunwayFrame
from guidance.control import PI
from sim.messages import ControlCommand
from sim.scenario import load_scenario

G_MPS2 = 9.80665


def _aircraft(*overrides, name="autoland_uav"):
    sc = load_scenario(None, overrides=(f"aircraft={name}",) + overrides)
    return sc, JSBSimAircraft(aircraft=name, runway=sc.runway, rate_hz=sc.sim.rate_hz)


def _initial(**kw):
    base = dict(distance_m=600.0, altitude_m=60.0, lateral_offset_m=0.0, heading_error_deg=0.0, airspeed_mps=19.0)
    base.update(kw)
    return SimpleNamespace(**base)


CALM = SimpleNamespace(speed_mps=0.0, from_deg=0.0, gust_mps=0.0, gust_interval_s=8.0, turbulence="none")


@pytest.mark.parametrize("heading_deg", [0.0, 37.0, 270.0])
def test_runway_frame_round_trip_is_exact_to_a_millimetre(heading_deg):
    frame = RunwayFrame(lat_rad=math.radians(47.0), lon_rad=math.radians(8.0), elevation_m=400.0,
                        heading_rad=math.radians(heading_deg))
    for p in ([-2000.0, 35.0, -120.0], [0.0, 0.0, 0.0], [800.0, -12.0, -3.0]):
        lat, lon, h = frame.geodetic_from_runway(np.array(p))
        back = frame.runway_from_geodetic(lat_rad=lat, lon_rad=lon, h_m=h)
        assert np.allclose(back, p, atol=1e-3)


@pytest.mark.parametrize("heading_deg", [0.0, 90.0, 225.0])
def test_initial_state_is_where_the_scenario_puts_it_in_the_runway_frame(heading_deg):
    sc, ac = _aircraft(f"runway.heading_deg={heading_deg}")
    ac.reset(initial=_initial(lateral_offset_m=12.0), wind=CALM, flaps_norm=1.0, glide_slope_deg=6.0,
             throttle_norm=0.4, rng=np.random.default_rng(0))
    s = ac.state(tick=0, t_s=0.0)
    assert np.allclose(s.p_runway_m, [-600.0, 12.0, -60.0], atol=0.05)
    assert abs(s.alt_agl_m - 60.0) < 0.05
    assert abs(s.yaw_runway_rad) < 1e-6
    # The velocity points along the runway (x), down the glide path, whatever the runway's heading.
    assert s.v_runway_mps[0] > 15.0 and abs(s.v_runway_mps[1]) < 0.2
    assert np.allclose(s.R_body_to_runway @ s.R_body_to_runway.T, np.eye(3), atol=1e-9)


@pytest.mark.parametrize("name", ["autoland_uav", "c172p"])
def test_at_rest_the_gear_carries_the_weight(name):
    sc, ac = _aircraft(name=name)
    gear = ac.gear_positions_body_m
    rest_height_m = float(gear[:, 2].max())
    ac.reset(initial=_initial(distance_m=-50.0, altitude_m=rest_height_m, airspeed_mps=0.0), wind=CALM,
             flaps_norm=0.0, glide_slope_deg=0.0, throttle_norm=0.0, rng=np.random.default_rng(0))
    ac.apply(ControlCommand(t_s=0.0, elevator_norm=0.0, aileron_norm=0.0, rudder_norm=0.0, throttle_norm=0.0,
                            brake_norm=1.0))
    ac.step(5 * sc.sim.rate_hz)
    s = ac.state(tick=0, t_s=5.0)
    assert all(s.weight_on_wheels)
    assert not s.structure_contact
    assert sum(s.gear_force_body_N) == pytest.approx(s.mass_kg * G_MPS2, rel=0.02)
    assert s.groundspeed_mps < 0.05
    # At rest the accelerometer reads +1 g upwards (specific force along body -z).
    assert s.accel_body_mps2[2] == pytest.approx(-G_MPS2, rel=0.03)


def _hold_level(ac, *, airspeed_mps, seconds, rate_hz, throttle_norm=None):
    """Fly wings level holding height with elevator and airspeed with throttle; returns the states."""
    dt = 1.0 / 60.0
    n = rate_hz // 60
    pitch = PI(kp=0.05, ki=0.02, lo=-0.3, hi=0.3)
    elev = PI(kp=5.0, ki=3.0, lo=-1.0, hi=1.0)
    speed = PI(kp=0.08, ki=0.04, lo=0.0, hi=1.0, integral=0.0)
    speed.preset(output=0.5)
    s0 = ac.state(tick=0, t_s=0.0)
    pitch.preset(output=s0.pitch_rad)
    states = []
    for k in range(int(seconds * 60)):
        s = ac.state(tick=k * n, t_s=k * dt)
        theta_cmd = pitch.update(error=s.v_runway_mps[2] - 0.5 * (s.alt_agl_m - s0.alt_agl_m), dt_s=dt)
        e = -elev.update(error=theta_cmd - s.pitch_rad, dt_s=dt) + 0.15 * s.omega_body_radps[1]
        thr = throttle_norm if throttle_norm is not None else speed.update(error=airspeed_mps - s.airspeed_mps, dt_s=dt)
        ac.apply(ControlCommand(t_s=k * dt, elevator_norm=e, aileron_norm=-2.0 * s.roll_rad - 0.2 * s.omega_body_radps[0],
                                rudder_norm=0.3 * s.omega_body_radps[2], throttle_norm=thr))
        ac.step(n)
        states.append(s)
    return states


def test_uav_trims_in_level_cruise_at_the_angle_of_attack_the_lift_data_give():
    sc, ac = _aircraft("initial.airspeed_mps=25")
    ac.reset(initial=_initial(airspeed_mps=25.0, altitude_m=150.0), wind=CALM, flaps_norm=0.0, glide_slope_deg=0.0,
             throttle_norm=0.6, rng=np.random.default_rng(0))
    states = _hold_level(ac, airspeed_mps=25.0, seconds=40.0, rate_hz=sc.sim.rate_hz)
    last = states[-600:]  # the final 10 s: settled
    alts = np.array([s.alt_agl_m for s in last])
    speeds = np.array([s.airspeed_mps for s in last])
    assert np.ptp(alts) < 0.5 and abs(speeds.mean() - 25.0) < 0.3
    s = last[-1]
    # Beard & McLain: CL = CL0 + CL_alpha alpha with CL0 = 0.23, CL_alpha = 5.61 (thrust and elevator lift are small).
    rho = 1.225 * math.exp(-550.0 / 8500.0)  # ISA-like density at 550 m, within 1 %
    cl = s.mass_kg * G_MPS2 / (0.5 * rho * 25.0 ** 2 * 0.55)
    alpha_expected = (cl - 0.23) / 5.61
    assert math.degrees(abs(s.alpha_rad - alpha_expected)) < 0.8
    assert -1.0 < s.elevator_pos_rad / 0.5236 < 0.0   # trim elevator up, inside its travel
    assert 0.2 < s.throttle_norm < 0.95


@pytest.mark.parametrize("airspeed_mps, holds", [(18.0, True), (14.0, False)])
def test_clean_stall_speed_lies_between_14_and_18_mps(airspeed_mps, holds):
    """Clean CLmax 1.25 (aero_tables.py) gives Vs = sqrt(2 W / (rho S CLmax)) = 16.3 m/s at 550 m."""
    sc, ac = _aircraft()
    ac.reset(initial=_initial(airspeed_mps=22.0, altitude_m=150.0), wind=CALM, flaps_norm=0.0, glide_slope_deg=0.0,
             throttle_norm=0.5, rng=np.random.default_rng(0))
    states = _hold_level(ac, airspeed_mps=airspeed_mps, seconds=40.0, rate_hz=sc.sim.rate_hz)
    last = states[-600:]
    height_lost_m = 150.0 - min(s.alt_agl_m for s in last)
    reached = abs(np.mean([s.airspeed_mps for s in last]) - airspeed_mps) < 1.0
    assert (height_lost_m < 2.0 and reached) == holds


def test_power_off_glide_ratio_matches_the_drag_polar():
    """Glide at 18 m/s, motor off: L/D = 1/tan(gamma) must match CL/CD of the cited polar.

    CD = 0.043 (B&M CD0) + 0.010 (gear) + CL^2 / (pi e AR) with e = 0.9, AR = 15.2, plus elevator drag.
    """
    sc, ac = _aircraft()
    ac.reset(initial=_initial(airspeed_mps=18.0, altitude_m=400.0), wind=CALM, flaps_norm=0.0, glide_slope_deg=3.0,
             throttle_norm=0.0, rng=np.random.default_rng(0))
    dt, n = 1.0 / 60.0, sc.sim.rate_hz // 60
    pitch = PI(kp=-0.03, ki=-0.01, lo=-0.4, hi=0.3)   # airspeed above target -> pitch up
    elev = PI(kp=5.0, ki=3.0, lo=-1.0, hi=1.0)
    pitch.preset(output=ac.state(tick=0, t_s=0.0).pitch_rad)
    states = []
    for k in range(60 * 40):
        s = ac.state(tick=k * n, t_s=k * dt)
        theta_cmd = pitch.update(error=18.0 - s.airspeed_mps, dt_s=dt)
        e = -elev.update(error=theta_cmd - s.pitch_rad, dt_s=dt) + 0.15 * s.omega_body_radps[1]
        ac.apply(ControlCommand(t_s=k * dt, elevator_norm=e, aileron_norm=-2.0 * s.roll_rad, rudder_norm=0.0,
                                throttle_norm=0.0))
        ac.step(n)
        states.append(s)
    last = states[-900:]   # the final 15 s
    sink = np.mean([s.v_runway_mps[2] for s in last])
    ground = np.mean([s.groundspeed_mps for s in last])
    v = np.mean([s.airspeed_mps for s in last])
    assert abs(v - 18.0) < 0.3
    ld_measured = ground / sink
    print(f"glide ratio measured {ld_measured:.2f}")
    s = last[-1]
    rho = 1.225 * math.exp(-(400.0 + 300.0) / 8500.0)
    cl = s.mass_kg * G_MPS2 / (0.5 * rho * v ** 2 * 0.55)
    cd = 0.053 + cl ** 2 * 0.023202 + 0.0135 * abs(s.elevator_pos_rad)
    assert ld_measured == pytest.approx(cl / cd, rel=0.10)
    assert 9.0 < ld_measured < 16.0   # the clean Aerosonde polar's (L/D)max is 15.8 with CD0 = 0.043
