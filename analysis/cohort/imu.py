"""Physics of a strap-on inertial sensor (APDM Opal) on a moving housing.

Paper section 3.3: the Opal records a 3-axis accelerometer (±16 g), gyroscope (±2000 °/s)
and magnetometer (±8 gauss) at 128 Hz. This module turns the generator's exact 1000 Hz
housing pose (rotation sensor→lab, origin in the lab) into those three raw signals:

* gyroscope: the body-frame angular velocity ω_S of the housing. It is computed from the
  rotation series with a 4th-order central finite difference on the rotation vector
  φ_k(s) = log(R_kᵀ R(t_k + s)), whose derivative at s = 0 is exactly ω_S(t_k)
  (2nd-order one-sided/central differences at the two first/last samples);
* accelerometer: the specific force f_S = Rᵀ (p̈ − g) with g = [0, 0, −9.81] m/s² in the
  lab; p̈ from a 4th-order central second difference of the 1000 Hz origin;
* magnetometer: m_S = Rᵀ B(p), B the room field of :mod:`analysis.cohort.magfield`.

The 1000 Hz body-frame signals are low-pass filtered (anti-alias Butterworth, zero phase,
so a sample's timestamp refers to its physical instant; a real sensor's constant group
delay would only add to the synchronisation offset the pipeline estimates anyway) and then
evaluated at the IMU's sample instants by local cubic interpolation. Sensor errors (scale factor,
axis misalignment, turn-on bias, bias random walk, white noise, optional quantisation) are
added at 128 Hz and the outputs are clipped at the full-scale ranges.

Error magnitudes (params/cohort.yaml, section ``imu``) follow the APDM Opal (2017)
datasheet figures (gyroscope noise ≈ 0.05 °/s/√Hz, accelerometer noise ≈ 0.0012 m/s²/√Hz,
magnetometer noise ≈ 0.5 mgauss/√Hz = 0.05 µT/√Hz) and typical consumer MEMS gyroscope
datasheets for turn-on bias (≈ ±1 °/s) and bias instability.

Units: rad/s, m/s², µT; time s (lab clock). Frames: lab Z up; sensor (S) frame = housing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, sosfiltfilt
from scipy.spatial.transform import Rotation

__all__ = [
    "G_LAB_M_S2",
    "STANDARD_GRAVITY_M_S2",
    "body_angular_velocity_rad_s",
    "second_derivative",
    "ideal_signals",
    "antialias",
    "resample",
    "sample_times_s",
    "SensorErrors",
    "draw_sensor_errors",
    "add_sensor_errors",
    "full_scale",
    "saturate_and_quantise",
    "extend_pose",
    "simulate_raw",
]

G_LAB_M_S2 = np.array([0.0, 0.0, -9.81])
STANDARD_GRAVITY_M_S2 = 9.80665


def body_angular_velocity_rad_s(rot: Rotation, fs_hz: float) -> np.ndarray:
    """Body-frame angular velocity (K, 3) rad/s of a uniformly sampled rotation series.

    ``rot`` (K rotations, sensor→lab) sampled at ``fs_hz``. With φ_k(s) = log(R_kᵀ R(t_k+s))
    (rotation vector, body frame of sample k), ω_S(t_k) = φ_k'(0); interior samples use the
    4th-order stencil (φ(−2h) − 8φ(−h) + 8φ(h) − φ(2h)) / 12h, the two samples at each end a
    2nd-order central / one-sided difference. Paper section 3.3 (angular velocity of an IMU);
    Diebel (2006) "Representing attitude", eq. for ω from Ṙ.
    """
    k = len(rot)
    h = 1.0 / fs_hz
    if k < 2:
        return np.zeros((k, 3))
    out = np.empty((k, 3))

    q = rot.as_quat(scalar_first=True)  # (K, 4) w, x, y, z

    def rel(i0: int, i1: int, j: int) -> np.ndarray:
        # rotation vector of q_i* ⊗ q_{i+j} for i in [i0, i1) (body-frame increment)
        a, b = q[i0:i1], q[i0 + j : i1 + j]
        aw, ax, ay, az = a[:, 0], -a[:, 1], -a[:, 2], -a[:, 3]
        bw, bx, by, bz = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
        w = aw * bw - ax * bx - ay * by - az * bz
        v = np.empty((len(w), 3))
        v[:, 0] = aw * bx + bw * ax + ay * bz - az * by
        v[:, 1] = aw * by + bw * ay + az * bx - ax * bz
        v[:, 2] = aw * bz + bw * az + ax * by - ay * bx
        sgn = np.where(w < 0, -1.0, 1.0)
        w = w * sgn
        v *= sgn[:, None]
        nv = np.sqrt(v[:, 0] ** 2 + v[:, 1] ** 2 + v[:, 2] ** 2)
        fac = np.where(nv > 1e-12, 2.0 * np.arctan2(nv, w) / np.maximum(nv, 1e-300), 2.0)
        return v * fac[:, None]

    if k >= 5:
        out[2:-2] = (
            rel(2, k - 2, -2) - 8 * rel(2, k - 2, -1) + 8 * rel(2, k - 2, 1) - rel(2, k - 2, 2)
        ) / (12 * h)
        out[1] = (rel(1, 2, 1) - rel(1, 2, -1))[0] / (2 * h)
        out[-2] = (rel(k - 2, k - 1, 1) - rel(k - 2, k - 1, -1))[0] / (2 * h)
    else:
        for i in range(1, k - 1):
            out[i] = (rel(i, i + 1, 1) - rel(i, i + 1, -1))[0] / (2 * h)
    # ends: 2nd-order one-sided (-3φ(0) + 4φ(h) - φ(2h)) / 2h with φ(0) = 0
    if k >= 3:
        out[0] = (4 * rel(0, 1, 1) - rel(0, 1, 2))[0] / (2 * h)
        out[-1] = -(4 * rel(k - 1, k, -1) - rel(k - 1, k, -2))[0] / (2 * h)
    else:
        out[0] = rel(0, 1, 1)[0] / h
        out[-1] = -rel(k - 1, k, -1)[0] / h
    return out


def second_derivative(x: np.ndarray, fs_hz: float) -> np.ndarray:
    """Second time derivative (K, ...) of a uniformly sampled signal, units of x per s².

    4th-order central stencil (−x₋₂ + 16x₋₁ − 30x₀ + 16x₁ − x₂)/12h² inside, 2nd-order
    (``np.gradient`` twice) at the two end samples. Used for p̈ of the IMU origin (section 3.3).
    """
    x = np.asarray(x, dtype=float)
    h = 1.0 / fs_hz
    out = np.gradient(np.gradient(x, h, axis=0), h, axis=0)
    if x.shape[0] >= 5:
        out[2:-2] = (-x[:-4] + 16 * x[1:-3] - 30 * x[2:-2] + 16 * x[3:-1] - x[4:]) / (12 * h * h)
    return out


def ideal_signals(rot: Rotation, origin_m: np.ndarray, fs_hz: float, field_fn) -> dict:
    """Error-free body-frame signals at the pose sample rate (paper section 3.3).

    Returns ``gyro_rad_s`` = ω_S, ``acc_m_s2`` = Rᵀ(p̈ − g), ``mag_ut`` = Rᵀ B(p), each (K, 3),
    for a pose series ``rot`` (sensor→lab) and ``origin_m`` (K, 3) m at ``fs_hz``;
    ``field_fn(pos_m) -> µT`` is the lab-frame room field.
    """
    acc_lab = second_derivative(origin_m, fs_hz) - G_LAB_M_S2
    return {
        "gyro_rad_s": body_angular_velocity_rad_s(rot, fs_hz),
        "acc_m_s2": rot.inv().apply(acc_lab),
        "mag_ut": rot.inv().apply(field_fn(origin_m)),
    }


def antialias(x: np.ndarray, fs_hz: float, cutoff_hz: float, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass along axis 0 (anti-alias before decimation to 128 Hz).

    ``cutoff_hz`` ≤ 0 returns ``x`` unchanged. Section 3.3 (IMU sampled at 128 Hz).
    """
    if cutoff_hz <= 0 or x.shape[0] < 3 * (2 * order + 1):
        return np.asarray(x, dtype=float)
    sos = butter(order, cutoff_hz, btype="low", fs=fs_hz, output="sos")
    return sosfiltfilt(sos, x, axis=0)


