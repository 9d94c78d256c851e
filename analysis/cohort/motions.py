"""Scripted leg motions on both paths, for the tests and the benchmarks (docs/motion.md).

Built independently of the method: a sagittal hip angle, a knee flexion and a heading drive the
bone frames ``R_T = Rz(psi) Ry(-phi)``, ``R_S = R_T Ry(theta)`` (x forward, y left, z up)
along a hip path, evaluated at 1 kHz and decimated; sensors sit at :data:`PLACEMENTS` (lateral
to anterior) with random mounting rotations.

* :func:`make_leg` - a physically coordinated leg for the sign rules (level gait, running, a
  TUG, squats and a sitting-dominated trial);
* :func:`make_motion` - one scripted motion of :data:`MOTIONS` (sit-to-stand at three speeds,
  squats, jumps, running and sprinting, walking, turning, a TUG, cycling) on both paths: marker
  triads and IMUs, with the truth windows of its motion classes (:func:`truth_labels`).

``bench/motion_eval.py`` and ``tests/synthetic.py`` read them from here.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.core.kinematics.rotations import matrix_to_quat_wxyz
from analysis.core.sensors.imu import ImuSeries

__all__ = [
    "G_M_S2",
    "rot_x",
    "rot_y",
    "rot_z",
    "FINE_HZ",
    "PLACEMENTS",
    "smooth",
    "bump",
    "gait_angles",
    "activity",
    "make_leg",
    "MOTIONS",
    "TRIAD_M",
    "ANKLE_M",
    "STAND_KNEE_DEG",
    "STAND_HIP_DEG",
    "minjerk",
    "knots",
    "vertical_path",
    "chain_hip",
    "STS_RISE_S",
    "STS_SHANK_LEAN_DEG",
    "STS_SEAT_OFF",
    "sts_posture",
    "SQUAT_DEPTH_DEG",
    "CMJ_FLIGHT_S",
    "DROP_BOX_M",
    "DROP_REBOUND_V_M_S",
    "DROP_FORWARD_M_S",
    "RUNNING",
    "running_angles",
    "running_height",
    "TUG_PLAN",
    "make_motion",
    "truth_labels",
]

#: the scripts' gravity, m/s^2 (the value the tests' synthetic data were built with)
G_M_S2 = 9.81


def rot_x(a):
    """Rotation matrices (..., 3, 3) about x by the angles ``a`` (rad)."""
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2
    )


def rot_y(a):
    """Rotation matrices (..., 3, 3) about y by the angles ``a`` (rad)."""
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2
    )


def rot_z(a):
    """Rotation matrices (..., 3, 3) about z by the angles ``a`` (rad)."""
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


FINE_HZ = 1000.0

L_THIGH_M, L_SHANK_M = 0.42, 0.42

PLACEMENTS = {  # (thigh sensor rel. knee in thigh frame, shank sensor rel. knee), right leg, m
    "lateral": ((0.01, -0.08, 0.20), (0.01, -0.06, -0.15)),
    "anterior-both": ((0.08, -0.01, 0.20), (0.035, -0.01, -0.15)),
    "anterior-thigh": ((0.08, -0.01, 0.20), (0.01, -0.06, -0.15)),
}


def smooth(x):
    """0 -> 1 smooth step on [0, 1]."""
    x = np.clip(x, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * x)


def bump(ph, mu, sig):
    d = (ph - mu + 0.5) % 1.0 - 0.5
    return np.exp(-0.5 * (d / sig) ** 2)


def gait_angles(ph, run=False):
    """(hip deg, knee deg) over the stride phase (0 = heel strike)."""
    if run:
        knee = 12 + 25 * bump(ph, 0.2, 0.07) + 95 * bump(ph, 0.68, 0.11)
        hip = 15 + 30 * np.cos(2 * np.pi * (ph - 0.85))
    else:
        knee = 4 + 12 * bump(ph, 0.15, 0.06) + 55 * bump(ph, 0.72, 0.09)
        hip = 10 + 20 * np.cos(2 * np.pi * (ph - 0.87))
    return hip, knee


def activity(kind, t):
    """hip angle (deg), knee angle (deg), heading (rad), forward speed (m/s), hip height (m)."""
    z = np.zeros_like(t)
    if kind in ("gait", "running", "treadmill"):
        f = 1.4 if kind == "running" else 0.9
        hip, knee = gait_angles((f * t) % 1.0, run=kind == "running")
        v = {"running": 3.5, "gait": 1.2, "treadmill": 0.0}[kind] + z
        return hip, knee, z, v, 0.9 + 0.02 * np.cos(4 * np.pi * f * t)
    if kind == "squat":
        knee = 50 - 50 * np.cos(2 * np.pi * 0.4 * t)
        return 0.7 * knee, knee, z, z, 0.9 - 0.35 * (knee / 100)
    if kind == "sitting":  # seated, thigh horizontal, knee extensions 90 -> 20 deg
        cyc = (t % 6.0) / 6.0
        ext = smooth((cyc - 0.5) / 0.15) - smooth((cyc - 0.75) / 0.15)
        knee = 90 - 70 * ext + 2 * np.sin(2 * np.pi * 0.3 * t)
        # the thigh rocks a little on the seat (lifts with each extension, shifts posture)
        hip = 90 + 6 * ext + 3 * np.sin(2 * np.pi * 0.45 * t)
        return hip, knee, z, z, 0.5 + z
    if kind == "tug":
        # 0-3 s sit, 3-5 s rise, 5-9 walk, 9-11 turn while walking, 11-15 walk back,
        # 15-16.5 turn in place, 16.5-18.5 sit down, 18.5-21 sit
        walk = smooth((t - 4.75) / 0.5) - smooth((t - 14.75) / 0.5)  # gait starts smoothly
        rise = smooth((t - 3) / 2)
        sit = smooth((t - 16.5) / 2)
        up = rise - sit
        hip_g, knee_g = gait_angles((0.9 * (t - 5)) % 1.0)
        knee = (1 - up) * 90 + up * (5 + walk * (knee_g - 5))
        hip = (1 - up) * 90 + up * (10 * (1 - walk) + walk * hip_g)
        psi = np.pi * smooth((t - 9) / 2) + np.pi * smooth((t - 15) / 1.5)
        v = 1.0 * smooth((t - 5) / 0.5) * (1 - smooth((t - 14.5) / 0.5)) + 0.3 * up
        v = v * (1 - smooth((t - 15) / 0.3)) + 0.0
        return hip, knee, psi, v, 0.5 + 0.4 * up
    raise ValueError(kind)


def _place_sensors(knee, r_t, r_s, placement, side, rng):
    """Sensor positions (N, 3) m and orientations (N, 3, 3) sensor -> lab of the two housings
    at :data:`PLACEMENTS` (mirrored for the left leg), with random mounting rotations drawn
    from ``rng`` (thigh first)."""
    mirror = np.array([1.0, -1.0 if side == "L" else 1.0, 1.0])
    ra, rb = (np.asarray(x) * mirror for x in PLACEMENTS[placement])
    p_a, p_b = knee + r_t @ ra, knee + r_s @ rb
    m_a = Rotation.random(random_state=rng.integers(2**31)).as_matrix()
    m_b = Rotation.random(random_state=rng.integers(2**31)).as_matrix()
    return p_a, p_b, r_t @ m_a, r_s @ m_b


def _sensor_signals(knee, frames, rates, placement, side, rng, rate_hz):
    """The two housings' signals on the 1 kHz grid decimated to ``rate_hz``: ``({rate_hz,
    d_g_a, d_g_b, gyro_a, gyro_b, acc_a, acc_b, p_a, p_b}, slice)`` from the bone frames
    ``frames = (r_t, r_s)`` (N, 3, 3), the knee centre (N, 3) m and the segments' angular
    velocities ``rates = (w_t_g, w_s_g)`` (N, 3) rad/s in the lab frame."""
    (r_t, r_s), (w_t_g, w_s_g) = frames, rates
    dt = 1.0 / FINE_HZ
    p_a, p_b, d_g_a, d_g_b = _place_sensors(knee, r_t, r_s, placement, side, rng)
    step = int(round(FINE_HZ / rate_hz))
    sl = slice(0, None, step)
    out = dict(
        rate_hz=FINE_HZ / step,
        d_g_a=d_g_a[sl],
        d_g_b=d_g_b[sl],
        gyro_a=np.einsum("kji,kj->ki", d_g_a, w_t_g)[sl],
        gyro_b=np.einsum("kji,kj->ki", d_g_b, w_s_g)[sl],
        acc_a=_specific_force(p_a, d_g_a, dt)[sl],
        acc_b=_specific_force(p_b, d_g_b, dt)[sl],
        p_a=p_a[sl],
        p_b=p_b[sl],
    )
    return out, sl


def _specific_force(p, d, dt):
    """Specific force (N, 3) m/s^2 in the sensor frame from positions ``p`` (N, 3) m sampled
    every ``dt`` s (second differences) plus gravity, rotated by ``d`` (N, 3, 3) sensor -> lab."""
    acc = np.gradient(np.gradient(p, dt, axis=0), dt, axis=0) + G_M_S2 * np.array([0.0, 0.0, 1.0])
    return np.einsum("kji,kj->ki", d, acc)


def make_leg(kind, placement="lateral", *, side="R", duration_s=None, rate_hz=100.0, seed=0):
    """Physically coordinated leg: dict with quats, matrices, gyros, specific forces, positions."""
    duration_s = duration_s or (21.0 if kind == "tug" else 20.0)
    rng = np.random.default_rng(seed)
    tf = np.arange(int(round(duration_s * FINE_HZ))) / FINE_HZ
    hip_deg, knee_deg, psi, v, height = activity(kind, tf)
    phi, th = np.deg2rad(hip_deg), np.deg2rad(knee_deg)
    r_t = rot_z(psi) @ rot_y(-phi)
    r_s = r_t @ rot_y(th)
    left = np.stack([-np.sin(psi), np.cos(psi), 0 * psi], -1)
    up = np.array([0.0, 0.0, 1.0])
    dt = 1.0 / FINE_HZ
    w_t_g = np.gradient(psi, dt)[:, None] * up - np.gradient(phi, dt)[:, None] * left
    w_s_g = w_t_g + np.gradient(th, dt)[:, None] * left
    fwd = np.stack([np.cos(psi), np.sin(psi), 0 * psi], -1)
    hip = np.cumsum(v[:, None] * fwd, axis=0) * dt
    hip[:, 2] = height
    knee = hip + r_t @ np.array([0.0, 0.0, -L_THIGH_M])
    sensors, sl = _sensor_signals(knee, (r_t, r_s), (w_t_g, w_s_g), placement, side, rng, rate_hz)
    out = dict(theta_deg=knee_deg[sl], **sensors)
    out["q_a"] = matrix_to_quat_wxyz(out["d_g_a"])
    out["q_b"] = matrix_to_quat_wxyz(out["d_g_b"])
    return out


# ============================================================================================
# Motions beyond gait on both paths (issue 18): scripted kinematics -> marker triads and IMUs
# ============================================================================================
#: the motions of :func:`make_motion` (name -> what), each documented in its script below
MOTIONS = (
    "sts-slow",
    "sts-normal",
    "sts-fast",
    "squat-90",
    "squat-120",
    "cmj",
    "drop-jump",
    "run-2.5",
    "run-3.5",
    "run-5.0",
    "sprint-9",
    "walk",
    "walk-backward",
    "turn-in-place",
    "tug",
    "cycling",
)

#: triad markers in the housing frame, m (the cohort's layout, docs/architecture.md)
TRIAD_M = np.array([[0.025, -0.018, 0.014], [-0.025, -0.018, 0.014], [0.0, 0.022, 0.014]])

#: ankle height above the floor (m) and quiet-standing knee flexion (deg) of the scripts
ANKLE_M = 0.08
STAND_KNEE_DEG = 3.0
STAND_HIP_DEG = 2.0


def minjerk(v):
    """Minimum-jerk ramp 0 -> 1 on [0, 1] (Flash & Hogan 1985), clipped outside; C2."""
    v = np.clip(v, 0.0, 1.0)
    return v * v * v * (10.0 + v * (-15.0 + 6.0 * v))


def knots(t, times, values):
    """Piecewise minimum-jerk interpolation through (time, value) knots (rest at each knot)."""
    out = np.full_like(t, float(values[0]))
    for i in range(len(times) - 1):
        out += (values[i + 1] - values[i]) * minjerk((t - times[i]) / (times[i + 1] - times[i]))
    return out


def _quintic(t, t0, t1, s0, s1):
    """C2 quintic Hermite on [t0, t1] through states s = (z, v, a); (value, mask) on t."""
    h = t1 - t0
    z0, v0, a0 = s0
    z1, v1, a1 = s1
    # coefficients of z(u h) in u = (t - t0) / h
    c0, c1, c2 = z0, v0 * h, 0.5 * a0 * h * h
    d = z1 - (c0 + c1 + c2)
    e = (v1 - v0 - a0 * h) * h
    f = (a1 - a0) * h * h
    c3 = 10 * d - 4 * e + 0.5 * f
    c4 = -15 * d + 7 * e - f
    c5 = 6 * d - 3 * e + 0.5 * f
    u = (t - t0) / h
    m = (t >= t0) & (t < t1)
    return c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5)))), m


def vertical_path(t, pieces, z_end):
    """Hip height (m) from pieces ``(t0, t1, s0, s1)`` (C2 quintics, s = (z, v, a)) and
    ballistic flights ``(t0, t1, "flight", (z0, v0))`` (z'' = -g exactly); ``z_end`` after."""
    z = np.full_like(t, float(z_end))
    first = pieces[0]
    z[t < first[0]] = first[2][0]
    for p in pieces:
        if p[2] == "flight":
            z0, v0 = p[3]
            m = (t >= p[0]) & (t < p[1])
            dt = t[m] - p[0]
            z[m] = z0 + v0 * dt - 0.5 * G_M_S2 * dt * dt
        else:
            zz, m = _quintic(t, *p)
            z[m] = zz[m]
    return z


def chain_hip(hip_deg, knee_deg):
    """Hip position relative to a planted ankle (x forward, z up; m) for thigh pitch ``hip_deg``
    and knee flexion ``knee_deg``: ankle = hip + L_T (sin phi, -cos phi) + L_S (sin b, -cos b),
    shank pitch b = phi - theta (the bone frames of :func:`make_leg`)."""
    phi, beta = np.deg2rad(hip_deg), np.deg2rad(hip_deg - knee_deg)
    x = -(L_THIGH_M * np.sin(phi) + L_SHANK_M * np.sin(beta))
    z = ANKLE_M + L_THIGH_M * np.cos(phi) + L_SHANK_M * np.cos(beta)
    return x, z


def _sway(t, seed, deg=0.3):
    """Quiet-stance postural sway (deg): two slow sines, 0.1-0.4 Hz, ~``deg`` amplitude."""
    r = np.random.default_rng(seed)
    p1, p2 = r.uniform(0, 2 * np.pi, 2)
    return deg * (0.7 * np.sin(2 * np.pi * 0.23 * t + p1) + 0.5 * np.sin(2 * np.pi * 0.11 * t + p2))


def _still(knee_deg):
    """Weight of the postural sway: 1 with the knee at its standing flexion, fading out
    smoothly (C2) over the first 5 deg of flexion."""
    return minjerk((STAND_KNEE_DEG + 5.0 - knee_deg) / 5.0)


class _Script:
    """One scripted motion on the fine grid: thigh pitch, knee flexion (deg), heading (rad),
    hip path (m, lab, Z up) and the truth windows ``(start_s, end_s, label)``."""

    def __init__(self, t, hip_deg, knee_deg, psi, hip_xyz, windows, params):
        self.t, self.hip_deg, self.knee_deg, self.psi = t, hip_deg, knee_deg, psi
        self.hip_xyz, self.windows, self.params = hip_xyz, list(windows), dict(params)


def _planted(t, hip_deg, knee_deg, windows, params, x0=0.0, z_extra=None):
    """A script whose ankle stays planted at x0 (hip from :func:`chain_hip`)."""
    x, z = chain_hip(hip_deg, knee_deg)
    if z_extra is not None:
        z = z + z_extra
    xyz = np.column_stack([x0 + x, np.zeros_like(t), z])
    return _Script(t, hip_deg, knee_deg, np.zeros_like(t), xyz, windows, params)


# --------------------------------------------------------------------------- sit-to-stand
#: rise durations (s) of the sit-to-stand motions: slow, normal and fast. Normal rises of
#: healthy adults take ~1-2 s (Janssen et al. 2002, Phys Ther 82:866, review); 3 s is a slow,
#: deliberate rise, 0.8 s a fast one (the "FAST" trials of issue 18). The sit takes 1.2x.
STS_RISE_S = {"sts-slow": 3.0, "sts-normal": 1.5, "sts-fast": 0.8}
#: seated thigh pitch / knee flexion (deg): thigh ~horizontal, knee ~90 on a standard chair
#: (Schenkman et al. 1990, Phys Ther 70:638; Janssen et al. 2002)
SEAT_HIP_DEG, SEAT_KNEE_DEG = 88.0, 92.0
#: forward shank rotation (ankle dorsiflexion) before seat-off, deg (engineering value, the
#: knee moves forward over the feet in the flexion-momentum phase, Schenkman et al. 1990)
STS_SHANK_LEAN_DEG = 15.0
#: seat-off at this fraction of the rise (the thigh stays on the seat before it; Schenkman
#: et al. 1990 put the end of the flexion-momentum phase at about a third of the rise)
STS_SEAT_OFF = 0.3


def _bell(v):
    v = np.clip(v, 0.0, 1.0)
    return 64.0 * (v * (1.0 - v)) ** 3


def sts_posture(t, rises, sits):
    """Thigh pitch and shank pitch (deg) of a seated start with rises at ``rises`` and sits at
    ``sits`` (lists of (t0, duration)): the thigh leaves the seat at :data:`STS_SEAT_OFF`
    of the rise and turns upright by a minimum-jerk ramp; the shank leans forward before
    seat-off and returns; a sit is the time-reversed rise."""
    level, lean = np.zeros_like(t), np.zeros_like(t)
    for t0, d in rises:
        u = (t - t0) / d
        level += minjerk((u - STS_SEAT_OFF) / (1 - STS_SEAT_OFF))
        lean += _bell(u / (2 * STS_SEAT_OFF + 0.1))
    for t0, d in sits:
        u = 1.0 - (t - t0) / d
        level -= 1.0 - minjerk((u - STS_SEAT_OFF) / (1 - STS_SEAT_OFF))
        lean += _bell(u / (2 * STS_SEAT_OFF + 0.1))
    phi = SEAT_HIP_DEG + (STAND_HIP_DEG - SEAT_HIP_DEG) * level
    beta = (SEAT_HIP_DEG - SEAT_KNEE_DEG) * (1 - level) + (STAND_HIP_DEG - STAND_KNEE_DEG) * level
    return phi, beta - STS_SHANK_LEAN_DEG * lean, level


def _sts_script(kind, seed):
    rise = STS_RISE_S[kind]
    sit = 1.2 * rise
    cur, rises, sits, win = 3.0, [], [], [(0.0, 3.0, "sitting")]
    for _ in range(2):
        rises.append((cur, rise))
        win.append((cur, cur + rise, "sit-to-stand"))
        cur += rise
        win.append((cur, cur + 3.0, "quiet-standing"))
        cur += 3.0
        sits.append((cur, sit))
        win.append((cur, cur + sit, "stand-to-sit"))
        cur += sit
        win.append((cur, cur + 3.0, "sitting"))
        cur += 3.0
    t = np.arange(int(round(cur * FINE_HZ))) / FINE_HZ
    phi, beta, level = sts_posture(t, rises, sits)
    phi = phi + level * _sway(t, seed)
    return _planted(t, phi, phi - beta, win, {"rise_s": rise, "sit_s": sit})


# --------------------------------------------------------------------------------- squats
#: squat depth (knee flexion, deg), descent and ascent 1.2 s each, 2.5 s standing between;
#: the shank leans forward 0.3 deg per deg of knee flexion (ankle dorsiflexion: ~27 deg at a
#: 90-deg squat), the thigh pitch is knee + shank pitch (63 deg at 90, 84 deg, ~horizontal, at
#: 120). Engineering values: a parallel squat brings the thigh horizontal at ~110-120 deg.
SQUAT_DEPTH_DEG = {"squat-90": 90.0, "squat-120": 120.0}


def _squat_script(kind, seed):
    depth = SQUAT_DEPTH_DEG[kind]
    times, vals, win, cur = [0.0], [STAND_KNEE_DEG], [], 3.0
    win.append((0.0, cur, "quiet-standing"))
    for _ in range(3):
        times += [cur, cur + 1.2, cur + 1.4, cur + 2.6]
        vals += [STAND_KNEE_DEG, depth, depth, STAND_KNEE_DEG]
        win.append((cur, cur + 2.6, "squat"))
        win.append((cur + 2.6, cur + 5.1, "quiet-standing"))
        cur += 5.1
    cur += 0.5
    t = np.arange(int(round(cur * FINE_HZ))) / FINE_HZ
    knee = knots(t, times, vals)
    beta = -1.0 - 0.3 * (knee - STAND_KNEE_DEG)
    phi = knee + beta + _still(knee) * _sway(t, seed)
    return _planted(t, phi, knee, win, {"depth_deg": depth})


# ---------------------------------------------------------------------------------- jumps
#: countermovement jump (Bobbert et al. 1996, Med Sci Sports Exerc 28:1402, and the drop
#: jumps of Bobbert, Huijing & van Ingen Schenau 1987, Med Sci Sports Exerc 19:332): a
#: countermovement to ~85 deg of knee flexion in 0.55 s, push-off 0.3 s to take-off with the
#: knee nearly straight (5 deg) and the heels raised (hip 7.5 cm above standing), a ballistic
#: flight of 0.5 s (hip path z'' = -g exactly: ~30 cm jump height), the knee flexing to 25 deg
#: for touch-down, landing to ~70 deg in 0.3 s (the hip decelerates from -2.45 m/s: the
#: landing impact), recovery to standing in 0.9 s. Engineering values inside those papers'
#: ranges; the hip path is C2 (quintic pieces), the angles minimum-jerk between key poses.
CMJ_FLIGHT_S = 0.5
#: drop jump from a box (Bobbert et al. 1987: 20-60 cm): 0.40 m, a step-off of 0.12 s into a
#: ballistic fall, a countermovement landing to 80 deg, a rebound flight of 0.47 s.
DROP_BOX_M = 0.40
DROP_REBOUND_V_M_S = 2.3


def _cmj_pieces(ts, z_s):
    """Hip pieces, key times and key poses (knee, thigh) of one countermovement jump."""
    k1, k2 = ts + 0.55, ts + 0.85
    k3 = k2 + CMJ_FLIGHT_S
    k4, k5 = k3 + 0.3, k3 + 1.2
    z_to, v0 = z_s + 0.075, 0.5 * G_M_S2 * CMJ_FLIGHT_S
    pieces = [
        (ts, k1, (z_s, 0.0, 0.0), (z_s - 0.235, 0.0, 9.0)),
        (k1, k2, (z_s - 0.235, 0.0, 9.0), (z_to, v0, -G_M_S2)),
        (k2, k3, "flight", (z_to, v0)),
        (k3, k4, (z_to, -v0, -G_M_S2), (z_s - 0.16, 0.0, 5.0)),
        (k4, k5, (z_s - 0.16, 0.0, 5.0), (z_s, 0.0, 0.0)),
    ]
    poses = [
        (ts, STAND_KNEE_DEG, STAND_HIP_DEG),
        (k1, 85.0, 55.0),
        (k2, 5.0, -3.0),
        (k3, 25.0, 20.0),
        (k4, 70.0, 45.0),
        (k5, STAND_KNEE_DEG, STAND_HIP_DEG),
    ]
    return pieces, poses, (k2, k3), k5


def _drop_pieces(ts, z_s):
    """Hip pieces, poses and flights of one drop jump from a :data:`DROP_BOX_M` box."""
    z_box, h = z_s + DROP_BOX_M, 0.12
    s1 = (z_box - G_M_S2 * h * h / 6.0, -G_M_S2 * h / 2.0)  # gravity ramped in over h
    z_td = z_s + 0.06
    tau = (s1[1] + np.sqrt(s1[1] ** 2 + 2 * G_M_S2 * (s1[0] - z_td))) / G_M_S2
    t_td = ts + h + tau
    v_td = s1[1] - G_M_S2 * tau
    t_bot, t_to = t_td + 0.22, t_td + 0.47
    flight = 2 * DROP_REBOUND_V_M_S / G_M_S2
    t_td2 = t_to + flight
    t_bot2, t_end = t_td2 + 0.3, t_td2 + 1.2
    z_to = z_s + 0.07
    pieces = [
        (ts, ts + h, (z_box, 0.0, 0.0), (s1[0], s1[1], -G_M_S2)),
        (ts + h, t_td, "flight", s1),
        (t_td, t_bot, (z_td, v_td, -G_M_S2), (z_s - 0.22, 0.0, 15.0)),
        (t_bot, t_to, (z_s - 0.22, 0.0, 15.0), (z_to, DROP_REBOUND_V_M_S, -G_M_S2)),
        (t_to, t_td2, "flight", (z_to, DROP_REBOUND_V_M_S)),
        (t_td2, t_bot2, (z_to, -DROP_REBOUND_V_M_S, -G_M_S2), (z_s - 0.18, 0.0, 8.0)),
        (t_bot2, t_end, (z_s - 0.18, 0.0, 8.0), (z_s, 0.0, 0.0)),
    ]
    poses = [
        (ts, STAND_KNEE_DEG, STAND_HIP_DEG),
        (ts + h, 8.0, 5.0),
        (t_td, 20.0, 15.0),
        (t_bot, 80.0, 50.0),
        (t_to, 8.0, -3.0),
        (t_td2, 25.0, 20.0),
        (t_bot2, 65.0, 40.0),
        (t_end, STAND_KNEE_DEG, STAND_HIP_DEG),
    ]
    return pieces, poses, ((ts + h, t_td), (t_to, t_td2)), t_end, t_td


#: forward speed off the box (m/s): reached over the 0.42 s before the feet leave it, kept
#: through the fall (ballistic), lost over the first 0.22 s of the landing
DROP_FORWARD_M_S = 0.8


def _drop_forward(t, ts, t_td):
    """Forward hip path (m) of the drop jump stepping off at ``ts``, landing at ``t_td``."""
    v, h0, h1 = DROP_FORWARD_M_S, 0.3, 0.12
    x1 = 0.5 * v * (h0 + h1)
    x_td = x1 + v * (t_td - ts - h1)
    pieces = [
        (ts - h0, ts + h1, (0.0, 0.0, 0.0), (x1, v, 0.0)),
        (ts + h1, t_td, (x1, v, 0.0), (x_td, v, 0.0)),
        (t_td, t_td + 0.22, (x_td, v, 0.0), (x_td + 0.5 * v * 0.22, 0.0, 0.0)),
    ]
    return vertical_path(t, pieces, x_td + 0.5 * v * 0.22)


def _jump_script(kind, seed):
    z_s = float(chain_hip(STAND_HIP_DEG, STAND_KNEE_DEG)[1])
    reps = 2 if kind == "cmj" else 1  # one drop jump: the subject ends on the floor
    pieces, poses, win, flights, cur, t_td = [], [], [], [], 3.0, None
    for _ in range(reps):
        if kind == "cmj":
            p, q, fl, end = _cmj_pieces(cur, z_s)
            fl = (fl,)
        else:
            p, q, fl, end, t_td = _drop_pieces(cur, z_s)
        win += [(win[-1][1] if win else 0.0, cur, "quiet-standing"), (cur, end, "jump")]
        pieces, poses, flights = pieces + p, poses + q, flights + list(fl)
        cur = end + 3.0
    win.append((win[-1][1], cur, "quiet-standing"))
    t = np.arange(int(round(cur * FINE_HZ))) / FINE_HZ
    z = vertical_path(t, pieces, z_s)
    key_t = [0.0] + [p[0] for p in poses]
    knee = knots(t, key_t, [STAND_KNEE_DEG] + [p[1] for p in poses])
    phi = knots(t, key_t, [STAND_HIP_DEG] + [p[2] for p in poses])
    phi = phi + _still(knee) * _sway(t, seed)
    x = np.zeros_like(t) if t_td is None else _drop_forward(t, 3.0, t_td)
    xyz = np.column_stack([x, np.zeros_like(t), z])
    params = {"flights_s": tuple(flights), "box_m": DROP_BOX_M if kind == "drop-jump" else 0.0}
    return _Script(t, phi, knee, np.zeros_like(t), xyz, win, params)


# -------------------------------------------------------------------------------- running
#: running at four speeds (m/s): cadence (steps/min), ground contact (s), knee flexion (deg:
#: stride minimum, stance peak, swing peak) and hip (deg: peak flexion, peak extension).
#: Engineering values inside the ranges of the running literature, not fitted to a data set:
#: cadence rises slowly with speed in distance running (~160-180 steps/min at 2.5-5 m/s) and
#: sharply in sprinting (~4.3 steps/s at ~9 m/s; Weyand et al. 2000, J Appl Physiol 89:1991,
#: who also give ~0.1 s contact at top speed); stance flexion ~40 deg and swing flexion ~90 deg
#: in running, more in sprinting (Novacheck 1998, Gait Posture 7:77); the stride minimum
#: (toe-off / terminal swing) 10-22 deg, rising with speed (issue 18's premise, within
#: Novacheck's 15-20 deg at foot strike and toe-off). The speeds are those of Fukuchi et al.
#: 2017 (PeerJ 5:e3298: 2.5, 3.5, 4.5 m/s) and Schache et al. 2011 (Med Sci Sports Exerc
#: 43:1260: 3.5, 5.0, 7.0, 8.95 m/s).
RUNNING = {
    "run-2.5": dict(
        speed=2.5, cadence=160.0, contact=0.30, knee=(10.0, 38.0, 88.0), hip=(30.0, -10.0)
    ),
    "run-3.5": dict(
        speed=3.5, cadence=168.0, contact=0.25, knee=(13.0, 40.0, 98.0), hip=(35.0, -12.0)
    ),
    "run-5.0": dict(
        speed=5.0, cadence=180.0, contact=0.19, knee=(17.0, 42.0, 110.0), hip=(45.0, -15.0)
    ),
    "sprint-9": dict(
        speed=9.0, cadence=260.0, contact=0.11, knee=(22.0, 45.0, 125.0), hip=(65.0, -20.0)
    ),
}


def running_angles(ph, duty, knee, hip):
    """Knee and thigh pitch (deg) over the stride phase ``ph`` (0 = foot strike) of a run with
    stance fraction ``duty``: the stride minimum ``knee[0]`` plus a stance bump to ``knee[1]``
    at mid-stance and a swing bump to ``knee[2]``; the hip a sinusoid peaking late in swing."""
    k_min, k_st, k_sw = knee
    swing_mid = duty + 0.45 * (1 - duty)
    k = (
        k_min
        + (k_st - k_min) * bump(ph, duty / 2, duty / 4)
        + (k_sw - k_min) * bump(ph, swing_mid, 0.15 * (1 - duty))
    )
    h_fl, h_ex = hip
    phase_peak = duty + 0.7 * (1 - duty)
    h = 0.5 * (h_fl + h_ex) + 0.5 * (h_fl - h_ex) * np.cos(2 * np.pi * (ph - phase_peak))
    return h, k


def running_height(t, stride_s, contact_s, mean_m=0.95):
    """Hip height (m) of a run: free fall (z'' = -g) between contacts, a half-sine push of the
    two feet's contacts (each ``contact_s`` long, one per half stride) whose impulse balances
    gravity over each step; the hip's vertical oscillation follows (zero-mean velocity)."""
    step = stride_s / 2.0
    ph = (t % step) / step
    dt = t[1] - t[0]
    c = contact_s / step
    push = np.where(ph < c, np.sin(np.pi * ph / c), 0.0) * G_M_S2 * step * np.pi / (2 * contact_s)
    a = push - G_M_S2
    a = a - a.mean()  # exactly balanced over the recording (whole steps)
    v = np.cumsum(a) * dt
    v = v - v.mean()
    z = np.cumsum(v) * dt
    return mean_m + z - z.mean()


