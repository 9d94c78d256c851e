"""Timed-Up-and-Go motion of one trial, built from smooth primitives (paper sec. 3.2).

The trial is: seated on a stool, sit-to-stand (minimum-jerk transitions of trunk lean,
thigh and shank inclination), gait initiation, walk 3 m, turn 180 deg around a marker,
walk back, turn 180 deg in front of the stool, stand-to-sit, seated. Everything is a
C2-smooth function of time at the internal rate (1000 Hz): minimum-jerk ramps (5th-order
polynomial), C2 bells 64 v^3 (1 - v)^3, periodic cubic splines of the gait cycle
(Perry & Burnfield 2010; Winter 2009 waveforms), and cumulative integrals of those.

Angles in degrees, lengths in metres. Sagittal sign conventions: hip flexion +,
knee flexion +, ankle dorsiflexion +, trunk/pelvis anterior lean +.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.sparse import csr_matrix

__all__ = [
    "minjerk",
    "bell",
    "skewed_bell",
    "smooth_noise",
    "periodic_wave",
    "eval_periodic",
    "cumtrapz0",
    "MotionPlan",
    "sagittal_chain",
    "KINDS",
    "plan_trial",
]


# ----------------------------------------------------------------------------- primitives
def minjerk(v: np.ndarray) -> np.ndarray:
    """Minimum-jerk ramp 0 -> 1 on v in [0, 1] (Flash & Hogan 1985), clipped outside; C2."""
    v = np.clip(v, 0.0, 1.0)
    return v * v * v * (10.0 + v * (-15.0 + 6.0 * v))


def bell(v: np.ndarray) -> np.ndarray:
    """C2 bell 64 v^3 (1 - v)^3 on [0, 1], peak 1 at v = 0.5, zero outside."""
    v = np.clip(v, 0.0, 1.0)
    return 64.0 * (v * (1.0 - v)) ** 3


def skewed_bell(v: np.ndarray, peak: float) -> np.ndarray:
    """C2 bell on [0, 1] whose maximum (1) is at ``peak`` (monotone time warp of ``bell``)."""
    v = np.clip(v, 0.0, 1.0)
    peak = float(np.clip(peak, 0.05, 0.95))
    # warp with w(peak) = 0.5 and exponent >= 1 at the end where it is a power, so that
    # bell(w(v)) stays C2 at both ends: v^k (peak >= 0.5) or 1 - (1 - v)^k (peak < 0.5)
    if peak >= 0.5:
        return bell(v ** (np.log(0.5) / np.log(peak)))
    return bell(1.0 - (1.0 - v) ** (np.log(0.5) / np.log(1.0 - peak)))


def smooth_noise(
    rng: np.random.Generator, t_s: np.ndarray, n: int, knot_s: float, sd: float
) -> np.ndarray:
    """Band-limited C2 random signal (K, n): uniform cubic B-spline with N(0, .) coefficients.

    Knot spacing ``knot_s`` (bandwidth about 1 / (2 knot_s) Hz); coefficients scaled so the
    output SD is about ``sd`` (mean of sum B_j^2 is 151/315 for the cubic B-spline).
    Used for strap wobble, skin motion, postural sway.
    """
    t0 = float(t_s[0]) - knot_s
    x = (t_s - t0) / knot_s
    j = np.floor(x).astype(int)
    u = x - j
    n_coef = int(j.max()) + 4
    c = rng.normal(0.0, sd / np.sqrt(151.0 / 315.0), size=(n_coef, n))
    u2 = u * u
    u3 = u2 * u
    w = (
        (1.0 - 3.0 * u + 3.0 * u2 - u3) / 6.0,
        (4.0 - 6.0 * u2 + 3.0 * u3) / 6.0,
        (1.0 + 3.0 * u + 3.0 * u2 - 3.0 * u3) / 6.0,
        u3 / 6.0,
    )
    k = t_s.size
    rows = np.repeat(np.arange(k), 4)
    cols = (j[:, None] + np.arange(4)[None, :]).ravel()
    basis = csr_matrix((np.column_stack(w).ravel(), (rows, cols)), shape=(k, n_coef))
    return np.asarray(basis @ c)


def periodic_wave(points: list, scale_groups: list | None = None) -> CubicSpline:
    """Periodic C2 cubic spline over the stride phase [0, 1) from (% cycle, value) points."""
    pts = np.asarray(points, dtype=float)
    x = pts[:, 0] / 100.0
    y = pts[:, 1].copy()
    if scale_groups is not None:
        for lo, hi, f in scale_groups:
            sel = (pts[:, 0] >= lo) & (pts[:, 0] <= hi)
            y[sel] *= f
    x = np.append(x, x[0] + 1.0)
    y = np.append(y, y[0])
    return CubicSpline(x, y, bc_type="periodic")


def eval_periodic(spl: CubicSpline, phase: np.ndarray) -> np.ndarray:
    """Evaluate a periodic stride spline at phase (cycles; any real)."""
    x0 = spl.x[0]
    return spl(x0 + np.mod(phase - x0, 1.0))


def cumtrapz0(y: np.ndarray, dt: float) -> np.ndarray:
    """Cumulative trapezoid integral with a leading 0 (same length as y)."""
    out = np.empty_like(y)
    out[0] = 0.0
    np.cumsum(0.5 * (y[1:] + y[:-1]) * dt, out=out[1:])
    return out


# ----------------------------------------------------------------------------- motion plan
@dataclass
class MotionPlan:
    """Joint and pelvis time series of one trial (heading frame = pelvis path frame).

    Joint angles per side key "R"/"L" (deg): hip_flex/hip_add/hip_rot, knee_flex, ankle.
    ``lean_deg``: trunk lean added above the pelvis (lumbar share), ``pelvis_tilt_deg``
    (anterior +), ``pelvis_obl_deg``, ``pelvis_rot_deg``; ``yaw_rad`` heading of the body
    about lab Z; ``pelvis_xy_m`` (K, 2) and ``pelvis_z_m`` (K,) lab pelvis origin (mid-ASIS).
    ``quad`` (K,) quadriceps activity 0..1 of the instrumented leg; ``gait_amp`` e(t) 0..1;
    ``speed_m_s``; ``phase`` stride phase per side (cycles, heel strike at integers).
    The thorax/head does not follow the pelvic oscillations of gait (trunk counter-rotation
    and head stabilisation, Winter 1995): it carries ``trunk_tilt_deg`` and the heading only.
    """

    t_s: np.ndarray
    joints: dict[str, dict[str, np.ndarray]]
    lean_deg: np.ndarray
    pelvis_tilt_deg: np.ndarray
    pelvis_obl_deg: np.ndarray
    pelvis_rot_deg: np.ndarray
    yaw_rad: np.ndarray
    pelvis_xy_m: np.ndarray
    pelvis_z_m: np.ndarray
    quad: np.ndarray
    gait_amp: np.ndarray
    speed_m_s: np.ndarray
    phase: dict[str, np.ndarray]
    events: dict[str, np.ndarray] = field(default_factory=dict)
    windows: dict[str, tuple[float, float]] = field(default_factory=dict)
    trunk_tilt_deg: np.ndarray | None = (
        None  # thorax anterior tilt (head-stabilised, no gait oscillation)
    )


def _n(rng: np.random.Generator, ms: list, lo: float | None = None) -> float:
    v = float(rng.normal(ms[0], ms[1]))
    return v if lo is None else max(v, lo)


def _sts_profile(
    u: np.ndarray, seat: dict, stand: dict, lean_peak: float, extra_d: float, u_so: float
):
    """Sit-to-stand on normalised time u in [0, 1] (u < 0 seated, u > 1 standing).

    Trunk lean rises to ``lean_peak`` with a bell peaking near seat-off, thigh inclination
    extends from seat-off on (minimum jerk), ankle dorsiflexion increases by ``extra_d``
    around seat-off (shank moves forward), then all reach standing (Schenkman 1990).
    Returns (lean, thigh inclination gT, dorsiflexion D), deg; knee = gT + D.
    """
    lean = (
        seat["lean"]
        + (stand["lean"] - seat["lean"]) * minjerk(u)
        + lean_peak * skewed_bell(u / 0.85, u_so / 0.85)
    )
    g_t = seat["gT"] + (stand["gT"] - seat["gT"]) * minjerk((u - u_so + 0.05) / (1.0 - u_so + 0.05))
    d = (
        seat["D"]
        + (stand["D"] - seat["D"]) * minjerk((u - u_so) / (1.0 - u_so))
        + extra_d * skewed_bell(u / 0.9, u_so / 0.9)
    )
    return lean, g_t, d


def sagittal_chain(lean_p, g_t, d, hip_local, thigh_len, shank_len):
    """Ankle centre relative to the pelvis origin in the heading frame (fwd, up), m.

    Pelvis tilted anteriorly by ``lean_p`` deg, thigh inclined by g_t (distal forward +),
    shank by -d (dorsiflexion: knee ahead of ankle). Used to keep the feet planted (paper
    sec. 3.2 sit-to-stand on a stool) and to place the HEAD marker (``body.py``).
    """
    th = -np.radians(lean_p)
    hx = hip_local[0] * np.cos(th) - hip_local[1] * np.sin(th)
    hz = hip_local[0] * np.sin(th) + hip_local[1] * np.cos(th)
    gt = np.radians(g_t)
    gs = -np.radians(d)
    ax = hx + thigh_len * np.sin(gt) + shank_len * np.sin(gs)
    az = hz - thigh_len * np.cos(gt) - shank_len * np.cos(gs)
    return ax, az


@dataclass(frozen=True)
class _Body:
    """The subject-level constants every motion kind needs (angles deg, lengths m)."""

    fs: float
    dt: float
    sub: object
    hip_local: np.ndarray
    seat: dict
    stand: dict
    tau0: float
    share: float
    inst: str
    contra: str

    def chain(self, lean, g_t, d):
        """:func:`sagittal_chain` with this subject's pelvis tilt share and segment lengths."""
        return sagittal_chain(
            self.tau0 + self.share * lean,
            g_t,
            d,
            self.hip_local,
            self.sub.thigh_length_m,
            self.sub.shank_length_m,
        )

    def stand_chain(self):
        """:func:`sagittal_chain` of quiet standing."""
        return sagittal_chain(
            self.tau0,
            self.stand["gT"],
            self.stand["D"],
            self.hip_local,
            self.sub.thigh_length_m,
            self.sub.shank_length_m,
        )


