"""The committed colour thresholds are what the calibration script gives with today's detector features.

Any change to the features (``vision.detector.color_features``), the renderer or the generator moves the
sampled pixels; the thresholds must then be recalibrated (``python -m vision.calibrate``) and committed, or
the detector runs on thresholds that no documented procedure produced.  About 2 minutes on 2 cores.
"""
import json

from vision.calibrate import CalibrationParams, run
from vision.detector import DEFAULT_THRESHOLDS_PATH

THRESHOLD_KEYS = {"blob": ("hue_lo", "hue_hi", "sat_min", "val_min"),
                  "paper": ("hue_lo_deg", "hue_hi_deg", "sat_lo", "sat_hi", "val_lo", "val_hi")}


def test_calibration_script_reproduces_the_committed_thresholds(tmp_path):
    committed = json.loads(DEFAULT_THRESHOLDS_PATH.read_text(encoding="utf-8"))
    fresh = run(CalibrationParams(), tmp_path / "thresholds.json")
    for pipeline, keys in THRESHOLD_KEYS.items():
        for color, values in committed[pipeline].items():
            got = {k: fresh[pipeline][color][k] for k in keys}
            want = {k: values[k] for k in keys}
            assert got == want, (f"{pipeline} {color}: python -m vision.calibrate gives {got}, the committed "
                                 f"vision/color_thresholds.json has {want}; rerun it and commit the file")