def resample(t_src_s: np.ndarray, x: np.ndarray, t_dst_s: np.ndarray) -> np.ndarray:
    """Local cubic (4-point Lagrange) interpolation of ``x`` (K, ...) from the uniform grid
    ``t_src_s`` to ``t_dst_s`` (s); error O(h⁴), exact at grid points. Section 3.3."""
    x = np.asarray(x, dtype=float)
    k = x.shape[0]
    h = (t_src_s[-1] - t_src_s[0]) / (k - 1)
    u = np.clip((np.asarray(t_dst_s) - t_src_s[0]) / h, 0.0, k - 1.0)
    i = np.clip(np.floor(u).astype(int), 1, k - 3)
    s = (u - i).reshape((-1,) + (1,) * (x.ndim - 1))
    w0 = -s * (s - 1) * (s - 2) / 6
    w1 = (s + 1) * (s - 1) * (s - 2) / 2
    w2 = -(s + 1) * s * (s - 2) / 2
    w3 = (s + 1) * s * (s - 1) / 6
    return w0 * x[i - 1] + w1 * x[i] + w2 * x[i + 1] + w3 * x[i + 2]


def sample_times_s(t_start_s: float, n: int, rate_hz: float, drift_ppm: float) -> np.ndarray:
    """Physical (lab-clock) instants of the IMU samples, s.

    The IMU's oscillator runs fast by ``drift_ppm``: sample k is taken when its own clock reads
    k / rate_hz, i.e. at lab time t_start + k / (rate_hz (1 + drift·1e-6)). Section 3.3.
    """
    return t_start_s + np.arange(n) / (rate_hz * (1.0 + drift_ppm * 1e-6))