def _running_script(kind, seed):
    p = RUNNING[kind]
    stride = 120.0 / p["cadence"]
    n_strides = int(np.ceil(10.0 / stride))
    dur = n_strides * stride
    t = np.arange(int(round(dur * FINE_HZ))) / FINE_HZ
    ph = (t / stride) % 1.0
    hip, knee = running_angles(ph, p["contact"] / stride, p["knee"], p["hip"])
    z = running_height(t, stride, p["contact"])
    xyz = np.column_stack([p["speed"] * t, np.zeros_like(t), z])
    params = dict(p, stride_s=stride, min_flexion_deg=float(knee.min()))
    return _Script(t, hip, knee, np.zeros_like(t), xyz, [(0.0, dur, "running")], params)


# -------------------------------------------------------------------------------- walking
#: level walking (Perry & Burnfield 2010): the stride of :func:`gait_angles` (knee ~4 deg at
#: the stride minimum, 16 loading response, 59 swing), 0.9 Hz stride (108 steps/min), 1.2 m/s,
#: between 2.5 s of quiet standing at each end; gait starts and stops over 1 s.
WALK_STRIDE_HZ, WALK_SPEED_M_S = 0.9, 1.2


def _gait_mix(t, e, phase_t0, hip0, knee0):
    """Standing posture blended with the gait stride by the gait amplitude ``e`` (0..1)."""
    hip_g, knee_g = gait_angles((WALK_STRIDE_HZ * (t - phase_t0)) % 1.0)
    return hip0 + e * (hip_g - hip0), knee0 + e * (knee_g - knee0)


