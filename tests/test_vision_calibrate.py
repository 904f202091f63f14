"""The calibration's choice of chroma floors and hue edges (vision/calibrate.py) and the committed file it wrote."""
import json

import numpy as np
import pytest

from vision.calibrate import (CalibrationParams, best_edge, differences, plateau_midpoint, recall_plateau,
                              widening_room)
from vision.detector import COLORS, DEFAULT_THRESHOLDS_PATH

GRID = (8, 12, 16, 20, 24, 28, 32, 36)


def test_the_plateau_is_the_run_within_the_tolerance_of_the_best_recall():
    recall = [0.50, 0.70, 0.80, 0.81, 0.80, 0.79, 0.60, 0.40]
    assert recall_plateau(recall, GRID, tolerance=0.02, smoothing=1) == {"plateau": [16, 28], "best_recall": 0.81}
    assert recall_plateau(recall, GRID, tolerance=0.0, smoothing=1)["plateau"] == [20, 20]


def test_the_plateau_is_the_run_around_the_smoothed_maximum_not_a_spike_beyond_a_dip():
    # raw maximum 0.95 at 28 is one image's luck; after the 3-step mean the best is 0.8 at 16, and 24
    # (0.783 smoothed) is within the tolerance but cut off from it by 20 (0.733)
    recall = [0.5, 0.8, 0.8, 0.8, 0.6, 0.95, 0.6, 0.6]
    pick = recall_plateau(recall, GRID, tolerance=0.02, smoothing=3)
    assert pick["plateau"] == [16, 16] and pick["best_recall"] == pytest.approx(0.8)


@pytest.mark.parametrize("kwargs", [dict(smoothing=2), dict(smoothing=0)])
def test_recall_plateau_rejects_an_even_or_empty_smoothing(kwargs):
    with pytest.raises(ValueError, match="odd smoothing"):
        recall_plateau([0.5] * len(GRID), GRID, tolerance=0.02, **kwargs)


def test_the_floor_is_the_middle_of_the_range_on_every_plateau():
    assert plateau_midpoint([[16, 48], [16, 36]]) == (26, True)
    assert plateau_midpoint([[32, 56], [56, 72]]) == (56, True)
    assert plateau_midpoint([[44, 52], [60, 68]]) == (56, False)      # disjoint: the middle of the gap


def test_the_committed_floors_are_the_plateau_midpoints_of_the_curves_recorded_beside_them():
    """The committed file is what the criterion gives on the detection curves it records (the full rerun,
    ``python -m vision.calibrate --check``, renders and detects for five minutes: see vision/README.md)."""
    data = json.loads(DEFAULT_THRESHOLDS_PATH.read_text(encoding="utf-8"))
    p = data["params"]
    grid = tuple(p["chroma_grid"])
    assert grid == CalibrationParams().chroma_grid
    for c in COLORS:
        curves = data["detection_curves"][c]
        assert set(curves) == {"synth", "render"} and all(len(v["found"]) == len(grid) for v in curves.values())
        plateaus = {src: recall_plateau(np.asarray(v["found"]) / v["required"], grid, tolerance=p["recall_tolerance"],
                                        smoothing=p["recall_smoothing"]) for src, v in curves.items()}
        floor, overlap = plateau_midpoint([pk["plateau"] for pk in plateaus.values()])
        b = data["blob"][c]
        assert overlap and (b["sat_min"], b["val_min"]) == (floor, 0)
        for src, pk in plateaus.items():
            assert b["detection"][src] == pk
            # the floor lies on every source's plateau, none of which is a single grid value
            assert pk["plateau"][0] <= b["sat_min"] <= pk["plateau"][1] and pk["plateau"][0] < pk["plateau"][1]


def test_differences_names_each_changed_threshold():
    data = json.loads(DEFAULT_THRESHOLDS_PATH.read_text(encoding="utf-8"))
    assert differences(data, data) == []
    other = json.loads(json.dumps(data))
    other["blob"]["blue"]["sat_min"] += 4
    other["paper"]["red"]["sat_lo"] = 0.5
    diff = differences(data, other)
    assert len(diff) == 2 and diff[0].startswith("blob blue sat_min:") and diff[1].startswith("paper red:")


def test_an_edge_moves_only_as_far_as_the_markers_it_gains_outweigh_the_false_detections():
    moves = [0, 4, 8, 12]
    # +8 markers for one false detection at 4; 8 gains one more marker and costs one more false detection
    assert best_edge(moves, [145, 153, 154, 154], [1, 2, 3, 3], false_weight=1.0) == 4
    # a marker is worth less than a false detection: the narrowest edge with the same net count wins
    assert best_edge(moves, [145, 146, 147, 147], [1, 2, 3, 3], false_weight=2.0) == 0
    assert best_edge(moves, [145, 145, 145, 145], [0, 0, 0, 0], false_weight=1.0) == 0
    with pytest.raises(ValueError, match="one found and one false count per move"):
        best_edge(moves, [1, 2], [0, 0], false_weight=1.0)


def test_an_edge_never_moves_past_the_middle_of_the_gap_to_its_neighbour():
    ranges = {"yellow": (29, 44), "blue": (145, 165), "green": (77, 109), "red": (248, 6)}
    room = widening_room(ranges)
    # gaps: red-yellow 7-28 (22 levels), yellow-green 45-76 (32), green-blue 110-144 (35), blue-red 166-247 (82)
    assert room["blue"] == {"hue_lo": 17, "hue_hi": 41}
    assert room["red"] == {"hue_lo": 41, "hue_hi": 11}
    assert room["yellow"] == {"hue_lo": 11, "hue_hi": 16}
    for c, (lo, hi) in ranges.items():        # moved to the limits, no two ranges share a level
        levels = {(lo - room[c]["hue_lo"] + k) % 256 for k in range((hi - lo) % 256 + room[c]["hue_lo"]
                                                                        + room[c]["hue_hi"] + 1)}
        for o, (olo, ohi) in ranges.items():
            if o != c:
                other = {(olo - room[o]["hue_lo"] + k) % 256 for k in range((ohi - olo) % 256 + room[o]["hue_lo"]
                                                                              + room[o]["hue_hi"] + 1)}
                assert not levels & other, (c, o)


