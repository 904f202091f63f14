"""The calibration's choice of chroma floors (vision/calibrate.py) and the committed file it wrote."""
import json

import numpy as np
import pytest

from vision.calibrate import CalibrationParams, differences, plateau_midpoint, recall_plateau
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
    ``python -m vision.calibrate --check``, renders and detects for three minutes: see vision/README.md)."""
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
