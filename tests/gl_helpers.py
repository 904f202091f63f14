"""Shared helpers of the OpenGL fallback and bad-install tests (not a test module)."""
from __future__ import annotations

import os
from pathlib import Path


def broken_library_path(tmp_path: Path, *names: str) -> dict[str, str]:
    """``LD_LIBRARY_PATH`` (to merge into a child's environment) with a folder first on it that holds, under each of
    ``names``, a file that starts like an ELF shared object but is not one: a truncated install of that library,
    which the dynamic loader finds before the system's and fails to load."""
    libdir = tmp_path / "lib"
    libdir.mkdir(exist_ok=True)
    for name in names:
        (libdir / name).write_bytes(b"\x7fELF truncated")
    return {"LD_LIBRARY_PATH": f"{libdir}:{os.environ.get('LD_LIBRARY_PATH', '')}"}
