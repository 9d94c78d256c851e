"""Kinematics: rotations and quaternions, stacked products, the marker low-pass, the vertical
in each sensor frame, knee-centre geometry, RMSE (paper sections 2.1, 3.3, eq. 4)."""

from analysis.exports import lazy_exports

__exports__ = {
    "PAPER_LOWPASS_HZ": "filtering",
    "PairedSegments": "segments",
    "RMSE": "metrics",
    "SegmentGeometry": "geometry",
    "Vertical": "vertical",
    "body_angular_velocity": "rotations",
    "butter_zero_phase_sos": "filtering",
    "circular_median_deg": "rotations",
    "fill_gaps": "filtering",
    "filter_markers": "filtering",
    "frame_alignment": "rotations",
    "geometry_from_accelerometers": "geometry",
    "geometry_from_poses": "geometry",
    "legs_vertical": "vertical",
    "lowpass_runs": "filtering",
    "matrix_to_quat_wxyz": "rotations",
    "quat_wxyz_to_matrix": "rotations",
    "rmse": "metrics",
    "skew": "rotations",
    "straight_leg_angle": "geometry",
    "triad_frame": "rotations",
    "upright_mask": "vertical",
    "vertical_from_accelerometers": "vertical",
    "vertical_from_orientations": "vertical",
    "wrap_deg": "rotations",
}
__all__ = sorted(__exports__)
__getattr__, __dir__ = lazy_exports(__name__, __exports__)