@dataclass(frozen=True)
class SensorErrors:
    """Deterministic error parameters of one physical sensor (units rad/s, m/s², µT).

    ``*_matrix`` = (I + diag(scale)) (I + [misalignment]×) applied to the true signal;
    ``gyro_bias_rad_s`` is the turn-on bias of this recording; ``mag_offset_ut`` a small
    residual hard-iron offset after the factory calibration.
    """

    gyro_matrix: np.ndarray
    acc_matrix: np.ndarray
    mag_matrix: np.ndarray
    gyro_bias_rad_s: np.ndarray
    acc_bias_m_s2: np.ndarray
    mag_offset_ut: np.ndarray


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def draw_sensor_errors(rng: np.random.Generator, cfg: dict, *, ideal: bool = False) -> SensorErrors:
    """Draw scale/misalignment/bias errors of one sensor recording from ``cfg`` (params ``imu``).

    ``ideal=True`` returns identity matrices and zero biases. Datasheet sources: see module doc.
    """

    def mat(scale_sd: float, mis_sd_deg: float) -> np.ndarray:
        s = rng.normal(0.0, scale_sd, 3)
        m = rng.normal(0.0, np.deg2rad(mis_sd_deg), 3)
        return (np.eye(3) + np.diag(s)) @ (np.eye(3) + _skew(m))

    g = mat(cfg["gyro_scale_sd"], cfg["misalignment_sd_deg"])
    a = mat(cfg["acc_scale_sd"], cfg["misalignment_sd_deg"])
    m = mat(cfg["mag_scale_sd"], cfg["misalignment_sd_deg"])
    gb = rng.normal(0.0, np.deg2rad(cfg["gyro_turn_on_bias_sd_deg_s"]), 3)
    ab = rng.normal(0.0, cfg["acc_bias_sd_m_s2"], 3)
    mo = rng.normal(0.0, cfg["mag_offset_sd_ut"], 3)
    if ideal:
        eye = np.eye(3)
        z = np.zeros(3)
        return SensorErrors(eye, eye, eye, z, z, z)
    return SensorErrors(g, a, m, gb, ab, mo)