def _body(sub, params: dict, hip_local: np.ndarray) -> _Body:
    tr = sub.traits
    fs = float(params["fs_hz"])
    inst = sub.side
    return _Body(
        fs=fs,
        dt=1.0 / fs,
        sub=sub,
        hip_local=hip_local,
        seat={"lean": 0.0, "gT": tr["hip_seat_deg"], "D": tr["knee_seat_deg"] - tr["hip_seat_deg"]},
        stand={
            "lean": 0.0,
            "gT": tr["knee_stand_deg"] - tr["ankle_stand_deg"],
            "D": tr["ankle_stand_deg"],
        },
        tau0=tr["pelvis_tilt_deg"],
        share=float(params["sts"]["pelvis_share_of_lean"]),
        inst=inst,
        contra="L" if inst == "R" else "R",
    )


def _no_events() -> dict:
    z = np.zeros(0)
    return {"heel_strike_s": z, "seat_off_s": z.copy(), "seat_on_s": z.copy(), "turn_s": z.copy()}


# ----------------------------------------------------------------------------- static
def _static_plan(b: _Body, rng: np.random.Generator, params: dict) -> MotionPlan:
    """Quiet standing with ankle-strategy sway (Winter 1995), the static calibration trial."""
    sp = params["static"]
    fs, dt, stand = b.fs, b.dt, b.stand
    t = np.arange(int(round(float(sp["duration_s"]) * fs)) + 1) * dt
    k = t.size
    sway = smooth_noise(rng, t, 3, float(sp["sway_knot_s"]), float(sp["sway_deg"]))
    lean = np.zeros(k)
    g_t = stand["gT"] - sway[:, 0] + 0.3 * sway[:, 1]
    d = stand["D"] + sway[:, 0]
    ax, az = b.chain(lean, g_t, d)
    ax_st, _ = b.stand_chain()
    joints = {
        s: {
            "hip_flex": g_t + b.tau0 + b.share * lean,
            "hip_add": np.zeros(k),
            "hip_rot": np.zeros(k),
            "knee_flex": g_t + d,
            "ankle": d.copy(),
        }
        for s in ("R", "L")
    }
    phase_i = np.zeros(k)
    return MotionPlan(
        t_s=t,
        joints=joints,
        lean_deg=(1 - b.share) * lean,
        pelvis_tilt_deg=b.tau0 + b.share * lean,
        pelvis_obl_deg=np.zeros(k),
        pelvis_rot_deg=np.zeros(k),
        yaw_rad=np.zeros(k) + np.radians(0.5 * sway[0, 2]),
        pelvis_xy_m=np.stack([-ax + ax_st, np.zeros(k)], axis=1),
        pelvis_z_m=b.sub.ankle_height_m - az,
        quad=np.full(k, 0.05),
        gait_amp=np.zeros(k),
        speed_m_s=np.zeros(k),
        phase={b.inst: phase_i, b.contra: phase_i + 0.5},
        events=_no_events(),
        windows={},
        trunk_tilt_deg=b.tau0 + lean,
    )


