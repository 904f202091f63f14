"""Vision: the shared camera model, the marker layout, the colour-marker detector and the position fix."""
from sim.blas import pin_openblas_kernels

pin_openblas_kernels()   # before numpy loads: the same BLAS kernels on every x86-64 CPU (sim/blas.py)
from vision.detector import DetectionHint, PredictedMarker, detect_markers, detect_markers_paper  # noqa: E402
from vision.pose import PoseParams, estimate_pose  # noqa: E402

__all__ = ["detect_markers", "detect_markers_paper", "DetectionHint", "PredictedMarker", "estimate_pose",
           "PoseParams"]
