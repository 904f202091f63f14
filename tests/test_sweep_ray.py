"""The Ray backend: a real local Ray instance on 127.0.0.1 (2 CPUs, no dashboard) flies the same small
sweep as the local pool and fills the same table (wall times apart).  Short approaches as in test_sweep."""
import pandas as pd
import ray  # the test extra installs Ray: this test runs in CI, it is not skipped

from tests.test_sweep import _comparable, _sweep


def test_ray_backend_fills_the_same_table_as_the_local_pool(tmp_path):
    assert not ray.is_initialized()
    local, _, _ = _sweep(tmp_path / "local", report=False)
    on_ray, summary, _ = _sweep(tmp_path / "ray", backend="ray", report=False)
    assert not ray.is_initialized()   # the private instance was shut down
    assert summary["sweep"]["backend"] == "ray" and len(on_ray.table) == 4
    pd.testing.assert_frame_equal(_comparable(on_ray.table), _comparable(local.table))
    assert sorted(p.name for p in (tmp_path / "ray" / "runs").iterdir()) == ["00000", "00001", "00002", "00003"]