# ----------------------------------------------------------------------------- TUG
def _draw_sts_cycle(rng: np.random.Generator, st: dict) -> dict:
    """One rise and one sit's random draws, in their fixed order (durations s, trunk lean deg,
    seat-off fraction of the rise, extra shank lean deg; ``params["sts"]``; sec. 3.2)."""
    return {
        "t_rise": _n(rng, st["rise_duration_s"], 0.8),
        "t_sit": _n(rng, st["sit_duration_s"], 1.0),
        "lean_rise": _n(rng, st["trunk_lean_peak_deg"], 15.0),
        "lean_sit": _n(rng, st["trunk_lean_sit_deg"], 15.0),
        "u_so": float(np.clip(rng.normal(*st["seat_off_frac"]), 0.28, 0.5)),
        "u_so2": float(np.clip(rng.normal(*st["seat_off_frac"]), 0.28, 0.5)),
        "xd_rise": _n(rng, st["shank_lean_extra_deg"], 2.0),
        "xd_sit": _n(rng, st["shank_lean_extra_deg"], 2.0),
    }


def _draw_tug(rng: np.random.Generator, traits: dict, params: dict, trial: int) -> dict:
    """The per-trial random draws of a TUG, in their fixed order (Schenkman 1990; sec. 3.2)."""
    st, ga = params["sts"], params["gait"]
    d = {
        "t_seat0": float(rng.uniform(*st["seated_start_s"])),
        "t_seat1": float(rng.uniform(*st["seated_end_s"])),
        **_draw_sts_cycle(rng, st),
    }
    d["v_ss"] = _walking_speed(rng, traits, ga, trial)
    d["t_acc"] = _n(rng, ga["accel_duration_s"], 0.5)
    d["t_dec"] = _n(rng, ga["decel_duration_s"], 0.6)
    d["r_turn"] = _n(rng, ga["turn_radius_m"], 0.2)
    d["dir1"] = 1.0 if rng.uniform() < traits["p_turn_left"] else -1.0
    d["dir2"] = -d["dir1"] if rng.uniform() < 0.7 else d["dir1"]
    d["t_ft"] = _n(rng, ga["final_turn_duration_s"], 0.8)
    d["phase0"] = float(rng.uniform(0.0, 1.0))
    return d


