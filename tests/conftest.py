import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from sim.blas import pin_openblas_kernels  # noqa: E402

pin_openblas_kernels()   # before the tests load numpy: the kernels the committed references were flown with
