"""The aircraft adapter: JSBSim models as data, and the one module that speaks JSBSim property strings."""
from sim.blas import pin_openblas_kernels

pin_openblas_kernels()   # before numpy loads: the same BLAS kernels on every x86-64 CPU (sim/blas.py)