def _walk_script(kind, seed):
    t = np.arange(int(round(16.0 * FINE_HZ))) / FINE_HZ
    e = minjerk((t - 2.5) / 1.0) * (1 - minjerk((t - 12.5) / 1.0))
    hip, knee = _gait_mix(t, e, 2.5, STAND_HIP_DEG, STAND_KNEE_DEG)
    hip = hip + (1 - e) * _sway(t, seed)
    z_s = float(chain_hip(STAND_HIP_DEG, STAND_KNEE_DEG)[1])
    z = z_s + e * (-0.02 + 0.02 * np.cos(4 * np.pi * WALK_STRIDE_HZ * (t - 2.5)))
    x = np.cumsum(WALK_SPEED_M_S * e) / FINE_HZ
    xyz = np.column_stack([x, np.zeros_like(t), z])
    win = [(0.0, 2.5, "quiet-standing"), (2.5, 13.5, "walking"), (13.5, 16.0, "quiet-standing")]
    s = _Script(t, hip, knee, np.zeros_like(t), xyz, win, {"speed_m_s": WALK_SPEED_M_S})
    if kind == "walk-backward":  # backward walking as the time reversal of forward walking
        # (Winter, Pluck & Yang 1989, J Mot Behav 21:291: the joint patterns are close to it)
        s = _Script(
            t,
            hip[::-1],
            knee[::-1],
            s.psi,
            xyz[::-1],
            [(16.0 - b, 16.0 - a, lab) for a, b, lab in win[::-1]],
            s.params,
        )
    return s