def add_sensor_errors(
    sig: dict,
    errors: SensorErrors,
    rate_hz: float,
    cfg: dict,
    rng: np.random.Generator,
    *,
    noise: bool = True,
) -> dict:
    """Measured = M · true + bias (+ random-walk bias) + white noise, at ``rate_hz``.

    ``sig`` holds ``gyro_rad_s``, ``acc_m_s2``, ``mag_ut`` (N, 3) at the IMU sample instants.
    White-noise standard deviation = density · √(rate/2) (one-sided bandwidth = Nyquist);
    the gyroscope bias random walk has ``gyro_bias_rw_deg_s_rts`` (°/s/√s). Section 3.3.
    Always draws the same random numbers whatever ``noise`` is, so the stream stays aligned.
    """
    n = sig["gyro_rad_s"].shape[0]
    bw = np.sqrt(rate_hz / 2.0)
    ng = rng.standard_normal((n, 3)) * np.deg2rad(cfg["gyro_noise_deg_s_rthz"]) * bw
    na = rng.standard_normal((n, 3)) * cfg["acc_noise_m_s2_rthz"] * bw
    nm = rng.standard_normal((n, 3)) * cfg["mag_noise_ut_rthz"] * bw
    rw = np.cumsum(rng.standard_normal((n, 3)), axis=0) * (
        np.deg2rad(cfg["gyro_bias_rw_deg_s_rts"]) / np.sqrt(rate_hz)
    )
    if not noise:
        ng = na = nm = rw = np.zeros((n, 3))
    return {
        "gyro_rad_s": sig["gyro_rad_s"] @ errors.gyro_matrix.T + errors.gyro_bias_rad_s + rw + ng,
        "acc_m_s2": sig["acc_m_s2"] @ errors.acc_matrix.T + errors.acc_bias_m_s2 + na,
        "mag_ut": sig["mag_ut"] @ errors.mag_matrix.T + errors.mag_offset_ut + nm,
    }


def full_scale(cfg: dict) -> dict:
    """Full-scale ranges from params ``imu``: gyro rad/s, acc m/s², mag µT (1 gauss = 100 µT)."""
    return {
        "gyro_rad_s": np.deg2rad(cfg["gyro_range_deg_s"]),
        "acc_m_s2": cfg["acc_range_g"] * STANDARD_GRAVITY_M_S2,
        "mag_ut": cfg["mag_range_gauss"] * 100.0,
    }


def saturate_and_quantise(sig: dict, cfg: dict) -> dict:
    """Clip each signal at its full-scale range and, if ``adc_bits`` > 0, quantise to the LSB.

    Section 3.3 ranges: accelerometer ±16 g, gyroscope ±2000 °/s, magnetometer ±8 gauss.
    """
    fs = full_scale(cfg)
    bits = int(cfg.get("adc_bits", 0))
    out = {}
    for key, x in sig.items():
        y = np.clip(x, -fs[key], fs[key])
        if bits > 0:
            lsb = 2.0 * fs[key] / 2**bits
            y = np.round(y / lsb) * lsb
        out[key] = y
    return out


def extend_pose(
    t_s: np.ndarray,
    rot: Rotation,
    origin_m: np.ndarray,
    t_start_s: float,
    t_end_s: float,
    fs_hz: float,
):
    """Extend a pose series to cover [t_start_s, t_end_s] by holding the first/last pose.

    The IMU records before the Vicon starts and after it stops (section 3.3 synchronisation);
    the subject sits still on the stool then, so the housing pose is held constant. Returns
    (t_s, rot, origin_m) on a uniform ``fs_hz`` grid that contains the original samples.
    """
    h = 1.0 / fs_hz
    n_pre = max(0, int(np.ceil((t_s[0] - t_start_s) / h)) + 4)
    n_post = max(0, int(np.ceil((t_end_s - t_s[-1]) / h)) + 4)
    t_new = np.concatenate(
        [t_s[0] - h * np.arange(n_pre, 0, -1), t_s, t_s[-1] + h * np.arange(1, n_post + 1)]
    )
    idx = np.concatenate([np.zeros(n_pre, int), np.arange(len(t_s)), np.full(n_post, len(t_s) - 1)])
    return t_new, rot[idx], np.asarray(origin_m)[idx]


def simulate_raw(
    t_pose_s: np.ndarray,
    rot: Rotation,
    origin_m: np.ndarray,
    fs_hz: float,
    t_imu_s: np.ndarray,
    field_fn,
    cutoff_hz: float,
) -> dict:
    """Error-free signals of one sensor at the IMU instants ``t_imu_s`` (lab clock, s).

    Ideal 1000 Hz body-frame signals (:func:`ideal_signals`), anti-alias low-pass
    (:func:`antialias`, ``cutoff_hz``), cubic interpolation at ``t_imu_s``. Section 3.3.
    """
    ideal = ideal_signals(rot, origin_m, fs_hz, field_fn)
    keys = list(ideal)
    stacked = antialias(np.concatenate([ideal[k] for k in keys], axis=1), fs_hz, cutoff_hz)
    out = resample(t_pose_s, stacked, t_imu_s)
    return {k: out[:, 3 * j : 3 * j + 3] for j, k in enumerate(keys)}
