"""IMU housings strapped on the skin, and their soft-tissue artefact (paper sec. 3.4, 4.1).

Housing frame (sensor frame of the simulated IMU): origin at the accelerometer
(mid-depth of the housing); z = housing normal, out of the skin; x = along the housing's
long edge, nominally pointing proximally along the segment; y = z cross x. The nominal
housing sits on the skin at the local segment radius, at circumferential angle alpha
(0 lateral, 90 anterior; paper eq. 5), at a height along the segment, canted by a tilt
(about its y axis; positive tips +x toward -z) and rotated by a yaw about its normal.

Soft-tissue artefact (STA), in the bone frame, as physics rather than noise:

* rotation about the segment long axis through the bone axis (the dominant STA
  component, Benoit et al. 2006; Leardini et al. 2005), driven by knee flexion (skin
  wrapping/sliding, Cappozzo et al. 1996; Stagni et al. 2005) and quadriceps activity;
* tilt about the circumferential tangent and outward displacement from the quadriceps
  bulge near full extension (paper sec. 4.1);
* distal skin sliding with knee flexion;
* damped oscillations (10-25 Hz) after heel strikes (Wakeling & Nigg 2001), with a C2
  onset so that accelerations stay continuous;
* strap wobble: band-limited random rotation/translation.

Gains scale with an anterior-site factor 1 + g_ant sin^2(alpha), the thigh width-to-length
ratio (W/L / ref)^p (more soft tissue, Peters et al. 2010), and log-normal per-subject and
per-trial factors. Units: deg, mm in params; m inside.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.cohort.body import qaxis, qmul, rmul
from analysis.cohort.tug import smooth_noise

__all__ = ["circ_normal", "nominal_housing", "housing_sta"]


def circ_normal(alpha_deg: float, side_sign: float) -> np.ndarray:
    """Unit skin normal in the ISB segment frame at circumferential angle alpha (eq. 5)."""
    a = np.radians(alpha_deg)
    return np.array([np.sin(a), 0.0, side_sign * np.cos(a)])


def nominal_housing(
    alpha_deg: float,
    height_m: float,
    radius_m: float,
    tilt_deg: float,
    yaw_deg: float,
    side_sign: float,
    half_thickness_m: float,
    slope_deg: float = 0.0,
) -> tuple[Rotation, np.ndarray, np.ndarray]:
    """Nominal housing pose in the segment frame: (rotation housing -> segment, origin m, axis point m).

    ``height_m`` is the distance below the segment origin along -y; ``slope_deg`` the
    skin surface slope along the segment (taper), which cants the housing like ``tilt``.
    """
    n = circ_normal(alpha_deg, side_sign)
    x0 = np.array([0.0, 1.0, 0.0])
    y0 = np.cross(n, x0)
    base = Rotation.from_matrix(np.column_stack([x0, y0, n]))
    loc = Rotation.from_euler("YZ", [tilt_deg - slope_deg, yaw_deg], degrees=True)
    c = np.array([0.0, -height_m, 0.0])
    p = c + (radius_m + half_thickness_m) * n
    return base * loc, p, c


def _burst(
    t_s: np.ndarray, events_s: np.ndarray, amps: np.ndarray, f_hz: float, zeta: float, phase: float
) -> np.ndarray:
    """Sum of damped oscillations after each event: A (1 - exp(-(tau/tau_r)^3)) exp(-tau/tau_d) sin(2 pi f tau + phase).

    tau_r = a quarter period (C2 onset, impact rise ~10-25 ms), tau_d = 1 / (zeta 2 pi f).
    Window 12 tau_d per event.
    """
    out = np.zeros_like(t_s)
    if events_s.size == 0:
        return out
    fs = 1.0 / (t_s[1] - t_s[0])
    tau_d = 1.0 / (zeta * 2 * np.pi * f_hz)
    tau_r = 0.25 / f_hz
    w = int(12.0 * tau_d * fs) + 1  # exp(-12): truncation invisible even in third differences
    tau = np.arange(w) / fs
    for te, a in zip(events_s, amps, strict=True):
        i0 = int(np.ceil((te - t_s[0]) * fs))
        if i0 >= t_s.size:
            continue
        frac = (i0 / fs + t_s[0]) - te  # sub-sample event time: shift the phase exactly
        i1 = min(i0 + w, t_s.size)
        n = i1 - i0
        taus = tau[:n] + frac
        env = (1.0 - np.exp(-((taus / tau_r) ** 3))) * np.exp(-taus / tau_d)
        out[i0:i1] += a * env * np.sin(2 * np.pi * f_hz * taus + phase)
    return out


def _housing_geometry(seg: str, sub, placement, params: dict):
    """Nominal housing of ``seg`` on its segment: (alpha deg, rotation, origin m, axis point m,
    skin normal) in the bone frame (paper sec. 3.4 placement, eq. 5)."""
    sg = 1.0 if sub.side == "R" else -1.0
    half = float(params["markers"]["housing_half_thickness_mm"]) * 1e-3
    if seg == "thigh":
        alpha, hfrac = placement.thigh_circ_deg, placement.thigh_height_frac
        tilt, yaw = placement.thigh_tilt_deg, placement.thigh_yaw_deg
        length = sub.thigh_length_m
        r_mid = 0.5 * sub.thigh_width_m
        radius = r_mid * (1.0 + sub.thigh_taper * (0.5 - hfrac))
        slope = np.degrees(np.arctan(sub.thigh_taper * r_mid / length))
    else:
        alpha, hfrac = placement.shank_circ_deg, placement.shank_height_frac
        tilt, yaw = placement.shank_tilt_deg, placement.shank_yaw_deg
        length = sub.shank_length_m
        # tibialis anterior bulk over the antero-lateral surface, bare bone antero-medially
        radius = sub.shank_radius_m + 0.015 * max(np.cos(np.radians(alpha)), 0.0)
        slope = 0.0
    R_nom, p_nom, c = nominal_housing(alpha, hfrac * length, radius, tilt, yaw, sg, half, slope)
    return alpha, R_nom, p_nom, c, circ_normal(alpha, sg)


def _sta_gain(seg: str, sub, alpha: float, sp: dict, rng: np.random.Generator) -> float:
    """Overall STA gain of one housing in one trial: site factor 1 + g_ant sin^2(alpha),
    thigh W/L factor (Peters et al. 2010), per-subject and per-trial log-normal factors, and
    the segment's ``gain`` (1 = the literature magnitudes of params/cohort_world.yaml)."""
    wl = sub.thigh_width_m / sub.thigh_length_m
    site = 1.0 + float(sp["anterior_gain"]) * max(np.sin(np.radians(alpha)), 0.0) ** 2
    g_wl = (wl / float(sp["wl_ref"])) ** float(sp["wl_exponent"])
    g_trial = float(np.exp(float(sp["trial_gain_sd"]) * rng.standard_normal()))
    return sub.traits[f"sta_gain_{seg}"] * g_trial * site * g_wl * float(sp.get("gain", 1.0))


