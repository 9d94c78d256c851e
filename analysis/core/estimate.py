"""The one estimation path: knee flexion from two marker triads, or from two IMU recordings.

Both the command-line tool (:mod:`analysis.cli`) and the stages (:mod:`analysis.stages.pca`,
:mod:`analysis.stages.seel`) call these two functions, so a user's result for a file and the
compendium's table for the same samples are the same numbers.

* :func:`flexion_from_triads` - the paper's "simulated IMU" (section 3.3): each triad of
  markers defines a rigid frame and its discrete angular velocity
  (:func:`analysis.core.sensors.simimu.simulated_imu`); the knee centre is located functionally
  (:func:`analysis.core.kinematics.geometry.geometry_from_poses`); then the method of section 2
  (:func:`analysis.core.flexion.knee_flexion`).
* :func:`flexion_from_imus` - measured IMUs (section 3.3, "IMU"): the two sensors' clocks are
  paired by :func:`pair_imu_clocks`, the joint position is located from the accelerometers
  (:func:`analysis.core.kinematics.geometry.geometry_from_accelerometers`); then the same method.

**Pairing the two IMU clocks** (:func:`pair_imu_clocks`, the one documented rule): the thigh
sensor's timestamps are the reference grid. A thigh sample whose timestamp the shank shares
(within 1 % of a sample period; the sensors of one Opal recording share their timestamps) is
paired with that shank sample exactly. Any other thigh sample inside the shank's time span is
paired with the shank interpolated at its time (spherical linear interpolation of the
orientation, linear interpolation of the vectors) provided the two bracketing shank samples are
at most 1.5 sample periods apart; thigh samples outside the shank's span or across a shank
dropout are left out. For shared timestamps this is exactly the intersection of the two clocks.

**Method options** (the paper's conclusion and future work, section 4.3/5): both functions take
one :class:`analysis.core.options.MethodOptions`, validated when it is built. ``axis`` is one
of :data:`analysis.core.options.AXES` - ``"pca"`` (the paper), ``"seel"`` (Seel et al. 2014,
:func:`analysis.core.axis.seel.seel_axis`) or ``"olsson"`` (Olsson et al. 2020,
:func:`analysis.core.axis.olsson.olsson_axis`). Every estimator's axis gets the same sign handling:
the truth-free flexion sign of :func:`analysis.core.flexion.knee_flexion` (decided on the PCA
axis of the same samples) fixes the common sign, and the thigh axis is paired with the shank
axis through the orientations (``median (D_A_B a_B) . a_A > 0``); then eqs. 2-3 with that axis
pair. ``orientation`` (measured IMUs only) is one of
:data:`analysis.core.sensors.orientation.ORIENTATIONS` (the file's onboard filter, VQF offline 9D
from the raw signals, or magnetometer-free 6D VQF with the hinge-constraint relative
heading), computed on all samples given; ``flexion_from_imus``'s ``span_s=`` evaluates the
method on a part of them only (the stages give the filters the whole recording and evaluate
inside the trial bounds). ``datum`` is one of :data:`analysis.core.datum.resolve.DATUMS` (``"auto"``
from the recording alone, ``"static"`` zero at the standing recording or interval
``options.static``, ``"paper"`` eq. 3 as published), applied after the sign; the output is
wrapped into (-180, 180] and the result's ``datums`` holds every datum computed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from analysis.core.axis.olsson import olsson_axis, specific_force_from_poses
from analysis.core.axis.pca import MIN_SAMPLES, align_sign_from_dots, flexion_from_axes
from analysis.core.axis.seel import seel_axis
from analysis.core.datum.resolve import (
    DatumInputs,
    DatumResult,
    StandingReference,
    apply_datum,
    interval_mask,
    resolve_datums,
)
from analysis.core.flexion import FlexionResult, knee_flexion
from analysis.core.kinematics.filtering import lowpassed_pair
from analysis.core.kinematics.geometry import (
    ACC_GEOMETRY_LOWPASS_HZ,
    SegmentGeometry,
    geometry_from_accelerometers,
    geometry_from_poses,
)
from analysis.core.kinematics.linalg import gemv, rowdot
from analysis.core.kinematics.rotations import matrix_to_quat_wxyz, quat_wxyz_to_matrix, slerp_wxyz
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.kinematics.vertical import (
    Vertical,
    legs_vertical,
    vertical_from_accelerometers,
    vertical_from_orientations,
)
from analysis.core.options import MethodOptions, StaticRecording
from analysis.core.sensors.imu import ImuSeries
from analysis.core.sensors.onboard import OnboardCheck
from analysis.core.sensors.orientation import estimate_orientations
from analysis.core.sensors.simimu import SimulatedIMU, simulated_imu
from analysis.errors import InputError

__all__ = [
    "TriadFlexion",
    "ImuFlexion",
    "AxisFit",
    "AXIS_ESTIMATORS",
    "MAX_AXIS_DISAGREEMENT_DEG",
    "pair_imu_clocks",
    "flexion_from_triads",
    "flexion_from_imus",
    "PAIR_TOL_PERIODS",
    "MAX_BRIDGE_PERIODS",
    "span_index",
]

#: a shank timestamp within this fraction of a sample period of a thigh timestamp is "the same"
PAIR_TOL_PERIODS = 0.01
#: the shank is interpolated only between samples at most this many periods apart (no dropouts)
MAX_BRIDGE_PERIODS = 1.5


@dataclass(frozen=True)
class TriadFlexion:
    """Result of :func:`flexion_from_triads`: the method's result, the two simulated IMUs, the
    functional knee geometry (mm) and the number of frames with all six markers; the axis
    estimator used and its quality figure (``axis_quality``: ``{"name", "value", "unit"}``); the
    absolute-angle datum applied (``datum``) and every datum computed (``datums``: "paper",
    "auto", and "static" when a standing recording was given; :mod:`analysis.core.datum.resolve`)."""

    result: FlexionResult
    thigh: SimulatedIMU
    shank: SimulatedIMU
    geometry: SegmentGeometry
    n_usable: int
    axis_method: str = "pca"
    axis_quality: dict = field(default_factory=dict)
    datum: DatumResult | None = None
    datums: dict = field(default_factory=dict)


@dataclass(frozen=True)
class ImuFlexion:
    """Result of :func:`flexion_from_imus`: the method's result on the paired samples, their
    times (s, the thigh clock), the sample rate (Hz), the accelerometer geometry (m; None for
    an orientation-only recording, whose accelerometers are unknown) and the
    paired series (inside ``span_s`` when given, with the orientations actually used); the
    orientation source and its diagnostics, the axis estimator and its quality figure, and
    the method options' warnings (the PCA result's own, and the datum's, are in
    ``result.warnings``); the datum applied and every datum computed (as :class:`TriadFlexion`);
    the onboard check (``orientation="onboard"``), whose constant rotations a recording read in
    pieces applies to its other samples (:mod:`analysis.core.daylong`)."""

    result: FlexionResult
    time_s: np.ndarray
    rate_hz: float
    geometry: SegmentGeometry | None
    thigh: ImuSeries
    shank: ImuSeries
    orientation: str = "onboard"
    orientation_info: dict = field(default_factory=dict)
    axis_method: str = "pca"
    axis_quality: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    datum: DatumResult | None = None
    datums: dict = field(default_factory=dict)
    onboard: OnboardCheck | None = None


def _interp_rows(t_src: np.ndarray, x: np.ndarray, t_new: np.ndarray) -> np.ndarray:
    """Linear interpolation of every column of ``x`` (N, k) onto ``t_new``."""
    x = np.asarray(x, float)
    return np.column_stack([np.interp(t_new, t_src, x[:, j]) for j in range(x.shape[1])])


def pair_imu_clocks(
    thigh: ImuSeries, shank: ImuSeries, *, where: str = "imu"
) -> tuple[np.ndarray, ImuSeries, ImuSeries]:
    """Pair two IMUs' samples on the thigh's clock (module docstring: the one rule).

    Returns ``(rate_hz, thigh_paired, shank_paired)``: both series on the same times (the
    thigh's), ``rate_hz`` the median sample rate of the thigh. Raises InputError (``where``)
    when fewer than :data:`analysis.core.axis.pca.MIN_SAMPLES` samples can be paired or a clock is
    not increasing.
    """
    ta = np.asarray(thigh.time_s, float)
    tb = np.asarray(shank.time_s, float)
    for name, t in (("thigh", ta), ("shank", tb)):
        if t.size < 2 or not np.all(np.diff(t) > 0):
            raise InputError(where, f"{name} sensor timestamps are not strictly increasing")
    period = float(np.median(np.diff(ta)))
    j = np.clip(np.searchsorted(tb, ta), 1, tb.size - 1)
    lo, hi = tb[j - 1], tb[j]
    nearest = np.where(np.abs(ta - lo) <= np.abs(hi - ta), j - 1, j)
    exact = np.abs(tb[nearest] - ta) <= PAIR_TOL_PERIODS * period
    inside = (ta >= tb[0]) & (ta <= tb[-1]) & ((hi - lo) <= MAX_BRIDGE_PERIODS * period)
    keep = exact | inside
    if int(keep.sum()) < MIN_SAMPLES:
        raise InputError(
            where, f"too few samples common to the two sensors: {int(keep.sum())} < {MIN_SAMPLES}"
        )
    a = thigh.take(_as_slice(np.flatnonzero(keep)))
    src = nearest[keep]
    if exact[keep].all():
        return 1.0 / period, a, shank.take(_as_slice(src))
    # interpolate the shank onto the thigh's times; exactly matching samples keep their values
    ex = exact[keep]
    t = a.time_s

    def resample(x: np.ndarray | None, quaternion: bool = False) -> np.ndarray | None:
        if x is None:
            return None
        y = slerp_wxyz(tb, x, t) if quaternion else _interp_rows(tb, x, t)
        y[ex] = np.asarray(x, float)[src[ex]]
        return y

    b = ImuSeries(
        t,
        resample(shank.quat_wxyz, quaternion=True),
        resample(shank.gyro_rad_s),
        resample(shank.acc_m_s2),
        resample(shank.mag_ut),
    )
    return 1.0 / period, a, b


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """Increasing sample indices as the slice they are when consecutive (``take`` then gives
    views of the arrays, not copies: two sensors on one clock, the usual case, pair without
    copying a sample; issue 26), else the indices themselves."""
    if index.size and index[-1] - index[0] + 1 == index.size and np.all(np.diff(index) == 1):
        return slice(int(index[0]), int(index[-1]) + 1)
    return index


def span_index(time_s: np.ndarray, span_s: tuple[float, float] | None) -> slice:
    """Samples from the last one at or before ``span_s[0]`` to the first at or after
    ``span_s[1]`` (the ingest's rule for the IMU samples of a trial); all when None."""
    if span_s is None:
        return slice(None)
    t = np.asarray(time_s, float)
    i0 = max(int(np.searchsorted(t, span_s[0], side="right")) - 1, 0)
    i1 = min(int(np.searchsorted(t, span_s[1], side="left")) + 1, t.size)
    return slice(i0, i1)


@dataclass(frozen=True)
class AxisFit:
    """One axis estimator's knee axes in the thigh (A) and shank (B) frames and its quality
    figure (``quality``: ``{"name", "value", "unit", ...}``), before the common sign."""

    axis_a: np.ndarray
    axis_b: np.ndarray
    quality: dict


def _finite(segments: PairedSegments, *, acc: bool = False) -> np.ndarray:
    """(N,) samples whose gyroscopes and orientations (and, with ``acc``, specific forces) are
    finite in both sensors."""
    s = segments
    ok = np.isfinite(s.gyro_thigh_rad_s).all(1) & np.isfinite(s.gyro_shank_rad_s).all(1)
    ok &= np.isfinite(s.d_g_a.reshape(-1, 9)).all(1) & np.isfinite(s.d_g_b.reshape(-1, 9)).all(1)
    if acc:
        ok &= np.isfinite(s.acc_thigh_m_s2).all(1) & np.isfinite(s.acc_shank_m_s2).all(1)
    return ok


def _pca_fit(segments: PairedSegments, pca: FlexionResult, where: str) -> AxisFit:
    """The paper's PCA axes (section 2), as :func:`analysis.core.flexion.knee_flexion` found them."""
    quality = {"name": "pc1_explained_variance", "value": float(pca.quality), "unit": ""}
    return AxisFit(pca.axis_A, pca.axis_B, quality)


def _seel_fit(segments: PairedSegments, pca: FlexionResult, where: str) -> AxisFit:
    """Seel et al. (2014) axes (:func:`analysis.core.axis.seel.seel_axis`) on the finite samples,
    one physical axis through the orientations."""
    s, ok = segments, _finite(segments)
    q_a = s.q_thigh_wxyz if s.q_thigh_wxyz is not None else matrix_to_quat_wxyz(s.d_g_a)
    q_b = s.q_shank_wxyz if s.q_shank_wxyz is not None else matrix_to_quat_wxyz(s.d_g_b)
    r = seel_axis(
        s.gyro_thigh_rad_s[ok],
        s.gyro_shank_rad_s[ok],
        quat_thigh_wxyz=q_a[ok],
        quat_shank_wxyz=q_b[ok],
    )
    quality = {
        "name": "rms_residual",
        "value": r.rms_residual_rad_s,
        "unit": "rad/s",
        "one_axis": r.tied,
        "converged": r.converged,
    }
    return AxisFit(r.axis_A, r.axis_B, quality)


def _olsson_fit(segments: PairedSegments, pca: FlexionResult, where: str) -> AxisFit:
    """Olsson et al. (2020) axes (:func:`analysis.core.axis.olsson.olsson_axis`) from the
    gyroscopes and the specific forces; InputError (``where``) without accelerometers."""
    s = segments
    if s.acc_thigh_m_s2 is None or s.acc_shank_m_s2 is None:
        raise InputError(
            where, "axis olsson needs both sensors' accelerometers (none in the input)"
        )
    ok = _finite(s, acc=True)
    r = olsson_axis(
        s.gyro_thigh_rad_s[ok],
        s.gyro_shank_rad_s[ok],
        s.acc_thigh_m_s2[ok],
        s.acc_shank_m_s2[ok],
        where=where,
    )
    return AxisFit(r.axis_A, r.axis_B, {"name": "axis_sd", "value": r.quality, "unit": "deg"})


#: the knee-axis estimators (:data:`analysis.core.options.AXES`), each ``(segments, the PCA
#: result of the same samples, where) -> AxisFit``, applied once by :func:`_flexion`
AXIS_ESTIMATORS: dict[str, Callable[[PairedSegments, FlexionResult, str], AxisFit]] = {
    "pca": _pca_fit,
    "seel": _seel_fit,
    "olsson": _olsson_fit,
}


#: an axis estimator whose axis is further than this from the PCA axis of the same samples
#: (deg, either sensor frame) is reported as disagreeing (a warning in the sidecar): on the real
#: APDM pendulum's mechanical hinges the estimators' axes are up to 14 deg apart in one frame
#: (the onboard filter's relative orientation error), so disagreement beyond ~twice that says
#: the estimators see different hinges (soft tissue, non-hinge motion): compare their angles
MAX_AXIS_DISAGREEMENT_DEG = 25.0


def _axis_angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    """Angle between two axes, sign-free (deg)."""
    c = abs(float(np.dot(u, v))) / float(np.linalg.norm(u) * np.linalg.norm(v))
    return float(np.degrees(np.arccos(min(1.0, c))))


def _with_axes(res: FlexionResult, d_a, d_b, fit: AxisFit, name: str):
    """The PCA result with another estimator's axes: same sign (``res.axis_B`` decided it),
    the thigh axis paired through the orientations, flexion by eqs. 2-3 (module docstring);
    and the angle of each axis from the PCA axis of the same samples (deg, in A and in B),
    with a warning beyond :data:`MAX_AXIS_DISAGREEMENT_DEG`. Returns ``(result, angles)``."""
    axis_b = np.asarray(fit.axis_b, float)
    axis_b = axis_b * (1.0 if float(axis_b @ res.axis_B) >= 0 else -1.0)
    dots = rowdot(gemv(d_b, axis_b), gemv(d_a, fit.axis_a))
    axis_a, agreement = align_sign_from_dots(np.asarray(fit.axis_a, float), dots)
    theta, _, _ = flexion_from_axes(d_a, d_b, axis_a, axis_b)
    angles = {"A": _axis_angle_deg(axis_a, res.axis_A), "B": _axis_angle_deg(axis_b, res.axis_B)}
    warnings = tuple(res.warnings)
    if max(angles.values()) > MAX_AXIS_DISAGREEMENT_DEG:
        warnings += (
            f"the {name} axis is {angles['A']:.0f} deg (thigh frame) and {angles['B']:.0f} deg "
            f"(shank frame) from the PCA axis of the same samples (> "
            f"{MAX_AXIS_DISAGREEMENT_DEG:.0f} deg): the estimators disagree; compare the angles "
            "with the PCA axis (MethodOptions.axis 'pca')",
        )
    out = replace(
        res,
        flexion_deg=theta,
        axis_A=axis_a,
        axis_B=axis_b,
        axis_agreement=agreement,
        warnings=warnings,
    )
    return out, angles


def _flexion(
    segments: PairedSegments, options: MethodOptions, where: str
) -> tuple[FlexionResult, dict]:
    """The method on the paired segments with the axis of ``options.axis``, the one table
    :data:`AXIS_ESTIMATORS` applied once (module docstring): the PCA result decides the sign;
    another estimator's axes take its place with that sign (:func:`_with_axes`), its quality
    figure with their angles from the PCA axes. Returns ``(result, axis quality)``."""
    pca = knee_flexion(segments, frame=options.frame)
    fit = AXIS_ESTIMATORS[options.axis](segments, pca, where)
    if options.axis == "pca":
        return pca, fit.quality
    res, angles = _with_axes(pca, segments.d_g_a, segments.d_g_b, fit, options.axis)
    return res, {**fit.quality, "pca_axis_angle_deg": angles}


def _triad_datum(
    res, segments: PairedSegments, options: MethodOptions, vertical, start_time_s, where, static
):
    """Datum step of :func:`flexion_from_triads`: the lab vertical ``vertical = (up, note)``
    through the triad frames (:mod:`analysis.core.kinematics.vertical`, :mod:`analysis.core.datum.resolve`);
    returns (result with the datum applied, chosen, all)."""
    up, note = vertical
    rate_hz, geom = segments.rate_hz, segments.geometry
    vert = vertical_from_orientations(segments.d_g_a, segments.d_g_b, up, rate_hz, note)
    static_v, select, swhere = None, None, "static"
    if static is not None:
        swhere = static.where
        ta, tb = (simulated_imu(*m, static.rate_hz) for m in (static.thigh, static.shank))
        up_s, note_s = legs_vertical(ta.d_lab_s, tb.d_lab_s, geom.u_a, geom.u_b)
        static_v = vertical_from_orientations(ta.d_lab_s, tb.d_lab_s, up_s, static.rate_hz, note_s)
    if options.static_interval_s is not None:
        swhere = f"{where}:static interval"
        t = float(start_time_s) + np.arange(segments.n_samples) / float(rate_hz)
        select = interval_mask(t, options.static_interval_s, swhere)
    inputs = DatumInputs(
        res.flexion_deg, rate_hz, res.axis_A, res.axis_B, vert, vert, geom, res.motion
    )
    chosen, datums = resolve_datums(
        options.datum, inputs, StandingReference(static_v, select, swhere)
    )
    return apply_datum(res, chosen), chosen, datums


def _imu_datum(res, segments: PairedSegments, time_s, options: MethodOptions, where, static):
    """Datum step of :func:`flexion_from_imus`: the accelerometers' vertical when still, the
    orientation's for the upright gate (:mod:`analysis.core.kinematics.vertical`,
    :mod:`analysis.core.datum.resolve`); ``time_s`` the samples' times (s)."""
    s, rate, geom = segments, segments.rate_hz, segments.geometry
    accelerometers = s.acc_thigh_m_s2 is not None and s.acc_shank_m_s2 is not None
    # with accelerometers, stillness is theirs: the orientation's vertical gives directions only
    tilt = vertical_from_orientations(
        s.d_g_a, s.d_g_b, (0.0, 0.0, 1.0), rate, "orientation (Earth Z up)",
        quiet_test=not accelerometers,
    )  # fmt: skip
    vert = tilt
    if accelerometers:
        vert = vertical_from_accelerometers(
            s.acc_thigh_m_s2, s.acc_shank_m_s2, s.gyro_thigh_rad_s, s.gyro_shank_rad_s, rate
        )
    static_v: Vertical | None = None
    select, swhere = None, "static"
    if static is not None:
        swhere = static.where
        rs, sa, sb = pair_imu_clocks(static.thigh, static.shank, where=swhere)
        if sa.acc_m_s2 is not None and sb.acc_m_s2 is not None:
            static_v = vertical_from_accelerometers(
                sa.acc_m_s2, sb.acc_m_s2, sa.gyro_rad_s, sb.gyro_rad_s, float(rs)
            )
        elif sa.quat_wxyz is not None and sb.quat_wxyz is not None:
            d_sa, d_sb = quat_wxyz_to_matrix(sa.quat_wxyz), quat_wxyz_to_matrix(sb.quat_wxyz)
            static_v = vertical_from_orientations(
                d_sa, d_sb, (0.0, 0.0, 1.0), float(rs), "orientation (Earth Z up)"
            )
        else:
            raise InputError(swhere, "a standing recording needs accelerometers or orientations")
    if options.static_interval_s is not None:
        swhere = f"{where}:static interval"
        select = interval_mask(time_s - time_s[0], options.static_interval_s, swhere)
    inputs = DatumInputs(
        res.flexion_deg, rate, res.axis_A, res.axis_B, vert, tilt, geom, res.motion
    )
    chosen, datums = resolve_datums(
        options.datum, inputs, StandingReference(static_v, select, swhere)
    )
    return apply_datum(res, chosen), chosen, datums


#: the default options (the paper's method with the auto datum)
DEFAULT_OPTIONS = MethodOptions()


def _standing(options: MethodOptions, standing: StaticRecording | None) -> StaticRecording | None:
    """The standing recording of the static datum: ``standing`` when the caller read the one
    ``options.static`` names (a file), else the options' own."""
    return standing if standing is not None else options.static_recording


def flexion_from_triads(
    thigh_mm: Sequence[np.ndarray],
    shank_mm: Sequence[np.ndarray],
    rate_hz: float,
    options: MethodOptions = DEFAULT_OPTIONS,
    *,
    where: str = "markers",
    start_time_s: float = 0.0,
    standing: StaticRecording | None = None,
) -> TriadFlexion:
    """Knee flexion from two marker triads (section 3.3 simulated IMU + section 2 method).

    Parameters
    ----------
    thigh_mm, shank_mm : three (N, 3) marker trajectories each (lab frame, mm, NaN gaps), in
        the order that defines the triad frame (:func:`analysis.core.kinematics.rotations.triad_frame`).
    rate_hz : marker sample rate, Hz.
    options : :class:`analysis.core.options.MethodOptions` (validated when built): ``frame``
        the PCA reference frame ("B", the paper, or "A"); ``axis`` the knee-axis estimator
        (module docstring; ``"olsson"`` uses the triad origins' specific force,
        :func:`analysis.core.axis.olsson.specific_force_from_poses`, as accelerometers); ``datum``
        the absolute-angle datum (:mod:`analysis.core.datum.resolve`), applied after the sign: "auto"
        (from the recording alone), "static" (zero at ``options.static``: a
        :class:`~analysis.core.options.StaticRecording` of the same triads, or an interval
        ``(t0, t1)`` s in the time base ``start_time_s + k / rate_hz``, the CLI's ``time_s``),
        "paper" (eq. 3 as published). The output is wrapped into (-180, 180]; ``datums`` of the
        result holds every datum computed. ``orientation`` must be "onboard" (the triads' own).
    where : name of the input for error messages.
    standing : the standing recording that ``options.static`` names as a file, read by the
        caller (:mod:`analysis.angle`), so the options are built once; None: ``options.static``
        itself.

    Returns a :class:`TriadFlexion` with one output sample per input frame (NaN where a
    marker is missing). Raises InputError when fewer than ``MIN_SAMPLES`` frames have all six
    markers or a datum option does not fit the recording, :class:`analysis.errors.AxisError`
    when the data cannot define an axis.
    """
    if len(thigh_mm) != 3 or len(shank_mm) != 3:
        raise InputError(where, "a triad needs exactly three markers")
    options.check_triads()
    sa = simulated_imu(*thigh_mm, rate_hz)
    sb = simulated_imu(*shank_mm, rate_hz)
    usable = int(
        (
            np.isfinite(sa.gyro_rad_s).all(axis=1)
            & np.isfinite(sb.gyro_rad_s).all(axis=1)
            & np.isfinite(sa.quat_wxyz).all(axis=1)
            & np.isfinite(sb.quat_wxyz).all(axis=1)
        ).sum()
    )
    if usable < MIN_SAMPLES:
        raise InputError(
            where, f"too few usable frames with all six triad markers: {usable} < {MIN_SAMPLES}"
        )
    geom = geometry_from_poses(sa.d_lab_s, sa.origin, sb.d_lab_s, sb.origin)
    vertical = legs_vertical(sa.d_lab_s, sb.d_lab_s, geom.u_a, geom.u_b)
    acc = [
        specific_force_from_poses(s.d_lab_s, s.origin / 1000.0, rate_hz, up_g=vertical[0])
        for s in (sa, sb)
    ]
    segments = PairedSegments.from_quaternions(
        sa.quat_wxyz,
        sb.quat_wxyz,
        sa.gyro_rad_s,
        sb.gyro_rad_s,
        d_g_a=sa.d_lab_s,
        d_g_b=sb.d_lab_s,
        rate_hz=rate_hz,
        acc_thigh_m_s2=acc[0],
        acc_shank_m_s2=acc[1],
        geometry=geom,
        up_g=vertical[0],
    )
    res, quality = _flexion(segments, options, where)
    static = _standing(options, standing)
    res, chosen, datums = _triad_datum(
        res, segments, options, vertical, start_time_s, where, static
    )
    return TriadFlexion(res, sa, sb, geom, usable, options.axis, quality, chosen, datums)


def _orientation_matrices(a: ImuSeries, b: ImuSeries, onboard: OnboardCheck | None, keep: slice):
    """The two sensors' orientation matrices (N, 3, 3) of ``a.quat_wxyz``/``b.quat_wxyz`` (the
    samples ``keep`` of the paired series): the onboard check's own when it left the file's
    quaternions as they are (the same conversion of the same numbers, made once), else
    converted here; and the check without them (the result does not hold them)."""
    if onboard is None or onboard.d_thigh is None or onboard.d_shank is None:
        return quat_wxyz_to_matrix(a.quat_wxyz), quat_wxyz_to_matrix(b.quat_wxyz), onboard
    d_a, d_b = onboard.d_thigh[keep], onboard.d_shank[keep]
    return d_a, d_b, replace(onboard, d_thigh=None, d_shank=None)


def flexion_from_imus(
    thigh: ImuSeries,
    shank: ImuSeries,
    options: MethodOptions = DEFAULT_OPTIONS,
    *,
    span_s: tuple[float, float] | None = None,
    where: str = "imu",
    standing: StaticRecording | None = None,
) -> ImuFlexion:
    """Knee flexion from two measured IMUs (section 3.3 "IMU" + section 2 method).

    The clocks are paired by :func:`pair_imu_clocks`; the orientations come from
    ``options.orientation`` (one of :data:`analysis.core.sensors.orientation.ORIENTATIONS`: the
    sensors' own ``quat_wxyz``, or estimated from the raw signals of all paired samples by
    :func:`analysis.core.sensors.orientation.estimate_orientations`); the method then runs on the
    samples of ``span_s`` (:func:`span_index`; all when None) with the knee axis of
    ``options.axis``; the flexion sign uses the gait rules (shank gyroscope) and the
    accelerometer joint position (docs/sign-rule.md). Returns an :class:`ImuFlexion` (one
    output sample per paired sample in the span). ``options.datum`` and ``options.static``
    (a :class:`~analysis.core.options.StaticRecording` of two :class:`ImuSeries` of a standing
    recording of the same sensors, or an interval in s from the first output sample; or a file,
    read by the caller into ``standing``) as in :func:`flexion_from_triads`; the vertical is the accelerometers' while still. Raises
    InputError (no orientation for ``onboard``, no magnetometer for ``vqf-offline``, too few
    paired samples, a datum option that does not fit the recording) or AxisError.
    """
    if options.orientation == "onboard":
        for name, s in (("thigh", thigh), ("shank", shank)):
            if s.quat_wxyz is None:
                raise InputError(where, f"the {name} sensor has no orientation")
    rate, a, b = pair_imu_clocks(thigh, shank, where=where)
    est = estimate_orientations(a, b, float(rate), options.orientation, where=where)
    keep = span_index(a.time_s, span_s)
    a = replace(a, quat_wxyz=est.q_thigh_wxyz).take(keep)
    b = replace(b, quat_wxyz=est.q_shank_wxyz).take(keep)
    if a.time_s.size < MIN_SAMPLES:
        raise InputError(
            where, f"too few samples inside the span {span_s}: {a.time_s.size} < {MIN_SAMPLES}"
        )
    d_a, d_b, onboard = _orientation_matrices(a, b, est.onboard, keep)
    segments = PairedSegments.from_quaternions(
        a.quat_wxyz,
        b.quat_wxyz,
        a.gyro_rad_s,
        b.gyro_rad_s,
        d_g_a=d_a,
        d_g_b=d_b,
        rate_hz=float(rate),
        acc_thigh_m_s2=a.acc_m_s2,
        acc_shank_m_s2=b.acc_m_s2,
    )
    geom = None  # an orientation-only table: the gait rules decide the sign (docs/sign-rule.md)
    if a.acc_m_s2 is not None and b.acc_m_s2 is not None:
        # the geometry's gyroscope low-pass, made once: the motion classes reuse it when it is
        # theirs (6 Hz both, docs/motion.md)
        lp = lowpassed_pair(
            segments.gyro_thigh_rad_s, segments.gyro_shank_rad_s, ACC_GEOMETRY_LOWPASS_HZ, rate
        )
        segments = replace(segments, gyro_lowpassed=lp)
        geom = geometry_from_accelerometers(segments)
        segments = replace(segments, geometry=geom)
    res, quality = _flexion(segments, options, where)
    static = _standing(options, standing)
    res, chosen, datums = _imu_datum(res, segments, a.time_s, options, where, static)
    return ImuFlexion(
        res,
        a.time_s,
        float(rate),
        geom,
        a,
        b,
        options.orientation,
        dict(est.info),
        options.axis,
        quality,
        est.warnings,
        chosen,
        datums,
        onboard,
    )
