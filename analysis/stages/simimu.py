"""Stage 02, simulated IMUs from the marker triads (section 3.3): sanity figures of the
simulated against the measured angular speed after synchronisation.
"""

from __future__ import annotations

import numpy as np

from analysis.ingest.store import IngestedTrial
from analysis.stages.common import triad_imu

__all__ = ["simimu_vs_gyro"]


# ------------------------------------------------------------------------------ simIMU sanity
def simimu_vs_gyro(tr: IngestedTrial, params: dict) -> dict:
    """Sanity figures: simulated vs measured angular speed after synchronisation (section 3.3).

    |omega| of each triad (100 Hz) against |gyro| of its Opal sensor interpolated onto the
    Vicon frames: Pearson r and RMS difference (deg/s). NaN when the IMU data are missing.
    """
    out = {"subject": tr.subject, "trial": int(tr.trial), "included": bool(tr.included)}
    for seg, key in (("thigh", "thigh_triad"), ("shank", "shank_triad")):
        sim = np.linalg.norm(triad_imu(tr, params[key]).gyro_rad_s, axis=1)
        if seg in tr.imu:
            g = tr.imu[seg]
            meas = np.interp(
                tr.time_s,
                g["time_s"],
                np.linalg.norm(g["gyro_rad_s"], axis=1),
                left=np.nan,
                right=np.nan,
            )
        else:
            meas = np.full(sim.shape, np.nan)
        ok = np.isfinite(sim) & np.isfinite(meas)
        out[f"{seg}_r"] = float(np.corrcoef(sim[ok], meas[ok])[0, 1]) if ok.sum() > 10 else np.nan
        out[f"{seg}_rms_diff_deg_s"] = (
            float(np.degrees(np.sqrt(np.mean((sim[ok] - meas[ok]) ** 2)))) if ok.any() else np.nan
        )
    return out
