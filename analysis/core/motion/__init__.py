"""Motion classes from sign-free signals: standing, sitting, walking, running, sit-to-stand,
squat, jump, turn (docs/motion.md)."""

from analysis.exports import lazy_exports

__exports__ = {
    "LABELS": "classify",
    "MotionInputs": "features",
    "MotionTimeline": "classify",
    "classify_motion": "classify",
    "classify_motion_decimated": "decimate",
    "inclination_deg": "features",
    "motion_inputs_from_orientations": "classify",
    "segment_long_axes": "features",
}
__all__ = sorted(__exports__)
__getattr__, __dir__ = lazy_exports(__name__, __exports__)
