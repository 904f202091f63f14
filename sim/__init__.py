"""The simulation: scenarios, the loop on one clock, the camera, outcomes, logs, sweeps and the CLI."""
from sim.blas import pin_openblas_kernels

pin_openblas_kernels()   # before anything loads numpy: one set of BLAS kernels on every x86-64 CPU (sim/blas.py)
