"""analysis/evaluate.py without the real data: the robustness hooks' contract (the real-data
results are tests/test_realdata_motion.py's and tests/test_realdata_other_triads.py's)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from analysis.evaluate import evaluate_leg_trial


def test_the_imu_transform_applies_to_the_imu_path_only(tmp_path):
    # (markers_transform applies to both paths: the single-cycle crops of
    # tests/test_realdata_single_cycles.py)
    row = SimpleNamespace(folder="f", trial="t", leg="r", thigh="a b c", shank="d e f")
    with pytest.raises(ValueError, match="IMU path only"):
        evaluate_leg_trial(tmp_path, row, "markers", imu_transform=lambda s, k: s)