def _walking_speed(rng: np.random.Generator, traits: dict, ga: dict, trial: int) -> float:
    """Self-selected speed of one trial (m/s): subject mean, trial CV, practice effect."""
    practice = max(0.0, (5.0 - (trial - 1)) / 5.0) if trial <= 5 else 0.0
    v_ss = (
        traits["speed_m_s"]
        * (1.0 + float(ga["speed_trial_cv"]) * rng.standard_normal())
        * (1.0 - float(ga["practice_speed_gain"]) * practice)
    )
    return max(v_ss, 0.6)


def _tug_course(b: _Body, dr: dict, ga: dict) -> dict:
    """Distances of the TUG course (m): out to the marker, the turn, back (sec. 3.2: 3 m)."""
    ax_st, _ = b.stand_chain()
    x_stand = -ax_st  # pelvis x when standing with the ankles at x = 0
    r_turn = dr["r_turn"]
    s_t0 = max(float(ga["marker_distance_m"]) - x_stand - r_turn, 1.0)
    l_turn = np.pi * r_turn * 1.15
    uu = np.linspace(0.0, 1.0, 401)
    lat_turn = l_turn * np.trapezoid(np.sin(np.pi * minjerk(uu)), uu)
    l_back = s_t0  # walk back as far as out, then turn in front of the stool
    corr_int = np.trapezoid(bell(uu), uu)
    delta = lat_turn / (corr_int * max(l_back - 0.5, 0.8))  # heading correction back to the line
    return {
        "x_stand": x_stand,
        "s_t0": s_t0,
        "l_turn": l_turn,
        "l_back": l_back,
        "delta": delta,
        "d_total": s_t0 + l_turn + l_back,
    }


def _tug_timing(b: _Body, dr: dict, co: dict, ga: dict, st: dict) -> dict:
    """Gait start/stop and trial length (s): a first pass on a generous grid times the
    deceleration so that the walk covers the course exactly (min-jerk ramps)."""
    fs, dt, v_ss, slow = b.fs, b.dt, dr["v_ss"], float(ga["turn_slowdown"])
    s_t0, l_turn, d_total = co["s_t0"], co["l_turn"], co["d_total"]
    t_g0 = dr["t_seat0"] + dr["t_rise"] - float(st["overlap_s"])
    t_max = t_g0 + dr["t_acc"] + d_total / (v_ss * (1 - slow)) + dr["t_dec"] + 2.0
    tg = np.arange(int(t_max * fs) + 1) * dt
    e_up = minjerk((tg - t_g0) / dr["t_acc"])
    s1 = cumtrapz0(v_ss * e_up, dt)
    fac = 1.0 - slow * bell((s1 - (s_t0 - 0.4)) / (l_turn + 0.8))
    s2 = cumtrapz0(v_ss * e_up * fac, dt)
    # distance covered during a min-jerk ramp-down of duration t_dec at speed v: v t_dec / 2
    i_d0 = int(np.searchsorted(s2, d_total - v_ss * dr["t_dec"] / 2.0))
    t_d0 = tg[min(i_d0, tg.size - 1)]
    t_s0 = t_d0 + dr["t_dec"] - float(st["overlap_s"])  # stand-to-sit starts
    t_end = t_s0 + dr["t_sit"] + dr["t_seat1"]
    k = int(round(t_end * fs)) + 1
    return {"t": np.arange(k) * dt, "t_g0": t_g0, "t_d0": t_d0, "t_s0": t_s0}


