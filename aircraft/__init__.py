"""The aircraft adapter: JSBSim models as data, and the one module that speaks JSBSim property strings."""
import sim  # noqa: F401  (importing sim pins the BLAS kernels before numpy loads: sim/blas.py)
