"""Anthropometry of the synthetic subjects (paper sec. 3.1).

Stature by sex, segment lengths as fractions of stature with individual variation
(Winter 2009; de Leva 1996), mid-thigh width from circumference and BMI (ANSUR II), pelvis
width/depth (Harrington et al. 2007). All lengths in metres. Sources are cited next to
each knob in ``params/cohort_world.yaml``.
"""

from __future__ import annotations

import numpy as np

from analysis.errors import InputError

__all__ = ["draw_anthropometry", "hip_centre_in_pelvis"]


def _by_sex(table: dict, sex: str, name: str) -> float:
    try:
        return float(table[sex])
    except KeyError as exc:
        raise InputError(
            f"params/cohort_world.yaml:anthropometry.{name}", f"no value for sex {sex!r}"
        ) from exc


def draw_anthropometry(sex: str, rng: np.random.Generator, p: dict) -> dict[str, float]:
    """Draw one subject's body dimensions (m, kg) from the ``anthropometry`` knobs.

    Returns a dict with height_m, mass_kg, thigh_length_m (hip centre -> knee centre),
    shank_length_m (knee centre -> ankle centre), thigh_width_m (mid-thigh diameter),
    shank_radius_m (bone axis -> tibial skin), pelvis_width_m (inter-ASIS), pelvis_depth_m
    (mid-ASIS -> mid-PSIS), knee_width_m, ankle_width_m, foot_length_m, ankle_height_m.
    Paper sec. 3.1 (participants) and 3.4 (thigh width-to-length ratio).
    """
    a = p["anthropometry"]
    h = rng.normal(
        _by_sex(a["height_mean_m"], sex, "height_mean_m"),
        _by_sex(a["height_sd_m"], sex, "height_sd_m"),
    )
    bmi = rng.normal(_by_sex(a["bmi_mean"], sex, "bmi_mean"), _by_sex(a["bmi_sd"], sex, "bmi_sd"))
    bmi = float(np.clip(bmi, 17.0, 35.0))
    cv = float(a["seg_frac_cv"])
    thigh = h * _by_sex(a["thigh_frac"], sex, "thigh_frac") * (1.0 + cv * rng.standard_normal())
    shank = h * _by_sex(a["shank_frac"], sex, "shank_frac") * (1.0 + cv * rng.standard_normal())
    circ = (
        _by_sex(a["midthigh_circ_m"], sex, "midthigh_circ_m")
        + float(a["midthigh_circ_per_bmi_m"]) * (bmi - 22.0)
        + float(a["midthigh_circ_sd_m"]) * rng.standard_normal()
    )
    jsd = float(a["joint_width_sd_m"])
    return {
        "height_m": float(h),
        "mass_kg": float(bmi * h * h),
        "bmi": bmi,
        "thigh_length_m": float(thigh),
        "shank_length_m": float(shank),
        "thigh_width_m": float(circ / np.pi),
        "shank_radius_m": float(
            a["shank_tibia_radius_m"] + a["shank_radius_sd_m"] * rng.standard_normal()
        ),
        "pelvis_width_m": float(
            rng.normal(_by_sex(a["pelvis_width_m"], sex, "pelvis_width_m"), a["pelvis_width_sd_m"])
        ),
        "pelvis_depth_m": float(
            rng.normal(_by_sex(a["pelvis_depth_m"], sex, "pelvis_depth_m"), a["pelvis_depth_sd_m"])
        ),
        "knee_width_m": float(rng.normal(_by_sex(a["knee_width_m"], sex, "knee_width_m"), jsd)),
        "ankle_width_m": float(rng.normal(_by_sex(a["ankle_width_m"], sex, "ankle_width_m"), jsd)),
        "foot_length_m": float(h * a["foot_length_frac"]),
        "ankle_height_m": float(h * a["ankle_height_frac"]),
    }


def hip_centre_in_pelvis(pelvis_width_m: float, pelvis_depth_m: float) -> np.ndarray:
    """Right hip joint centre in the pelvis frame (m), Harrington et al. 2007 regression.

    Pelvis frame (ISB-like): origin mid-ASIS, x anterior, y superior, z right.
    x = -0.24 PD - 9.9 mm, y = -0.30 PW - 10.9 mm, z = +0.33 PW + 7.3 mm (J Biomech
    40:595). The left centre mirrors z. The instruments/analysis side estimates it from
    markers with Seidel et al. (paper sec. 3.4), so the two differ as they would in a lab.
    """
    pw, pd = pelvis_width_m, pelvis_depth_m
    return np.array([-0.24 * pd - 0.0099, -0.30 * pw - 0.0109, 0.33 * pw + 0.0073])