def test_the_committed_hue_edges_are_the_best_edges_of_the_widening_curves_recorded_beside_them():
    data = json.loads(DEFAULT_THRESHOLDS_PATH.read_text(encoding="utf-8"))
    p = data["params"]
    assert tuple(p["hue_widen_levels"]) == CalibrationParams().hue_widen_levels
    room = widening_room({c: tuple(data["blob"][c]["pixel_hue"]) for c in COLORS})
    for c in COLORS:
        b = data["blob"][c]
        for k, side in enumerate(("hue_lo", "hue_hi")):
            t = data["hue_widening"][c][side]
            assert t["edge"][0] == b["pixel_hue"][k] and len(t["edge"]) == len(t["found"]) == len(t["false"]) >= 2
            moves = [((e - b["pixel_hue"][k]) * (1 if side == "hue_hi" else -1)) % 256 for e in t["edge"]]
            assert moves == sorted(set(moves)) and moves[-1] <= room[c][side]
            keep = best_edge(moves, t["found"], t["false"], false_weight=p["false_weight"])
            assert b[side] == t["edge"][moves.index(keep)]


def _marker_truth(*, color: str, x0: int, y0: int, mask: np.ndarray, visible: float = 1.0):
    from vision.render_eval import RenderTruth
    return RenderTruth(color=color, index=0, u_px=x0 + mask.shape[1] / 2, v_px=y0 + mask.shape[0] / 2,
                       bbox=(x0, y0, x0 + mask.shape[1], y0 + mask.shape[0]), mask=mask, visible_fraction=visible)


def test_difference_hue_is_the_paints_under_added_light_and_none_for_clipped_paint():
    """Step 3b: a blue disc (linear 0.02 / 0.05 / 0.35) on a gray floor (0.2) under red light added over both
    (+0.25 / 0.04 / 0.02, linear: pixels purple, past blue's calibrated range) has the difference hue of the same
    disc without the light, within two levels (the sRGB steps), in blue's committed difference range; a
    white-clipped disc (1.2 on 0.95) has no hue and gives no sample; a partly hidden marker gives none either."""
    import cv2

    from tests.photo_synth import linear_to_srgb
    from vision.calibrate import difference_hues
    from vision.detector import ColorThresholds, _hue_lut
    yy, xx = np.mgrid[0:41, 0:41]
    mask = (xx - 20) ** 2 + (yy - 20) ** 2 <= 18 ** 2
    hues = {}
    for name, floor, paint, light in (("plain", 0.2, (0.02, 0.05, 0.35), (0.0, 0.0, 0.0)),
                                      ("lit", 0.2, (0.02, 0.05, 0.35), (0.25, 0.04, 0.02)),
                                      ("clipped", 0.95, (1.2, 1.2, 1.2), (0.0, 0.0, 0.0))):
        lin = np.full((120, 160, 3), floor)
        lin[40:81, 60:101][mask] = paint
        img = np.rint(linear_to_srgb(np.clip(lin + np.array(light), 0.0, 1.0)) * 255.0).astype(np.uint8)
        if name == "lit":
            hsv = cv2.cvtColor(img[60:61, 80:81], cv2.COLOR_RGB2HSV_FULL)[0, 0]
            assert 187 <= hsv[0] <= 243, hsv               # purple: between blue's calibrated range and red's
        truths = [_marker_truth(color="blue", x0=60, y0=40, mask=mask)]
        hues[name] = difference_hues([(img, truths)], ring_px=3, min_px=20, min_relative_chroma=0.1)["blue"]
        hidden = [_marker_truth(color="blue", x0=60, y0=40, mask=mask, visible=0.7)]
        assert len(difference_hues([(img, hidden)], ring_px=3, min_px=20, min_relative_chroma=0.1)["blue"]) == 0
    assert len(hues["plain"]) == len(hues["lit"]) == 1 and len(hues["clipped"]) == 0, hues
    assert abs(hues["plain"][0] - hues["lit"][0]) <= 2, hues             # measured 167 and 166
    assert _hue_lut(ColorThresholds.load().difference["blue"])[int(hues["lit"][0])], hues


def test_the_committed_difference_ranges_are_disjoint_and_hold_each_paints_own_hue():
    """Step 3b's ranges (``difference_hue``) do not overlap, and each holds the hue of its colour's pixel range's
    middle (against a neutral ground a paint's difference keeps roughly its own hue)."""
    from vision.detector import ColorThresholds, _hue_lut
    th = ColorThresholds.load()
    owners = np.zeros(256, int)
    for c in COLORS:
        owners += _hue_lut(th.difference[c]) > 0
    assert owners.max() == 1
    data = json.loads(DEFAULT_THRESHOLDS_PATH.read_text(encoding="utf-8"))
    for c in COLORS:
        lo, hi = data["blob"][c]["pixel_hue"]
        middle = (lo + ((hi - lo) % 256) // 2) % 256
        assert _hue_lut(th.difference[c])[middle], (c, middle, th.difference[c])
        assert sum(data["blob"][c]["difference_markers"].values()) >= 100