# -------------------------------------------------------------------------------- turning
#: turning in place: 180 deg in 2.4 s (75 deg/s mean), with two steps of this leg (knee
#: +30 deg, hip +12 deg, 0.5 s each), between 2.5-3 s of quiet standing; then back (-180 deg).
#: Engineering values; clinical turns of 180 deg take ~2-3 s (Salarian et al. 2010, IEEE
#: Trans Neural Syst Rehabil Eng 18:303, instrumented TUG).
TURN_S, TURN_STEP_DEG = 2.4, 30.0


def _steps(t, starts, dur, amp):
    return amp * sum(_bell((t - s) / dur) for s in starts)


def _turn_script(kind, seed):
    t = np.arange(int(round(13.0 * FINE_HZ))) / FINE_HZ
    a, b = 2.5, 2.5 + TURN_S + 3.0
    psi = np.pi * (minjerk((t - a) / TURN_S) - minjerk((t - b) / TURN_S))
    starts = [a + 0.4, a + 1.4, b + 0.4, b + 1.4]
    knee = STAND_KNEE_DEG + _steps(t, starts, 0.5, TURN_STEP_DEG)
    hip = STAND_HIP_DEG + _steps(t, starts, 0.5, 12.0) + _sway(t, seed)
    _, z = chain_hip(hip, knee)
    xyz = np.column_stack([0.0 * t, 0.0 * t, z])
    win = [
        (0.0, a, "quiet-standing"),
        (a, a + TURN_S, "turn"),
        (a + TURN_S, b, "quiet-standing"),
        (b, b + TURN_S, "turn"),
        (b + TURN_S, 13.0, "quiet-standing"),
    ]
    return _Script(t, hip, knee, psi, xyz, win, {"turn_deg": 180.0, "turn_s": TURN_S})


