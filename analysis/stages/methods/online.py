"""Stage 10, the online axis (section 4.3's "filter-based estimator ... estimated over time").

The online axis (:class:`analysis.core.axis.online.OnlineAxis`) against the batch axis of the same
samples: convergence time and the angle's zero-mean RMSE (:func:`online_trial`), on the cohort's
measured IMUs, the public walking trial's triads (:func:`realdata_online`) and an exact synthetic
hinge (:func:`synthetic_gait_online`); the figure's example series (:func:`online_example`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.axis.online import OnlineAxis, convergence_time_s, forgetting_factor
from analysis.core.estimate import flexion_from_imus, flexion_from_triads
from analysis.core.kinematics.filtering import PAPER_LOWPASS_HZ
from analysis.core.kinematics.metrics import rmse
from analysis.core.options import MethodOptions
from analysis.ingest.store import read_ingested
from analysis.layout import ingest_path
from analysis.stages.methods.trials import raw_imu

__all__ = [
    "ONLINE_TAU_S",
    "online_compare",
    "online_trial",
    "online_triads",
    "realdata_online",
    "synthetic_gait_online",
    "online_example_trial",
    "online_example",
    "pick_example",
]

#: time constant of the online estimator's forgetting factor in the stage (s)
ONLINE_TAU_S = 30.0


def online_compare(
    quats: tuple[np.ndarray, np.ndarray],
    gyros: tuple[np.ndarray, np.ndarray],
    time_s: np.ndarray,
    rate_hz: float,
    batch,
    tau_s: float = ONLINE_TAU_S,
    tol_deg: float = 2.0,
) -> dict:
    """The online axis (:class:`OnlineAxis`) on the samples of one batch estimate.

    Forgetting factor 1 and ``exp(-1/(tau_s rate))``; returns for each the convergence time (s)
    to within ``tol_deg`` of the batch axis (frame B; None if never), the zero-mean RMSE (deg)
    of the online angle against the batch angle over the converged samples, and the final
    axis difference (deg). Inputs: ``quats`` sensor -> global (thigh, shank) and ``gyros``
    body-frame gyroscopes of both sensors on ``time_s`` (s), and the ``batch`` result
    (:class:`analysis.core.flexion.FlexionResult`: its flexion, deg, and frame-B axis).
    """
    (q_a, q_b), (gyro_a, gyro_b) = quats, gyros
    batch_flexion_deg, batch_axis_b = batch.flexion_deg, batch.axis_B
    out = {}
    for name, lam in (("lam1", 1.0), ("tau", forgetting_factor(tau_s, rate_hz))):
        o = OnlineAxis(lam, sign_reference_B=batch_axis_b)
        r = o.update(q_a, q_b, gyro_a, gyro_b, time_s)
        out[f"converge_{name}_s"] = convergence_time_s(time_s, r.axis_B, batch_axis_b, tol_deg)
        out[f"rmse0_online_{name}_deg"] = rmse(batch_flexion_deg, r.flexion_deg).zero_mean
        last = o.current_axes()[1]  # after the last sample
        out[f"final_axis_diff_{name}_deg"] = float(
            np.degrees(np.arccos(np.clip(abs(float(last @ batch_axis_b)), 0.0, 1.0)))
        )
        out[f"converged_{name}"] = r.converged_at_s is not None
    out["duration_s"] = float(time_s[-1] - time_s[0])
    return out


def online_trial(est, tau_s: float = ONLINE_TAU_S, tol_deg: float = 2.0) -> dict:
    """:func:`online_compare` on the samples of a measured-IMU batch estimate (``ImuFlexion``)."""
    quats = (est.thigh.quat_wxyz, est.shank.quat_wxyz)
    gyros = (est.thigh.gyro_rad_s, est.shank.gyro_rad_s)
    return online_compare(quats, gyros, est.time_s, est.rate_hz, est.result, tau_s, tol_deg)


def online_triads(est, rate_hz: float, tau_s: float = ONLINE_TAU_S, tol_deg: float = 2.0) -> dict:
    """:func:`online_compare` on the simulated IMUs of a triad batch estimate (``TriadFlexion``;
    frames with a missing marker carry no weight)."""
    t = np.arange(est.thigh.quat_wxyz.shape[0]) / float(rate_hz)
    quats = (est.thigh.quat_wxyz, est.shank.quat_wxyz)
    gyros = (est.thigh.gyro_rad_s, est.shank.gyro_rad_s)
    return online_compare(quats, gyros, t, rate_hz, est.result, tau_s, tol_deg)


def realdata_online(realdata_dir: str | Path, tau_s: float = ONLINE_TAU_S) -> pd.DataFrame:
    """Online vs batch axis on the public walking trial (``opensim-moco-walk``, marker triads
    as simulated IMUs, both legs; README of ``../shared/realdata``); empty when absent."""
    from analysis.ingest.trial import ingest_markers
    from analysis.io.markers import read_markers

    path = Path(realdata_dir) / "opensim-moco-walk" / "markers_walk.trc"
    if not path.is_file():
        return pd.DataFrame()
    md = read_markers(path)
    pts, _ = ingest_markers(md, {"lowpass_hz": PAPER_LOWPASS_HZ, "gap_fill_max_frames": 10})
    rows = []
    for leg, thigh, shank in (("R", "R.TH", "R.SH"), ("L", "L.TH", "L.SH")):
        tri = [
            [pts[:, md.label_index(f"{seg}{i}"), :] for i in (1, 2, 3)] for seg in (thigh, shank)
        ]
        est = flexion_from_triads(tri[0], tri[1], float(md.rate_hz), where=str(path))
        rows.append({"data": "realdata walk", "leg": leg, **online_triads(est, md.rate_hz, tau_s)})
    return pd.DataFrame(rows)


def synthetic_gait_online(
    seed: int = 7, duration_s: float = 60.0, tau_s: float = ONLINE_TAU_S
) -> dict:
    """Online vs batch axis on the exact synthetic hinge's gait-like motion
    (:func:`analysis.cohort.hinge.hinge_trial`, 100 Hz, 0.5 deg/s gyroscope noise)."""
    from analysis.cohort.hinge import hinge_trial
    from analysis.core.flexion import knee_flexion

    h = hinge_trial(
        seed=seed, duration_s=duration_s, rate_hz=100.0, gyro_noise_rad_s=np.deg2rad(0.5)
    )
    res = knee_flexion(h.segments())
    quats, gyros = (h.q_thigh_wxyz, h.q_shank_wxyz), (h.gyro_thigh_rad_s, h.gyro_shank_rad_s)
    out = online_compare(quats, gyros, h.t_s, 100.0, res, tau_s)
    return {"data": "synthetic gait hinge", "leg": "", **out}


def online_example_trial(
    manifest: pd.DataFrame, build_dir: str | Path, params: dict, trial: int, orientation: str
) -> dict:
    """:func:`online_example` for one trial's measured IMU (PCA axis, ``orientation``), with a
    ``label``; empty when the trial has no IMU estimate."""
    tr = read_ingested(ingest_path(build_dir, params["subject"], trial))
    raw = raw_imu(manifest, tr, params) if tr.imu else None
    if raw is None:
        return {}
    est = flexion_from_imus(
        raw["thigh"],
        raw["shank"],
        MethodOptions(frame=params["frame"], orientation=orientation),
        span_s=(tr.start_s, tr.end_s),
        where=f"{tr.subject} trial {tr.trial}",
    )
    return {**online_example(est), "label": f"{tr.subject} trial {tr.trial}, {orientation}"}


def online_example(est, tau_s: float = ONLINE_TAU_S) -> dict:
    """Series for panel (c) of :func:`figure_methods`: the angle (deg) between the online and
    the batch frame-B axis at every sample of a measured-IMU batch estimate."""
    out = {"time_s": est.time_s - est.time_s[0]}
    ref = est.result.axis_B
    for name, lam in (("lam1", 1.0), ("tau", forgetting_factor(tau_s, est.rate_hz))):
        r = OnlineAxis(lam, sign_reference_B=ref).update(
            est.thigh.quat_wxyz, est.shank.quat_wxyz, est.thigh.gyro_rad_s, est.shank.gyro_rad_s
        )
        out[f"{name}_deg"] = np.degrees(np.arccos(np.clip(np.abs(r.axis_B @ ref), 0.0, 1.0)))
    return out


def pick_example(online: pd.DataFrame, subject: str, trial: int) -> tuple[str, int] | None:
    """The online figure's trial: ``(subject, trial)`` when it has an online result, else the
    trial whose convergence time (lam = 1) is nearest the median; None without any."""
    if online.empty:
        return None
    sel = online[(online.subject == subject) & (online.trial == int(trial))]
    if len(sel):
        return subject, int(trial)
    c = online.converge_lam1_s.astype(float)
    if c.notna().any():
        i = (c - c.median()).abs().idxmin()
    else:
        i = online.index[0]
    return str(online.loc[i, "subject"]), int(online.loc[i, "trial"])
