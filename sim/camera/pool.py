"""One camera renderer kept across runs (a sweep worker's), rebuilt only when the scene changes."""
from __future__ import annotations

import numpy as np

from sim.camera.renderer import CameraRenderer


class RendererPool:
    """Holds at most one renderer: building a renderer (scene, textures, OpenGL context) costs far more
    than a frame, so a worker that flies many runs of the same scene builds it once."""

    def __init__(self) -> None:
        self._renderer: CameraRenderer | None = None
        self.built = 0

    def get(self, scenario, *, rng: np.random.Generator) -> CameraRenderer:
        """A renderer for ``scenario``'s camera, imaging and runway, bound to this run's ``rng``."""
        if self._renderer is None or not self._renderer.serves(scenario):
            self.close()
            self._renderer = CameraRenderer.from_scenario(scenario, rng=rng)
            self.built += 1
        else:
            self._renderer.rebind(rng)
        return self._renderer

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