# ------------------------------------------------------------------------------------ TUG
#: Timed Up and Go (Podsiadlo & Richardson 1991; the cohort's protocol, sec. 3.2): seated
#: 3 s, a 1.6 s rise, 0.4 s standing, gait over 0.6 s, ~3 m out at 1.1 m/s, a 180-deg turn
#: while walking (2 s), the way back, a 180-deg turn in place the other way (1.8 s, two
#: steps of this leg), a 1.9 s stand-to-sit, seated 3.3 s.
TUG_PLAN = {
    "rise": (3.0, 1.6),
    "gait": (5.0, 12.4),
    "turn1": (7.9, 2.0),
    "turn2": (13.0, 1.8),
    "sit": (14.8, 1.9),
    "end": 20.0,
    "speed_m_s": 1.1,
}


def _tug_script(kind, seed):
    p = TUG_PLAN
    t = np.arange(int(round(p["end"] * FINE_HZ))) / FINE_HZ
    phi_p, beta_p, level = sts_posture(t, [p["rise"]], [p["sit"]])
    g0, g1 = p["gait"]
    e = minjerk((t - g0) / 0.6) * (1 - minjerk((t - g1) / 0.6))
    hip_g, knee_g = gait_angles((WALK_STRIDE_HZ * (t - g0)) % 1.0)
    t2, d2 = p["turn2"]
    steps = _steps(t, [t2 + 0.3, t2 + 1.1], 0.5, 25.0)
    knee = (phi_p - beta_p) + e * (knee_g - STAND_KNEE_DEG) + steps
    hip = phi_p + e * (hip_g - STAND_HIP_DEG) + 0.4 * steps + level * (1 - e) * _sway(t, seed)
    t1, d1 = p["turn1"]
    psi = np.pi * (minjerk((t - t1) / d1) - minjerk((t - t2) / d2))
    fwd = np.column_stack([np.cos(psi), np.sin(psi), 0 * t])
    x_c, z = chain_hip(phi_p, phi_p - beta_p)
    path = np.cumsum(p["speed_m_s"] * e[:, None] * fwd, axis=0) / FINE_HZ
    xyz = path + x_c[:, None] * fwd
    xyz[:, 2] = z + e * (-0.02 + 0.02 * np.cos(4 * np.pi * WALK_STRIDE_HZ * (t - g0)))
    (r0, rd), (s0, sd) = p["rise"], p["sit"]
    win = [
        (0.0, r0, "sitting"),
        (r0, r0 + rd, "sit-to-stand"),
        (g0, t1, "walking"),
        (t1, t1 + d1, "turn"),
        (t1 + d1, t2, "walking"),
        (t2, t2 + d2, "turn"),
        (s0, s0 + sd, "stand-to-sit"),
        (s0 + sd, p["end"], "sitting"),
    ]
    return _Script(t, hip, knee, psi, xyz, win, dict(p))


