"""Guidance: the autoland phase state machine, its control laws and the navigation filter."""
import sim  # noqa: F401  (importing sim pins the BLAS kernels before numpy loads: sim/blas.py)