def _tug_path(b: _Body, dr: dict, co: dict, tm: dict, ga: dict) -> dict:
    """Gait amplitude e(t), speed, distance, heading (two 180 deg turns) and the path (m)."""
    t, dt, v_ss, slow = tm["t"], b.dt, dr["v_ss"], float(ga["turn_slowdown"])
    s_t0, l_turn, l_back = co["s_t0"], co["l_turn"], co["l_back"]
    e = minjerk((t - tm["t_g0"]) / dr["t_acc"]) * (1.0 - minjerk((t - tm["t_d0"]) / dr["t_dec"]))
    s_a = cumtrapz0(v_ss * e, dt)
    fac = 1.0 - slow * bell((s_a - (s_t0 - 0.4)) / (l_turn + 0.8))
    v = v_ss * e * fac
    s = cumtrapz0(v, dt)
    psi1 = dr["dir1"] * (
        np.pi * minjerk((s - s_t0) / l_turn)
        + co["delta"] * bell((s - s_t0 - l_turn) / max(l_back - 0.5, 0.8))
    )
    t_ft0 = tm["t_s0"] + 0.25 * dr["t_sit"] - dr["t_ft"]
    psi2 = dr["dir2"] * np.pi * minjerk((t - t_ft0) / dr["t_ft"])
    return {
        "e": e,
        "v": v,
        "s": s,
        "yaw": psi1 + psi2,
        "path_x": co["x_stand"] + cumtrapz0(v * np.cos(psi1), dt),
        "path_y": cumtrapz0(v * np.sin(psi1), dt),
        "t_ft0": t_ft0,
    }


def _tug_sts(b: _Body, dr: dict, tm: dict) -> dict:
    """Sit-to-stand and stand-to-sit with the feet planted (lean, gT, D deg; pelvis shift m)."""
    t = tm["t"]
    u_r = (t - dr["t_seat0"]) / dr["t_rise"]
    u_s = 1.0 - (t - tm["t_s0"]) / dr["t_sit"]
    l1, g1, d1 = _sts_profile(u_r, b.seat, b.stand, dr["lean_rise"], dr["xd_rise"], dr["u_so"])
    l2, g2, d2 = _sts_profile(u_s, b.seat, b.stand, dr["lean_sit"], dr["xd_sit"], dr["u_so2"])
    lean = l1 + l2 - b.stand["lean"]
    g_t = g1 + g2 - b.stand["gT"]
    d = d1 + d2 - b.stand["D"]
    q_rise = skewed_bell((u_r - dr["u_so"] + 0.15) / (1.0 - dr["u_so"] + 0.1), 0.35)
    q_sit = skewed_bell((u_s - dr["u_so2"] + 0.15) / (1.0 - dr["u_so2"] + 0.1), 0.35)
    return _sts_out(b, lean, g_t, d, q_rise + q_sit)


def _sts_out(b: _Body, lean, g_t, d, q_sts) -> dict:
    ax, az = b.chain(lean, g_t, d)
    ax_st, _ = b.stand_chain()
    return {
        "lean": lean,
        "g_t": g_t,
        "d": d,
        "d_fwd": -(ax - ax_st),  # pelvis shift relative to standing, heading frame
        "z_sts": b.sub.ankle_height_m - az,
        "q_sts": q_sts,
    }


def _stride_phase(b: _Body, traits: dict, f_stride: float, e: np.ndarray, phase0: float) -> dict:
    """Stride phase per side (cycles, heel strike of a side at integer phase)."""
    f_inst = f_stride * (0.4 + 0.6 * e)
    phase_i = phase0 + cumtrapz0(f_inst, b.dt)
    return {b.inst: phase_i, b.contra: phase_i + 0.5 + traits["phase_asym"]}


