"""A sweep worker's renderer: built once, reused across runs, and a reused renderer draws what a fresh one draws."""
import numpy as np

from sim.camera.approach import approach_state
from sim.camera.pool import RendererPool
from sim.camera.renderer import CameraRenderer
from tests.camera_helpers import scenario_with


def test_pool_reuses_one_renderer_and_frames_equal_a_fresh_renderers():
    # 160x120 and noise: the check is equality of images, not what they show.
    sc = scenario_with('imaging.conditions=["noise"]', width=160, height=120)
    state = approach_state(sc, distance_m=80.0)
    pool = RendererPool()
    try:
        first = pool.get(sc, rng=np.random.default_rng(1)).render(state).image_rgb
        again = pool.get(sc, rng=np.random.default_rng(2)).render(state).image_rgb   # another run, reused
        assert pool.built == 1
        with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(2)) as fresh:
            assert np.array_equal(again, fresh.render(state).image_rgb)
        assert not np.array_equal(first, again)      # the noise follows each run's own generator
        other = scenario_with('imaging.conditions=["noise"]', "runway.width_m=30", width=160, height=120)
        pool.get(other, rng=np.random.default_rng(3))
        assert pool.built == 2                        # another scene: rebuilt
    finally:
        pool.close()
