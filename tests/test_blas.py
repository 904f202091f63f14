"""The BLAS kernel pin (sim/blas.py): set before numpy loads, left alone where the caller chose."""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _coretype_seen(*, code: str, env_extra: dict[str, str] | None = None) -> str:
    """What OPENBLAS_CORETYPE a fresh interpreter running ``code`` ends with (its last printed line)."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    env.update(env_extra or {})
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=120, check=True)
    return out.stdout.strip().splitlines()[-1]


def test_importing_a_project_package_first_pins_the_kernels():
    from sim import blas
    if not set(blas.NEEDED_CPU_FLAGS) <= blas._cpu_flags():
        return                                        # no AVX2 + FMA here: nothing to pin (the module's rule)
    for package in ("sim", "aircraft", "guidance", "vision"):
        code = f"import {package}, os, numpy; print(os.environ.get('OPENBLAS_CORETYPE'))"
        assert _coretype_seen(code=code) == blas.OPENBLAS_CORETYPE, package


def test_the_pin_leaves_a_chosen_coretype_and_a_loaded_numpy_alone():
    code = "import sim, os; print(os.environ.get('OPENBLAS_CORETYPE'))"
    assert _coretype_seen(code=code, env_extra={"OPENBLAS_CORETYPE": "Zen"}) == "Zen"
    code = ("import numpy, os; from sim.blas import pin_openblas_kernels; print(pin_openblas_kernels()); "
            "print(os.environ.get('OPENBLAS_CORETYPE'))")
    assert _coretype_seen(code=code) == "None"        # numpy loaded first: too late, nothing set