def _pelvis_in_gait(b: _Body, traits: dict, ga: dict, v_ss: float, path: dict, sts: dict, phase):
    """Pelvis origin (lab xy, z m) and tilt/obliquity/rotation (deg) with the gait
    oscillations of Gard et al. 2004 / Perry & Burnfield 2010 scaled by e(t)."""
    e, yaw, ph_r = path["e"], path["yaw"], phase["R"]
    a_bob = 0.5 * max(traits["bob_pp_m"] + traits["bob_pp_per_speed_s"] * (v_ss - 1.2), 0.01)
    bob = -a_bob * (1.0 + np.cos(4.0 * np.pi * ph_r))
    sway = -traits["sway_amp_m"] * np.sin(2.0 * np.pi * (ph_r - 0.05))
    cy, sy = np.cos(yaw), np.sin(yaw)
    fwd = sts["d_fwd"]
    lat = e * sway
    xy = np.stack(
        [path["path_x"] + cy * fwd - sy * lat, path["path_y"] + sy * fwd + cy * lat], axis=1
    )
    tilt = (
        b.tau0
        + b.share * sts["lean"]
        + e * float(ga["pelvis_tilt_amp_deg"]) * np.cos(4.0 * np.pi * (ph_r - 0.1))
    )
    obl = -e * float(ga["pelvis_obliquity_amp_deg"]) * np.sin(2.0 * np.pi * (ph_r + 0.15))
    prot = e * float(ga["pelvis_rotation_amp_deg"]) * np.cos(2.0 * np.pi * ph_r)
    return xy, sts["z_sts"] + e * bob, tilt, obl, prot


def _joint_waveforms(b: _Body, traits: dict, ga: dict, v_ss: float, e, sts: dict, phase) -> dict:
    """Hip, knee, ankle angles per side (deg): posture (1 - e) blended with the stride
    waveforms (Perry & Burnfield 2010; Winter 2009) scaled per subject and speed."""
    joints = {}
    g_t, d, lean = sts["g_t"], sts["d"], sts["lean"]
    lr_speed = (v_ss / 1.22) ** float(ga["knee_lr_speed_exp"])
    for sd_ in ("R", "L"):
        asym = 1.0 if sd_ == b.inst else traits["contra_scale"]
        knee_w = periodic_wave(
            ga["knee_flex"],
            [(3, 45, traits["knee_lr"] * lr_speed * asym), (55, 92, traits["knee_swing"] * asym)],
        )
        hip_w = periodic_wave(ga["hip_flex"], [(0, 100, traits["hip_scale"] * asym)])
        ank_w = periodic_wave(ga["ankle_dorsi"], [(0, 100, traits["ankle_scale"] * asym)])
        add_w = periodic_wave(ga["hip_add"])
        rot_w = periodic_wave(ga["hip_rot"])
        ph = phase[sd_]
        hip_g = eval_periodic(hip_w, ph) + (b.tau0 - 10.0)
        hip_sts = g_t + b.tau0 + b.share * lean
        joints[sd_] = {
            "hip_flex": (1 - e) * hip_sts + e * hip_g,
            "hip_add": e * eval_periodic(add_w, ph),
            "hip_rot": e * eval_periodic(rot_w, ph),
            "knee_flex": (1 - e) * (g_t + d) + e * eval_periodic(knee_w, ph),
            "ankle": (1 - e) * d + e * eval_periodic(ank_w, ph),
        }
    return joints


def _quad_activity(b: _Body, ga: dict, e, q_sts, phase) -> np.ndarray:
    """Quadriceps activity 0..1 of the instrumented leg: the gait EMG envelope (Winter 2009)
    in walking, bells around seat-off in sit-to-stand / stand-to-sit."""
    quad_w = periodic_wave(ga["quad_activity"])
    # no clipping (a clip would put kinks into the artefact); template values lie in [0, 1]
    return e * eval_periodic(quad_w, phase[b.inst]) + (1 - e) * (0.9 * q_sts + 0.05)