# -------------------------------------------------------------------------------- cycling
#: seated cycling at 80 rpm (1.33 Hz), saddle fixed: hip 25-65 deg, knee 40-110 deg, nearly
#: in phase (engineering values): rhythmic like gait but no motion class of the classifier.
def _cycling_script(kind, seed):
    t = np.arange(int(round(15.0 * FINE_HZ))) / FINE_HZ
    w = 2 * np.pi * 80.0 / 60.0 * t
    hip = 45.0 + 20.0 * np.sin(w)
    knee = 75.0 + 35.0 * np.sin(w + 0.35)
    xyz = np.column_stack([0.0 * t, 0.0 * t, 0.95 + 0.0 * t])
    return _Script(t, hip, knee, 0.0 * t, xyz, [(0.0, 15.0, "unknown")], {"cadence_rpm": 80.0})


_SCRIPTS = {
    **dict.fromkeys(STS_RISE_S, _sts_script),
    **dict.fromkeys(SQUAT_DEPTH_DEG, _squat_script),
    "cmj": _jump_script,
    "drop-jump": _jump_script,
    **dict.fromkeys(RUNNING, _running_script),
    "walk": _walk_script,
    "walk-backward": _walk_script,
    "turn-in-place": _turn_script,
    "tug": _tug_script,
    "cycling": _cycling_script,
}