def _new_components(k: int) -> dict:
    return {name: np.zeros(k) for name in ("axial", "ml", "tilt", "spin", "long", "norm", "tan")}


def _add_flexion_sta(comp: dict, sub, plan, knee_flex_deg, sp: dict, gain: float) -> None:
    """Flexion- and quadriceps-driven STA (deg, m): long-axis rotation and skin sliding
    (Cappozzo et al. 1996), medio-lateral-axis rotation (Barre et al. 2017), quadriceps tilt
    and bulge (paper sec. 4.1)."""
    flex_rel = knee_flex_deg - sub.traits["knee_stand_deg"]
    q = plan.quad
    comp["axial"] += gain * (
        float(sp["axial_per_flex_deg"]) * flex_rel + float(sp["axial_quad_deg"]) * q
    )
    ml = float(sp.get("ml_rot_per_flex_deg", 0.0))
    if ml:
        comp["ml"] += gain * ml * flex_rel
    comp["tilt"] += gain * float(sp["tilt_quad_deg"]) * q
    comp["long"] += -gain * float(sp["slide_per_flex_mm"]) * 1e-3 * flex_rel
    comp["norm"] += gain * float(sp["bulge_quad_mm"]) * 1e-3 * q


def _add_bursts(comp, plan, sp: dict, params: dict, gain: float, rng) -> None:
    """Damped soft-tissue oscillations after the heel strikes of both legs (Wakeling & Nigg
    2001), amplitude ~ walking speed and sqrt(tissue gain); the contralateral leg's weaker."""
    t = plan.t_s
    ev = plan.events.get("heel_strike_s", np.zeros(0))
    evc = plan.events.get("heel_strike_contra_s", np.zeros(0))
    spd = np.interp(ev, t, plan.speed_m_s) / 1.2
    spdc = (
        np.interp(evc, t, plan.speed_m_s)
        / 1.2
        * float(params["soft_tissue"]["contralateral_burst_gain"])
    )
    all_ev = np.concatenate([ev, evc])
    a_ev = np.concatenate([spd, spdc]) * np.sqrt(gain)  # vibration: sub-linear in tissue gain
    f_b = float(rng.uniform(*sp["burst_freq_hz"]))
    z_b = float(rng.uniform(*sp["burst_damping"]))
    ph = rng.uniform(0, 2 * np.pi, 4)
    unit = _burst(t, all_ev, a_ev, f_b, z_b, 0.0)
    unit2 = _burst(t, all_ev, a_ev, f_b, z_b, 0.5 * np.pi)
    mix = lambda p: np.cos(p) * unit + np.sin(p) * unit2  # noqa: E731  (phase mix)
    comp["axial"] += float(sp["burst_rot_deg"]) * mix(ph[0])
    comp["tilt"] += float(sp["burst_tilt_deg"]) * mix(ph[1])
    comp["norm"] += float(sp["burst_trans_mm"]) * 1e-3 * mix(ph[2])
    comp["long"] += 0.5 * float(sp["burst_trans_mm"]) * 1e-3 * mix(ph[3])


