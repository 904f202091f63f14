"""The step log: typed columns, parts of part_rows rows, read back by pandas as one table."""
import numpy as np
import pandas as pd
import pytest

from sim.steplog import StepLog


def test_step_log_round_trip_keeps_types_values_and_parts(tmp_path):
    log = StepLog(tmp_path / "steps", part_rows=4)
    for k in range(10):
        log.append({"tick": 2 * k, "t_s": k / 60, "phase": "flare" if k % 3 else "approach",
                    "weight_on_wheels": k > 6, "x_m": -100.0 + 0.5 * k})
    log.close()
    assert sorted(p.name for p in (tmp_path / "steps").iterdir()) == [f"part-0000{i}.parquet" for i in range(3)]
    df = pd.read_parquet(tmp_path / "steps")
    assert log.rows_written == len(df) == 10
    assert df["tick"].dtype == np.int64 and df["weight_on_wheels"].dtype == bool and df["x_m"].dtype == float
    assert df["tick"].tolist() == [2 * k for k in range(10)]
    assert df["phase"].tolist()[:4] == ["approach", "flare", "flare", "approach"]
    assert df["weight_on_wheels"].sum() == 3 and df["x_m"].iloc[-1] == -95.5


def test_step_log_row_with_other_columns_is_refused(tmp_path):
    log = StepLog(tmp_path / "steps")
    log.append({"tick": 0, "x_m": 1.0})
    with pytest.raises(ValueError, match="first row's columns"):
        log.append({"tick": 2})
    with pytest.raises(ValueError, match="in its order"):
        log.append({"x_m": 1.0, "tick": 2})
