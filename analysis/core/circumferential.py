"""IMU placement measures of paper section 3.4: circumferential angle (eq. 5), W/L, e_axis.

Frames and units
----------------
All positions are in the lab (Vicon) frame, Z up (docs/architecture.md), as ``(N, 3)``
arrays in one consistent length unit (mm from C3D files, or m); every function is vectorised
over frames and returns NaN for frames where a needed marker is missing. Angles are returned in
degrees.

Hip joint centre (Seidel et al. 1995)
-------------------------------------
The paper (section 3.4) places the hip joint centre (HJC) "by relationships to pelvic
anthropometry as suggested by Seidel et al. [43]": G.K. Seidel, D.M. Marchinda, M. Dijkers,
R.W. Soutas-Little (1995), "Hip joint center location from palpable bony landmarks -- a cadaver
study", J Biomech 28(8):995-998. From 65 de-fleshed pelves, Seidel et al. located the HJC
relative to the *ipsilateral* ASIS at

* 14 % of pelvic width (PW, inter-ASIS distance) medial,
* 34 % of pelvic depth (PD, ASIS-to-PSIS distance, antero-posterior) posterior,
* 79 % of pelvic height (PH) inferior.

The paper does not say how it measured PD or PH from markers. Here the pelvis frame is built
from the four pelvic markers: ``y`` = unit(LASI - RASI) (to the left), ``x`` = the component of
(mid-ASIS - mid-PSIS) orthogonal to ``y`` (anterior), ``z = x × y`` (up); PW = |LASI - RASI|,
PD = (mid-ASIS - mid-PSIS) · x. **Pelvic height cannot be measured from ASIS/PSIS markers.**
If the caller gives ``pelvic_height`` (same unit), Seidel's 0.79 PH is used; otherwise the
inferior offset falls back to 30 % of PW below the ASIS, the adult value of Bell, Brand &
Pedersen (1989, Hum Mov Sci 8:3) for the same (Tylkowski-type) construction -- a documented
substitution, not Seidel's coefficient. Skin-marker PW/PD include soft tissue (the cadaver
values are bony); no correction is applied.

Segment planes (section 3.4)
----------------------------
* Knee axis / sagittal-plane normal: ``lat = unit(KNE - KNM)`` (lateral minus medial
  epicondyle marker), pointing to the subject's lateral side for either leg (the paper's
  knee-marker axis ~a in eq. 5).
* Thigh coronal plane: contains both knee markers and the HJC. Its in-plane direction
  orthogonal to ``lat`` is the thigh long axis ``u_T = unit((HJC - KM) ⊥ lat)`` (KM = knee-marker
  midpoint), which is also the normal of the thigh transverse plane (orthogonal to both the
  sagittal and coronal planes). Shank likewise with the ankle-marker midpoint AM:
  ``u_S = unit((KM - AM) ⊥ lat)`` (pointing proximally).
* Anterior direction in the transverse plane: ``ant = s · (u × lat)`` with ``s = +1`` for a
  right leg and ``-1`` for a left leg, so that it points forward for both legs (right leg,
  standing facing +X: u = +Z, lat = -Y, u × lat = +X).

Circumferential angle (eq. 5)
-----------------------------
The IMU normal ``n`` is the normal of its marker triad, ``unit((p2 - p1) × (p3 - p1))``,
oriented to point out of the skin: away from the segment long-axis line (HJC-KM for the thigh,
KM-AM for the shank), i.e. flipped per frame when ``n · r < 0`` with ``r`` the radial vector from
that line to the triad centroid. ``A = n - (n·u) u`` is its projection into the transverse
plane and

    alpha = atan2(A · ant, A · lat)       (degrees, in (-180, 180])

so 0° is lateral, +90° anterior, -90° posterior. The paper's eq. 5,
``atan2(||a × A||, a · A)``, is the unsigned version ``|alpha|``; the two agree for any IMU on
the lateral-to-anterior arc (where the paper's IMUs were). Per-trial summaries
(:func:`summarise_alpha`) unwrap the series (no circular statistics), then take the mean and
the sample SD (ddof = 1) -- the paper's alpha-bar and sigma_alpha.

W/L and e_axis
--------------
* :func:`thigh_width_to_length`: from the static trial, length = |HJC - KM|, width = 2 × the
  distance of the lateral thigh skin marker (RTHI / LTHI) from the HJC-KM line, medians over
  frames. This is our marker-based surrogate for the paper's "thigh width-to-length" (the paper
  does not say how it was measured); a caliper width can replace it (``width_override``).
* :func:`axis_error_deg`: e_axis (section 3.4), the median over frames of the angle between the
  estimated hinge axis (a unit vector fixed in the shank triad frame, mapped to the lab with the
  triad orientation of each frame) and the knee-marker axis, sign-insensitive (angle between
  lines, 0-90°).

Bad input (a required marker missing or never valid, a degenerate triad) raises
:class:`analysis.errors.InputError` naming the marker.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from analysis.core.kinematics.rotations import wrap_deg
from analysis.errors import InputError

__all__ = [
    "SEIDEL_MEDIAL_PW",
    "SEIDEL_POSTERIOR_PD",
    "SEIDEL_INFERIOR_PH",
    "BELL_INFERIOR_PW",
    "hip_joint_centre_seidel",
    "segment_axes",
    "triad_normal_outward",
    "circumferential_angle_deg",
    "summarise_alpha",
    "trial_circumferential",
    "thigh_width_to_length",
    "static_thigh_width_to_length",
    "axis_error_series_deg",
    "axis_error_deg",
]

SEIDEL_MEDIAL_PW = 0.14  # Seidel et al. 1995: HJC 14 % of PW medial of the ASIS
SEIDEL_POSTERIOR_PD = 0.34  # 34 % of PD posterior of the ASIS
SEIDEL_INFERIOR_PH = 0.79  # 79 % of PH inferior of the ASIS
BELL_INFERIOR_PW = 0.30  # Bell et al. 1989 (adults): 30 % of PW distal of the ASIS (fallback)


def _arr(a, where: str) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim == 1 and a.shape[0] == 3:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(where, f"expected (N, 3) positions, got shape {a.shape}")
    if not np.isfinite(a).all(axis=1).any():
        raise InputError(where, "marker has no valid frame (all NaN)")
    return a


def _unit(v: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > eps, n, np.nan)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def _side_sign(side: str) -> float:
    s = str(side).upper()
    if s not in ("R", "L"):
        raise InputError("side", f"must be 'R' or 'L', got {side!r}")
    return 1.0 if s == "R" else -1.0


def hip_joint_centre_seidel(
    rasi, lasi, rpsi, lpsi, side: str, *, pelvic_height=None, where: str = "pelvis"
) -> np.ndarray:
    """Hip joint centre of one leg from the pelvic markers (Seidel et al. 1995; paper 3.4).

    Parameters
    ----------
    rasi, lasi, rpsi, lpsi : (N, 3) marker positions, lab frame (any one length unit).
    side : ``"R"`` or ``"L"``, the leg whose HJC is wanted (offsets from that side's ASIS).
    pelvic_height : optional scalar or (N,) pelvic height in the same unit; when given the
        inferior offset is Seidel's 0.79 PH, otherwise Bell et al.'s 0.30 PW (module docstring).
    where : prefix for error messages (e.g. the C3D file name).

    Returns
    -------
    (N, 3) HJC in the lab frame, same unit; NaN where a pelvic marker is missing.
    """
    s = _side_sign(side)
    names = ("RASI", "LASI", "RPSI", "LPSI")
    rasi, lasi, rpsi, lpsi = (
        _arr(m, f"{where}:{n}") for m, n in zip((rasi, lasi, rpsi, lpsi), names, strict=True)
    )
    y = lasi - rasi
    pw = np.linalg.norm(y, axis=1)
    y = _unit(y)
    ap = 0.5 * (rasi + lasi) - 0.5 * (rpsi + lpsi)
    x = _unit(ap - _dot(ap, y)[:, None] * y)
    z = np.cross(x, y)
    pd_ = _dot(ap, x)
    if pelvic_height is None:
        inferior = BELL_INFERIOR_PW * pw
    else:
        inferior = SEIDEL_INFERIOR_PH * np.broadcast_to(
            np.asarray(pelvic_height, dtype=float), pw.shape
        )
    asis = rasi if s > 0 else lasi
    medial = y if s > 0 else -y
    return (
        asis
        + (SEIDEL_MEDIAL_PW * pw)[:, None] * medial
        - (SEIDEL_POSTERIOR_PD * pd_)[:, None] * x
        - inferior[:, None] * z
    )


def segment_axes(hjc, knee_lat, knee_med, ankle_lat, ankle_med, side: str, *, where="markers"):
    """Lateral, long-axis and anterior unit vectors of thigh and shank (paper 3.4, Figure 3).

    Parameters
    ----------
    hjc, knee_lat, knee_med, ankle_lat, ankle_med : (N, 3) lab-frame positions (HJC, lateral and
        medial knee markers KNE/KNM, lateral and medial ankle markers ANK/ANM), one unit.
    side : ``"R"`` or ``"L"``.

    Returns
    -------
    dict of (N, 3) lab-frame arrays: ``lateral`` (knee-marker axis, sagittal normal),
    ``thigh_long`` / ``shank_long`` (transverse-plane normals, pointing proximally),
    ``thigh_anterior`` / ``shank_anterior`` (forward, in the transverse planes), ``knee_mid``,
    ``ankle_mid``. NaN where an input is missing.
    """
    s = _side_sign(side)
    hjc = _arr(hjc, f"{where}:HJC")
    kl = _arr(knee_lat, f"{where}:{side}KNE")
    km = _arr(knee_med, f"{where}:{side}KNM")
    al = _arr(ankle_lat, f"{where}:{side}ANK")
    am = _arr(ankle_med, f"{where}:{side}ANM")
    lat_raw = kl - km
    if not (np.linalg.norm(np.nan_to_num(lat_raw), axis=1) > 1e-9).any():
        raise InputError(f"{where}:{side}KNE/{side}KNM", "knee markers coincide in every frame")
    lat = _unit(lat_raw)
    kmid = 0.5 * (kl + km)
    amid = 0.5 * (al + am)

    def long_axis(v):
        return _unit(v - _dot(v, lat)[:, None] * lat)

    ut = long_axis(hjc - kmid)
    us = long_axis(kmid - amid)
    return {
        "lateral": lat,
        "thigh_long": ut,
        "shank_long": us,
        "thigh_anterior": s * np.cross(ut, lat),
        "shank_anterior": s * np.cross(us, lat),
        "knee_mid": kmid,
        "ankle_mid": amid,
    }


def triad_normal_outward(p1, p2, p3, line_point, line_dir, *, where="triad") -> np.ndarray:
    """Unit normal of an IMU marker triad, pointing out of the skin (paper 3.4, eq. 5's IMU normal).

    ``n = unit((p2 - p1) × (p3 - p1))``, flipped per frame so that ``n · r >= 0`` where ``r`` is the
    radial vector from the segment long-axis line (through ``line_point`` along ``line_dir``)
    to the triad centroid.

    Parameters
    ----------
    p1, p2, p3 : (N, 3) triad markers, lab frame. line_point, line_dir : (N, 3) a point on the
        segment axis (e.g. the knee-marker midpoint) and its direction.

    Returns
    -------
    (N, 3) unit normals in the lab frame; NaN for missing or collinear frames.

    Raises
    ------
    InputError if the triad is degenerate (collinear or coincident markers) in every frame.
    """
    p1 = _arr(p1, f"{where}[1]")
    p2 = _arr(p2, f"{where}[2]")
    p3 = _arr(p3, f"{where}[3]")
    raw = np.cross(p2 - p1, p3 - p1)
    scale = np.maximum(np.linalg.norm(p2 - p1, axis=1) * np.linalg.norm(p3 - p1, axis=1), 1e-300)
    good = np.linalg.norm(raw, axis=1) > 1e-6 * scale
    if not good.any():
        raise InputError(where, "degenerate triad (markers collinear or coincident in every frame)")
    n = np.where(good[:, None], _unit(raw), np.nan)
    c = (p1 + p2 + p3) / 3.0
    u = _unit(np.asarray(line_dir, dtype=float))
    r = c - np.asarray(line_point, dtype=float)
    r = r - _dot(r, u)[:, None] * u
    flip = _dot(n, r) < 0
    n[flip] *= -1.0
    return n


def circumferential_angle_deg(normal, long_axis, lateral, anterior) -> np.ndarray:
    """Signed circumferential angle alpha of an IMU normal (paper eq. 5), degrees.

    normal : (N, 3) IMU normal; long_axis : (N, 3) transverse-plane normal of the segment;
    lateral, anterior : (N, 3) lateral and anterior unit vectors of the segment (all lab frame,
    e.g. from :func:`segment_axes`). The normal is projected into the transverse plane and
    ``alpha = atan2(A·anterior, A·lateral)``: 0° lateral, 90° anterior, -90° posterior;
    ``|alpha|`` equals eq. 5. NaN where any input is NaN or the projection vanishes.
    """
    n = np.asarray(normal, dtype=float)
    u = np.asarray(long_axis, dtype=float)
    a = n - _dot(n, u)[:, None] * u
    bad = np.linalg.norm(np.nan_to_num(a), axis=1) < 1e-9
    alpha = np.degrees(np.arctan2(_dot(a, anterior), _dot(a, lateral)))
    alpha[bad] = np.nan
    return alpha


def summarise_alpha(alpha_deg) -> tuple[float, float]:
    """Mean and sample SD (ddof = 1) of a circumferential-angle series, degrees (paper 3.4).

    The finite samples are unwrapped (``numpy.unwrap`` in radians) before averaging so that a
    series crossing ±180° is not split; the mean is then wrapped back to (-180, 180].
    Returns (NaN, NaN) with fewer than 2 finite samples.
    """
    a = np.asarray(alpha_deg, dtype=float).ravel()
    a = a[np.isfinite(a)]
    if a.size < 2:
        return float("nan"), float("nan")
    u = np.degrees(np.unwrap(np.radians(a)))
    m = float(u.mean())
    return float(wrap_deg(m)), float(u.std(ddof=1))


def _get(markers: Mapping, name: str, source: str) -> np.ndarray:
    if name not in markers:
        raise InputError(f"{source}:{name}", "marker missing")
    return _arr(markers[name], f"{source}:{name}")


def trial_circumferential(
    markers: Mapping[str, np.ndarray],
    side: str,
    *,
    thigh_triad: tuple[str, str, str] | None = None,
    shank_triad: tuple[str, str, str] | None = None,
    pelvic_height=None,
    source: str = "markers",
) -> dict:
    """Per-frame and per-trial circumferential angles of both IMUs (paper 3.4, eq. 5, Figure 4).

    Parameters
    ----------
    markers : mapping label -> (N, 3) lab-frame positions (one unit) with the labels of
        docs/architecture.md: RASI LASI RPSI LPSI, ``<side>KNE <side>KNM <side>ANK <side>ANM``
        and the triads (default ``<side>TH1..3``, ``<side>SH1..3``).
    side : instrumented leg, ``"R"`` or ``"L"``.
    pelvic_height : see :func:`hip_joint_centre_seidel`.
    source : file name used in error messages.

    Returns
    -------
    dict: ``alpha_T_deg``, ``alpha_S_deg`` (N,) series; ``alpha_T_mean``, ``alpha_T_sd``,
    ``alpha_S_mean``, ``alpha_S_sd`` (deg, :func:`summarise_alpha`); ``hjc`` (N, 3).
    """
    s = str(side).upper()
    _side_sign(s)
    tt = thigh_triad or (f"{s}TH1", f"{s}TH2", f"{s}TH3")
    st = shank_triad or (f"{s}SH1", f"{s}SH2", f"{s}SH3")
    pel = [_get(markers, n, source) for n in ("RASI", "LASI", "RPSI", "LPSI")]
    hjc = hip_joint_centre_seidel(*pel, s, pelvic_height=pelvic_height, where=source)
    ax = segment_axes(
        hjc,
        _get(markers, f"{s}KNE", source),
        _get(markers, f"{s}KNM", source),
        _get(markers, f"{s}ANK", source),
        _get(markers, f"{s}ANM", source),
        s,
        where=source,
    )
    n_t = triad_normal_outward(
        *(_get(markers, m, source) for m in tt),
        ax["knee_mid"],
        ax["thigh_long"],
        where=f"{source}:{'/'.join(tt)}",
    )
    n_s = triad_normal_outward(
        *(_get(markers, m, source) for m in st),
        ax["knee_mid"],
        ax["shank_long"],
        where=f"{source}:{'/'.join(st)}",
    )
    a_t = circumferential_angle_deg(n_t, ax["thigh_long"], ax["lateral"], ax["thigh_anterior"])
    a_s = circumferential_angle_deg(n_s, ax["shank_long"], ax["lateral"], ax["shank_anterior"])
    mt, sdt = summarise_alpha(a_t)
    ms, sds = summarise_alpha(a_s)
    return {
        "alpha_T_deg": a_t,
        "alpha_S_deg": a_s,
        "alpha_T_mean": mt,
        "alpha_T_sd": sdt,
        "alpha_S_mean": ms,
        "alpha_S_sd": sds,
        "hjc": hjc,
    }


def thigh_width_to_length(
    hjc, knee_lat, knee_med, thigh_marker, *, width_override=None, where="static"
) -> dict:
    """Thigh width-to-length ratio W/L (paper 3.4), from a static trial.

    Parameters
    ----------
    hjc, knee_lat, knee_med, thigh_marker : (N, 3) lab-frame positions (HJC, KNE, KNM and the
        lateral thigh skin marker THI), one unit.
    width_override : optional measured thigh width (same unit, e.g. a caliper value) used
        instead of the marker-based width.

    Returns
    -------
    dict ``length`` = median |HJC - KM|, ``width`` = 2 × median distance of THI from the HJC-KM
    line (or the override), ``ratio`` = width / length (dimensionless).
    """
    hjc = _arr(hjc, f"{where}:HJC")
    kl = _arr(knee_lat, f"{where}:KNE")
    km = _arr(knee_med, f"{where}:KNM")
    th = _arr(thigh_marker, f"{where}:THI")
    kmid = 0.5 * (kl + km)
    axis = hjc - kmid
    length = np.linalg.norm(axis, axis=1)
    u = _unit(axis)
    r = th - kmid
    dist = np.linalg.norm(r - _dot(r, u)[:, None] * u, axis=1)
    length_m = float(np.nanmedian(length))
    width = float(width_override) if width_override is not None else 2.0 * float(np.nanmedian(dist))
    if not length_m > 0:
        raise InputError(f"{where}:HJC/KNE/KNM", "thigh length is zero")
    return {"length": length_m, "width": width, "ratio": width / length_m}


def static_thigh_width_to_length(
    markers: Mapping[str, np.ndarray],
    side: str,
    *,
    pelvic_height=None,
    width_override=None,
    source: str = "static",
) -> dict:
    """:func:`thigh_width_to_length` from a static trial's marker mapping (labels as in
    :func:`trial_circumferential`; the HJC from :func:`hip_joint_centre_seidel`)."""
    s = str(side).upper()
    _side_sign(s)
    pel = [_get(markers, n, source) for n in ("RASI", "LASI", "RPSI", "LPSI")]
    hjc = hip_joint_centre_seidel(*pel, s, pelvic_height=pelvic_height, where=source)
    return thigh_width_to_length(
        hjc,
        _get(markers, f"{s}KNE", source),
        _get(markers, f"{s}KNM", source),
        _get(markers, f"{s}THI", source),
        width_override=width_override,
        where=source,
    )


def axis_error_series_deg(axis_sensor, d_lab_sensor, knee_lat, knee_med) -> np.ndarray:
    """Per-frame angle between an estimated hinge axis and the knee-marker axis (paper 3.4), deg.

    Parameters
    ----------
    axis_sensor : (3,) estimated hinge axis in the shank sensor (triad) frame B (normalised).
    d_lab_sensor : (N, 3, 3) orientation of that frame, sensor -> lab (columns = sensor axes
        in the lab), e.g. ``SimulatedIMU.d_lab_s``.
    knee_lat, knee_med : (N, 3) lateral / medial knee markers, lab frame.

    Returns
    -------
    (N,) angle between the two *lines* (sign-insensitive), in [0, 90] degrees; NaN where an
    input is missing.
    """
    a = np.asarray(axis_sensor, dtype=float).reshape(3)
    a = a / np.linalg.norm(a)
    d = np.asarray(d_lab_sensor, dtype=float)
    if d.ndim != 3 or d.shape[1:] != (3, 3):
        raise InputError("axis_error:d_lab_sensor", f"expected (N, 3, 3), got {d.shape}")
    kl = _arr(knee_lat, "axis_error:KNE")
    km = _arr(knee_med, "axis_error:KNM")
    if kl.shape[0] != d.shape[0]:
        raise InputError("axis_error", f"{d.shape[0]} orientations vs {kl.shape[0]} marker frames")
    a_lab = np.einsum("kij,j->ki", d, a)
    k = _unit(kl - km)
    c = np.abs(_dot(_unit(a_lab), k))
    return np.degrees(np.arccos(np.clip(c, 0.0, 1.0)))


def axis_error_deg(axis_sensor, d_lab_sensor, knee_lat, knee_med) -> float:
    """e_axis of paper 3.4: the median over frames of :func:`axis_error_series_deg`, degrees.

    Returns NaN when no frame is valid.
    """
    e = axis_error_series_deg(axis_sensor, d_lab_sensor, knee_lat, knee_med)
    return float(np.nanmedian(e)) if np.isfinite(e).any() else float("nan")
