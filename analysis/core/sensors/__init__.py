"""Sensors: the IMU record every reader returns, simulated IMUs from marker triads, clock
pairing, a file's own orientation and handedness checked against its signals, orientation
from raw signals (sections 3.2-3.3)."""

from analysis.exports import lazy_exports

__exports__ = {
    "FrameCheck": "onboard",
    "HandednessCheck": "handedness",
    "ImuSeries": "imu",
    "OnboardCheck": "onboard",
    "OrientationEstimate": "orientation",
    "SimulatedIMU": "simimu",
    "XcorrSettings": "sync",
    "check_frame": "onboard",
    "check_handedness": "handedness",
    "check_onboard": "onboard",
    "estimate_orientations": "orientation",
    "gyro_from_orientation": "imu",
    "resample_linear": "sync",
    "simulated_imu": "simimu",
    "trigger_offset": "sync",
    "xcorr_offset": "sync",
}
__all__ = sorted(__exports__)
__getattr__, __dir__ = lazy_exports(__name__, __exports__)
