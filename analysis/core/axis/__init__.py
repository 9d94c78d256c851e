"""Knee-axis estimators: PCA of the relative angular velocity (the paper's method, eqs. 1-3),
Seel's and Olsson's estimators, and the streaming axis (sections 2.2-2.3, 5)."""

from analysis.exports import lazy_exports

__exports__ = {
    "AxisEstimate": "pca",
    "OlssonResult": "olsson",
    "OlssonSettings": "olsson",
    "OnlineAxis": "online",
    "OnlineResult": "online",
    "PcaAxes": "pca",
    "PcaThresholds": "pca",
    "SeelResult": "seel",
    "SeelSettings": "seel",
    "align_axis_sign": "pca",
    "estimate_axis": "pca",
    "flexion_angle_zxy": "pca",
    "flexion_from_axes": "pca",
    "olsson_axis": "olsson",
    "pca_axes": "pca",
    "relative_angular_velocity": "pca",
    "relative_segment_orientation": "pca",
    "seel_axis": "seel",
    "segment_frame": "pca",
    "specific_force_from_poses": "olsson",
}
__all__ = sorted(__exports__)
__getattr__, __dir__ = lazy_exports(__name__, __exports__)
