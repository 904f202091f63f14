"""Outcome classification on hand-made touchdown states."""
import pytest

from sim.outcome import LandingMonitor, Outcome, OutcomeLimits, Touchdown, classify, part23_limit_sink_mps


def _limits():
    return OutcomeLimits.for_run(aim_point_m=30.0, runway_length_m=250.0, runway_width_m=20.0, mass_kg=11.0,
                                 wing_area_m2=0.55)


def test_limits_follow_their_references():
    lim = _limits()
    assert lim.box_start_m == pytest.approx(6.0) and lim.box_end_m == pytest.approx(81.0)
    assert lim.lateral_m == pytest.approx(10.0 * 27.0 / 75.0)
    # W/S = 196 N/m^2 = 4.1 lb/ft^2 -> 4.4 * 4.1^0.25 = 6.2 ft/s, raised to the 7 ft/s floor.
    assert lim.limit_sink_mps == pytest.approx(7.0 * 0.3048)
    assert lim.crash_sink_mps == pytest.approx(1.2 * 7.0 * 0.3048)
    # A Cessna 172 (1043 kg on 16.2 m^2): 13.2 lb/ft^2 -> 8.4 ft/s.
    assert part23_limit_sink_mps(mass_kg=1043.0, wing_area_m2=16.2) == pytest.approx(4.4 * 13.15 ** 0.25 * 0.3048, rel=0.01)


def _monitor(*, x=40.0, y=0.5, sink=0.8, structure=False, off_surface=False):
    m = LandingMonitor(limits=_limits(), wheel_half_track_m=0.35)
    m.touchdown = Touchdown(x_m=x, y_m=y, sink_rate_mps=sink, airspeed_mps=15.0, pitch_deg=4.0, roll_deg=0.0,
                            time_s=40.0)
    m.structure_contact = structure
    m.left_paved_surface = off_surface
    return m


@pytest.mark.parametrize("kw, ended_by, expected", [
    ({}, "stopped", Outcome.LANDED),
    ({"sink": 2.3}, "stopped", Outcome.HARD_LANDING),
    ({"sink": 2.7}, "stopped", Outcome.CRASHED),
    ({"structure": True}, "stopped", Outcome.CRASHED),
    ({"x": 3.0}, "stopped", Outcome.SHORT),
    ({"x": 95.0}, "stopped", Outcome.LONG),
    ({"y": 4.0}, "stopped", Outcome.EXCURSION),
    ({"off_surface": True}, "stopped", Outcome.EXCURSION),
    ({}, "aborted", Outcome.ABORTED),
])
def test_classification(kw, ended_by, expected):
    assert classify(monitor=_monitor(**kw), ended_by=ended_by) is expected


def test_no_touchdown():
    m = LandingMonitor(limits=_limits(), wheel_half_track_m=0.35)
    assert classify(monitor=m, ended_by="go_around") is Outcome.GO_AROUND
    assert classify(monitor=m, ended_by="timeout") is Outcome.TIMEOUT


def test_touch_and_go_is_a_go_around_unless_hard():
    assert classify(monitor=_monitor(), ended_by="go_around") is Outcome.GO_AROUND
    assert classify(monitor=_monitor(sink=2.3), ended_by="go_around") is Outcome.HARD_LANDING
    assert classify(monitor=_monitor(structure=True), ended_by="go_around") is Outcome.CRASHED
