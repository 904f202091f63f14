"""Guidance: the autoland phase state machine, its control laws and the navigation filter."""
from sim.blas import pin_openblas_kernels

pin_openblas_kernels()   # before numpy loads: the same BLAS kernels on every x86-64 CPU (sim/blas.py)
