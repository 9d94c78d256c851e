"""The method and its building blocks: pure functions on NumPy arrays (paper sections 2,
3.3-3.4).

The functions a script uses, imported on first use (``analysis/exports.py``)::

    from analysis.core import MethodOptions, flexion_from_triads, flexion_from_imus

    est = flexion_from_imus(thigh, shank, MethodOptions(axis="seel", datum="static",
                                                       static=(0.0, 2.0)))

or the method on two sensors' arrays, one record of what travels together::

    from analysis.core import PairedSegments, knee_flexion

    res = knee_flexion(PairedSegments.from_quaternions(q_thigh, q_shank, w_thigh, w_shank,
                                                       rate_hz=100.0))

Sub-packages by job, lowest layer first: ``kinematics``, ``axis``, ``sensors`` and ``motion``,
``sign`` and ``datum``; this package's own modules (``flexion``, ``estimate``, ``options``,
``daylong``, ``circumferential``) use them all (docs/architecture.md)."""

from analysis.exports import lazy_exports

__exports__ = {
    "DatumResult": "datum.resolve",
    "AXIS_ESTIMATORS": "estimate",
    "DayFlexion": "daylong",
    "FlexionResult": "flexion",
    "FlexionThresholds": "flexion",
    "ImuFlexion": "estimate",
    "ImuSeries": "sensors.imu",
    "MethodOptions": "options",
    "MotionTimeline": "motion.classify",
    "PairedSegments": "kinematics.segments",
    "PcaAxes": "axis.pca",
    "StaticRecording": "options",
    "TriadFlexion": "estimate",
    "circumferential_angle_deg": "circumferential",
    "classify_motion": "motion.classify",
    "flexion_angle_zxy": "axis.pca",
    "flexion_from_pieces": "daylong",
    "flexion_from_imus": "estimate",
    "flexion_from_triads": "estimate",
    "knee_flexion": "flexion",
    "olsson_axis": "axis.olsson",
    "pair_imu_clocks": "estimate",
    "pca_axes": "axis.pca",
    "relative_angular_velocity": "axis.pca",
    "rmse": "kinematics.metrics",
    "seel_axis": "axis.seel",
    "simulated_imu": "sensors.simimu",
    "trial_circumferential": "circumferential",
}
__all__ = sorted(__exports__)
__getattr__, __dir__ = lazy_exports(__name__, __exports__)