def _heel_strikes(t: np.ndarray, phase: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Times (s) where a side's stride phase crosses an integer while walking (e > 0.3)."""
    n = np.floor(phase)
    idx = np.nonzero(np.diff(n) > 0)[0] + 1
    return t[idx[e[idx] > 0.3]]


def _assemble(b, t, joints, sts, pelvis, path, gait, labels) -> MotionPlan:
    """The :class:`MotionPlan` of one motion; ``gait = (phase, quad)`` (stride phase, quadriceps
    activity) and ``labels = (events, windows)``."""
    (phase, quad), (events, windows) = gait, labels
    xy, z, tilt, obl, prot = pelvis
    return MotionPlan(
        t_s=t,
        joints=joints,
        lean_deg=(1 - b.share) * sts["lean"],
        pelvis_tilt_deg=tilt,
        pelvis_obl_deg=obl,
        pelvis_rot_deg=prot,
        yaw_rad=path["yaw"],
        pelvis_xy_m=xy,
        pelvis_z_m=z,
        quad=quad,
        gait_amp=path["e"],
        speed_m_s=path["v"],
        phase=phase,
        events=events,
        windows=windows,
        trunk_tilt_deg=b.tau0 + sts["lean"],
    )


def _tug_plan(b: _Body, rng: np.random.Generator, params: dict, trial: int) -> MotionPlan:
    """Timed Up and Go (paper sec. 3.2): stool, rise, 3 m out, turn, back, turn, sit."""
    tr, st, ga = b.sub.traits, params["sts"], params["gait"]
    dr = _draw_tug(rng, tr, params, trial)
    co = _tug_course(b, dr, ga)
    tm = _tug_timing(b, dr, co, ga, st)
    path = _tug_path(b, dr, co, tm, ga)
    t, e, v_ss = tm["t"], path["e"], dr["v_ss"]
    sts = _tug_sts(b, dr, tm)
    f_stride = v_ss / (b.sub.height_m * (tr["sl_a"] + tr["sl_b"] * v_ss))
    phase = _stride_phase(b, tr, f_stride, e, dr["phase0"])
    pelvis = _pelvis_in_gait(b, tr, ga, v_ss, path, sts, phase)
    joints = _joint_waveforms(b, tr, ga, v_ss, e, sts, phase)
    quad = _quad_activity(b, ga, e, sts["q_sts"], phase)
    s, s_t0, l_turn = path["s"], co["s_t0"], co["l_turn"]
    events = {
        "heel_strike_s": _heel_strikes(t, phase[b.inst], e),
        "heel_strike_contra_s": _heel_strikes(t, phase[b.contra], e),
        "seat_off_s": np.array([dr["t_seat0"] + dr["u_so"] * dr["t_rise"]]),
        "seat_on_s": np.array([tm["t_s0"] + (1.0 - dr["u_so2"]) * dr["t_sit"]]),
        "turn_s": np.array(
            [
                t[int(np.argmin(np.abs(s - (s_t0 + 0.5 * l_turn))))],
                path["t_ft0"] + 0.5 * dr["t_ft"],
            ]
        ),
    }
    windows = {
        "rise": (dr["t_seat0"], dr["t_seat0"] + dr["t_rise"]),
        "sit": (tm["t_s0"], tm["t_s0"] + dr["t_sit"]),
        "walk": (tm["t_g0"] + dr["t_acc"], tm["t_d0"]),
    }
    return _assemble(b, t, joints, sts, pelvis, path, (phase, quad), (events, windows))


# ----------------------------------------------------------------------------- other motions
def _still_path(b: _Body, t: np.ndarray, x0: float) -> dict:
    """Path of a motion without walking: e = 0, standing at pelvis x ``x0``, heading 0."""
    k = t.size
    return {
        "e": np.zeros(k),
        "v": np.zeros(k),
        "yaw": np.zeros(k),
        "path_x": np.full(k, x0),
        "path_y": np.zeros(k),
    }


def _walk_plan(b: _Body, rng: np.random.Generator, params: dict, trial: int) -> MotionPlan:
    """Level walking (the paper's 10 m walk task, sec. 3.2): quiet standing, gait initiation,
    a straight walk of ``walk.distance_m``, gait termination, quiet standing."""
    tr, ga, wk = b.sub.traits, params["gait"], params["walk"]
    t_stand0 = float(rng.uniform(*wk["stand_s"]))
    t_stand1 = float(rng.uniform(*wk["stand_s"]))
    v_ss = _walking_speed(rng, tr, ga, trial)
    t_acc = _n(rng, ga["accel_duration_s"], 0.5)
    t_dec = _n(rng, ga["decel_duration_s"], 0.6)
    phase0 = float(rng.uniform(0.0, 1.0))
    # min-jerk ramps: distance = v (t_d0 - t_g0 + t_dec / 2 - t_acc / 2)
    t_d0 = t_stand0 + 0.5 * t_acc + float(wk["distance_m"]) / v_ss - 0.5 * t_dec
    t = np.arange(int(round((t_d0 + t_dec + t_stand1) * b.fs)) + 1) * b.dt
    e = minjerk((t - t_stand0) / t_acc) * (1.0 - minjerk((t - t_d0) / t_dec))
    v = v_ss * e
    ax_st, _ = b.stand_chain()
    path = {
        "e": e,
        "v": v,
        "yaw": np.zeros(t.size),
        "path_x": -ax_st + cumtrapz0(v, b.dt),
        "path_y": np.zeros(t.size),
    }
    k = t.size
    sts = _sts_out(b, np.zeros(k), np.full(k, b.stand["gT"]), np.full(k, b.stand["D"]), 0.0)
    f_stride = v_ss / (b.sub.height_m * (tr["sl_a"] + tr["sl_b"] * v_ss))
    phase = _stride_phase(b, tr, f_stride, e, phase0)
    pelvis = _pelvis_in_gait(b, tr, ga, v_ss, path, sts, phase)
    joints = _joint_waveforms(b, tr, ga, v_ss, e, sts, phase)
    quad = _quad_activity(b, ga, e, np.zeros(k), phase)
    events = {
        **_no_events(),
        "heel_strike_s": _heel_strikes(t, phase[b.inst], e),
        "heel_strike_contra_s": _heel_strikes(t, phase[b.contra], e),
    }
    windows = {"walk": (t_stand0 + t_acc, t_d0), "task": (t_stand0, t_d0 + t_dec)}
    return _assemble(b, t, joints, sts, pelvis, path, (phase, quad), (events, windows))


def _sts_test_plan(b: _Body, rng: np.random.Generator, params: dict) -> MotionPlan:
    """Repeated sit-to-stand / stand-to-sit from the stool (``sts_test.repetitions``), the
    sit-to-stand phases of the TUG without walking (Schenkman 1990; Janssen 2002)."""
    st, sp = params["sts"], params["sts_test"]
    n = int(sp["repetitions"])
    t0 = float(rng.uniform(*st["seated_start_s"]))
    reps, cursor = [], t0
    for _ in range(n):
        r = {
            **_draw_sts_cycle(rng, st),
            "stand": float(rng.uniform(*sp["standing_s"])),
            "seat": float(rng.uniform(*sp["seated_s"])),
        }
        r["t0"] = cursor
        r["t_s0"] = cursor + r["t_rise"] + r["stand"]
        cursor = r["t_s0"] + r["t_sit"] + r["seat"]
        reps.append(r)
    t_end = reps[-1]["t_s0"] + reps[-1]["t_sit"] + float(rng.uniform(*st["seated_end_s"]))
    t = np.arange(int(round(t_end * b.fs)) + 1) * b.dt
    acc = {"lean": 0.0, "gT": 0.0, "D": 0.0}
    lean, g_t, d, q = (np.zeros(t.size) for _ in range(4))
    for r in reps:
        u_r = (t - r["t0"]) / r["t_rise"]
        u_s = 1.0 - (t - r["t_s0"]) / r["t_sit"]
        for u, pk, xd, uso in (
            (u_r, r["lean_rise"], r["xd_rise"], r["u_so"]),
            (u_s, r["lean_sit"], r["xd_sit"], r["u_so2"]),
        ):
            li, gi, di = _sts_profile(u, b.seat, b.stand, pk, xd, uso)
            lean, g_t, d = lean + li, g_t + gi, d + di
            q = q + skewed_bell((u - uso + 0.15) / (1.0 - uso + 0.1), 0.35)
    for key in acc:  # sum of rises and sits minus n standing and n - 1 seated postures
        acc[key] = n * b.stand[key] + (n - 1) * b.seat[key]
    sts = _sts_out(b, lean - acc["lean"], g_t - acc["gT"], d - acc["D"], q)
    ax_st, _ = b.stand_chain()
    path = _still_path(b, t, -ax_st)
    phase = _stride_phase(b, b.sub.traits, 0.0, path["e"], 0.0)
    pelvis = _pelvis_in_gait(b, b.sub.traits, params["gait"], 0.0, path, sts, phase)
    joints = _joint_waveforms(b, b.sub.traits, params["gait"], 1.22, path["e"], sts, phase)
    quad = _quad_activity(b, params["gait"], path["e"], sts["q_sts"], phase)
    events = {
        **_no_events(),
        "seat_off_s": np.array([r["t0"] + r["u_so"] * r["t_rise"] for r in reps]),
        "seat_on_s": np.array([r["t_s0"] + (1 - r["u_so2"]) * r["t_sit"] for r in reps]),
    }
    windows = {
        "rise": (reps[0]["t0"], reps[0]["t0"] + reps[0]["t_rise"]),
        "sit": (reps[-1]["t_s0"], reps[-1]["t_s0"] + reps[-1]["t_sit"]),
        "task": (reps[0]["t0"], reps[-1]["t_s0"] + reps[-1]["t_sit"]),
    }
    return _assemble(b, t, joints, sts, pelvis, path, (phase, quad), (events, windows))


#: motion kinds of :func:`plan_trial` (``static`` is the 2 s calibration trial)
KINDS = ("tug", "static", "walk", "sts")


def plan_trial(
    sub, trial: int, rng: np.random.Generator, params: dict, hip_local: np.ndarray, kind: str
) -> MotionPlan:
    """Motion plan of one trial of subject ``sub`` (paper sec. 3.2), deterministic given ``rng``.

    ``kind``: "tug" (Timed Up and Go), "static" (2 s standing), "walk" (level walking) or
    "sts" (repeated sit-to-stand). ``sub`` is a SubjectSpec (uses lengths and ``traits``);
    ``hip_local`` the right hip centre in the pelvis frame (m).
    """
    b = _body(sub, params, hip_local)
    if kind == "static":
        return _static_plan(b, rng, params)
    if kind == "walk":
        return _walk_plan(b, rng, params, trial)
    if kind == "sts":
        return _sts_test_plan(b, rng, params)
    return _tug_plan(b, rng, params, trial)
