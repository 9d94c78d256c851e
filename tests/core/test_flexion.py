"""analysis.core.flexion.knee_flexion end to end: the bookkeeping of the applied sign
(``sign_factor``) and of the evidence (the steps have their own tests: tests/core/axis/test_pca.py,
tests/core/sign/test_decide.py)."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.core.axis.pca import flexion_from_axes, pca_axes
from analysis.core.flexion import knee_flexion
from analysis.core.kinematics.geometry import geometry_from_poses
from analysis.core.kinematics.rotations import matrix_to_quat_wxyz
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.sign.decide import PRECEDENCE
from tests.synthetic import make_leg


@pytest.mark.parametrize("frame", ["A", "B"])
def test_sign_factor_and_evidence_bookkeeping(frame):
    h = make_leg("tug", "anterior-thigh", seed=5)
    geom = geometry_from_poses(h["d_g_a"], h["p_a"], h["d_g_b"], h["p_b"])
    q_a, q_b = matrix_to_quat_wxyz(h["d_g_a"]), matrix_to_quat_wxyz(h["d_g_b"])
    res = knee_flexion(
        PairedSegments.from_quaternions(
            q_a, q_b, h["gyro_a"], h["gyro_b"], geometry=geom, rate_hz=h["rate_hz"]
        ),
        frame=frame,
    )
    assert np.corrcoef(res.flexion_deg, h["theta_deg"])[0, 1] > 0.99
    # evidence in precedence order, votes relative to the PCA sign; the output is
    # sign_factor times the PCA-signed angle
    assert [e.rule for e in res.sign_evidence] == list(PRECEDENCE)
    ax = pca_axes(h["d_g_a"], h["d_g_b"], h["gyro_a"], h["gyro_b"], frame)
    pca_theta, _, _ = flexion_from_axes(h["d_g_a"], h["d_g_b"], ax.axis_a, ax.axis_b)
    np.testing.assert_allclose(res.flexion_deg, res.sign_factor * pca_theta, atol=1e-9)
    np.testing.assert_allclose(res.axis_B, res.sign_factor * ax.axis_b, atol=1e-12)
    assert res.sign_factor == next(e.vote for e in res.sign_evidence if e.decisive)
    # without a sample rate the gait rules are left out; with neither rate nor geometry only
    # the PCA sign is left, flagged
    no_rate = knee_flexion(
        PairedSegments.from_quaternions(q_a, q_b, h["gyro_a"], h["gyro_b"], geometry=geom),
        frame=frame,
    )
    assert [e.rule for e in no_rate.sign_evidence] == ["progression", "straight-leg"]
    bare = knee_flexion(
        PairedSegments.from_quaternions(q_a, q_b, h["gyro_a"], h["gyro_b"]), frame=frame
    )
    assert bare.sign_rule == "none" and not bare.sign_confident and not bare.sign_evidence
