"""Vision: the shared camera model, the marker layout, the colour-marker detector and the position fix."""
import sim  # noqa: F401  (importing sim pins the BLAS kernels before numpy loads: sim/blas.py)
from vision.detector import DetectionHint, PredictedMarker, detect_markers, detect_markers_paper
from vision.pose import PoseParams, estimate_pose

__all__ = ["detect_markers", "detect_markers_paper", "DetectionHint", "PredictedMarker", "estimate_pose",
           "PoseParams"]