def _add_wobble(comp, plan, sp: dict, params: dict, rng, scale: float) -> None:
    """Band-limited strap wobble (rotation deg, translation m), larger when moving."""
    act = 0.3 + 0.7 * np.clip(plan.gait_amp + plan.quad, 0.0, 1.0)
    wob = smooth_noise(rng, plan.t_s, 6, float(params["soft_tissue"]["wobble_knot_s"]), 1.0)
    if scale != 1.0:
        act = act * scale
    comp["axial"] += act * float(sp["wobble_deg"]) * wob[:, 0]
    comp["tilt"] += act * float(sp["wobble_deg"]) * wob[:, 1]
    comp["spin"] += act * float(sp["wobble_deg"]) * wob[:, 2]
    comp["long"] += act * float(sp["wobble_mm"]) * 1e-3 * wob[:, 3]
    comp["tan"] += act * float(sp["wobble_mm"]) * 1e-3 * wob[:, 4]
    comp["norm"] += act * float(sp["wobble_mm"]) * 1e-3 * wob[:, 5]


def housing_sta(
    seg: str,
    sub,
    placement,
    plan,
    knee_flex_deg: np.ndarray,
    params: dict,
    rng: np.random.Generator,
    switches: dict,
) -> tuple[Rotation, np.ndarray, dict]:
    """Housing pose in its bone frame over time, including STA: (rotation housing -> bone, origin (K,3) m, diag).

    ``seg`` is "thigh" or "shank" of the instrumented leg. Paper sec. 3.4 / 4.1 (the
    perturbation mechanisms the paper postulates; magnitudes and axes from the STA literature
    cited in params/cohort_world.yaml). The rigid STA rotates the housing about the bone's long
    axis (y) and medio-lateral axis (z) through the bone axis at the housing's height, then
    tilts/spins it about its own tangent/normal; translations are along the bone's long axis,
    the skin normal and the circumferential tangent. The segment's ``gain`` scales all of it
    (bursts and wobble included). Diagnostics: axial rotation (deg), translation magnitude
    (mm), gain.
    """
    k = plan.t_s.size
    sp = params["soft_tissue"][seg]
    alpha, R_nom, p_nom, c, n = _housing_geometry(seg, sub, placement, params)
    if not (switches["soft_tissue"] or switches["strap_wobble"] or switches["heel_strike_bursts"]):
        return (
            Rotation.from_quat(np.tile(R_nom.as_quat(), (k, 1))),
            np.broadcast_to(p_nom, (k, 3)).copy(),
            {"axial_deg": np.zeros(k), "trans_mm": np.zeros(k), "gain": np.array([0.0])},
        )
    gain = _sta_gain(seg, sub, alpha, sp, rng)
    scale = float(sp.get("gain", 1.0))  # the wobble follows the segment gain too
    comp = _new_components(k)
    if switches["soft_tissue"]:
        _add_flexion_sta(comp, sub, plan, knee_flex_deg, sp, gain)
    if switches["heel_strike_bursts"]:
        _add_bursts(comp, plan, sp, params, gain, rng)  # sqrt(gain): includes the segment gain
    if switches["strap_wobble"]:
        _add_wobble(comp, plan, sp, params, rng, scale)
    return _compose_sta(comp, R_nom, p_nom, c, n, gain)


def _compose_sta(comp: dict, R_nom, p_nom, c, n, gain: float):
    """Apply the STA components to the nominal housing (rotations about axes through the bone
    axis point ``c``); returns (rotation housing -> bone, origin (K, 3) m, diagnostics)."""
    ey = np.array([0.0, 1.0, 0.0])
    et = np.cross(n, ey)
    q_bone = qaxis(1, np.radians(comp["axial"]))
    if comp["ml"].any():
        q_bone = qmul(qaxis(2, np.radians(-comp["ml"])), q_bone)
    R_ax = Rotation.from_quat(q_bone)
    R_loc = Rotation.from_quat(
        qmul(qaxis(1, np.radians(comp["tilt"])), qaxis(2, np.radians(comp["spin"])))
    )
    R = rmul(R_ax, R_nom, R_loc)
    delta = np.outer(comp["long"], ey) + np.outer(comp["norm"], n) + np.outer(comp["tan"], et)
    p = c + R_ax.apply(p_nom - c + delta)
    disp = p - p_nom
    diag = {
        "axial_deg": comp["axial"],
        "trans_mm": 1e3 * np.linalg.norm(disp, axis=1),
        "gain": np.array([gain]),
    }
    return R, p, diag
