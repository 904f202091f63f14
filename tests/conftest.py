import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import sim  # noqa: E402,F401  (before the tests load numpy: importing sim pins the BLAS kernels, sim/blas.py)