def _noisy_imu(t, d_g, gyro, acc, rng, noise):
    """An :class:`ImuSeries` of exact signals, with MEMS-grade noise when ``noise``: gyroscope
    0.01 rad/s, accelerometer 0.05 m/s^2, orientation 0.5 deg (white, per sample)."""
    if noise:
        n = t.size
        gyro = gyro + rng.normal(0.0, 0.01, (n, 3))
        acc = acc + rng.normal(0.0, 0.05, (n, 3))
        d_g = d_g @ Rotation.from_rotvec(np.deg2rad(rng.normal(0, 0.5, (n, 3)))).as_matrix()
    return ImuSeries(t, matrix_to_quat_wxyz(d_g), gyro, acc, None)


def make_motion(
    kind,
    placement="lateral",
    *,
    side="R",
    rate_hz=100.0,
    seed=0,
    marker_noise_mm=0.0,
    imu_noise=False,
):
    """One scripted motion of :data:`MOTIONS` on both paths (independent of the method).

    The script (thigh pitch, knee flexion, heading, hip path; each documented with its
    sources above) drives the bone frames of :func:`make_leg` (``R_T = Rz(psi) Ry(-phi)``,
    ``R_S = R_T Ry(theta)``) on a 1 kHz grid; sensors sit at :data:`PLACEMENTS` with random
    mounting rotations; angular velocities come from the analytic angle rates, specific
    forces from second differences of the sensor positions plus gravity; then decimated.
    Returns make_leg's keys plus ``time_s``, ``triads`` {"thigh"/"shank": three (N, 3) marker
    trajectories, lab mm, rigid on the housing at :data:`TRIAD_M`, white noise
    ``marker_noise_mm``}, ``imu`` {"thigh"/"shank": :class:`ImuSeries` (orientation = the true
    housing orientation, gyroscope, specific force; ``imu_noise`` adds MEMS noise)},
    ``windows`` (truth: ``(start_s, end_s, label)``), ``params`` and ``kind``.
    """
    script = _SCRIPTS[kind](kind, seed)
    rng = np.random.default_rng(seed)
    tf, dt = script.t, 1.0 / FINE_HZ
    phi, th, psi = np.deg2rad(script.hip_deg), np.deg2rad(script.knee_deg), script.psi
    r_t = rot_z(psi) @ rot_y(-phi)
    r_s = r_t @ rot_y(th)
    left = np.stack([-np.sin(psi), np.cos(psi), 0 * psi], -1)
    up = np.array([0.0, 0.0, 1.0])
    w_t_g = np.gradient(psi, dt)[:, None] * up - np.gradient(phi, dt)[:, None] * left
    w_s_g = w_t_g + np.gradient(th, dt)[:, None] * left
    knee = script.hip_xyz + r_t @ np.array([0.0, 0.0, -L_THIGH_M])
    sensors, sl = _sensor_signals(knee, (r_t, r_s), (w_t_g, w_s_g), placement, side, rng, rate_hz)
    out = dict(
        kind=kind,
        time_s=tf[sl],
        theta_deg=script.knee_deg[sl],
        **sensors,
        windows=tuple(script.windows),
        params=script.params,
    )
    out["q_a"] = matrix_to_quat_wxyz(out["d_g_a"])
    out["q_b"] = matrix_to_quat_wxyz(out["d_g_b"])
    out["triads"] = {
        seg: [
            1000.0 * (out[f"p_{k}"] + out[f"d_g_{k}"] @ m)
            + marker_noise_mm * rng.standard_normal(out[f"p_{k}"].shape)
            for m in TRIAD_M
        ]
        for seg, k in (("thigh", "a"), ("shank", "b"))
    }
    out["imu"] = {
        seg: _noisy_imu(
            out["time_s"], out[f"d_g_{k}"], out[f"gyro_{k}"], out[f"acc_{k}"], rng, imu_noise
        )
        for seg, k in (("thigh", "a"), ("shank", "b"))
    }
    return out


def truth_labels(h, labels) -> np.ndarray:
    """Per-sample truth label codes of a :func:`make_motion` output (index into ``labels``;
    -1 where no truth window covers the sample: transitions the script leaves open)."""
    t = h["time_s"]
    code = np.full(t.size, -1, dtype=int)
    for a, b, lab in h["windows"]:
        code[(t >= a) & (t < b)] = labels.index(lab)
    return code
