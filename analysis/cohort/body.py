"""Bone-embedded kinematic chain and skin markers (paper sec. 3.2-3.3; ISB frames).

Segment (bone) frames follow ISB (Wu et al. 2002): x anterior, y superior (proximal),
z to the RIGHT for every segment of both legs. Origins: pelvis = mid-ASIS; thigh = hip
joint centre; shank = knee centre (moves with femoral rollback); foot = ankle centre.
Joint rotations are intrinsic Z-X-Y Cardan sequences, which equal the Grood & Suntay
(1983) joint coordinate system: flexion about the proximal z, ab/adduction about the
floating axis, axial rotation about the distal y. Signs: hip flexion +Z, knee flexion -Z,
ankle dorsiflexion +Z; adduction and internal rotation +X/+Y on the right, -X/-Y on the
left. Lab: Z up, X along the walkway; pelvis frame = Rz(yaw) * Rx(+90 deg) * pelvis angles.
Positions in metres.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.cohort.tug import MotionPlan, sagittal_chain, smooth_noise

__all__ = [
    "SEGMENTS",
    "qmul",
    "rmul",
    "qaxis",
    "side_sign",
    "knee_coupling",
    "build_chain",
    "knee_jcs_deg",
    "anatomical_offsets",
    "anatomical_markers",
]

SEGMENTS = ("pelvis", "thigh_R", "shank_R", "foot_R", "thigh_L", "shank_L", "foot_L")
_B = Rotation.from_euler("x", 90.0, degrees=True)  # pelvis (ISB) -> lab at zero yaw


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of scalar-LAST quaternions (..., 4) (scipy's internal order)."""
    a, b = np.broadcast_arrays(a, b)
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(a.shape)
    out[..., 0] = aw * bx + bw * ax + ay * bz - az * by
    out[..., 1] = aw * by + bw * ay + az * bx - ax * bz
    out[..., 2] = aw * bz + bw * az + ax * by - ay * bx
    out[..., 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def rmul(*rs: Rotation) -> Rotation:
    """Composition r1 * r2 * ... (apply the last first), vectorised in NumPy (fast path)."""
    q = rs[0].as_quat()
    for r in rs[1:]:
        q = qmul(q, r.as_quat())
    return Rotation.from_quat(q)


def qaxis(i: int, ang_rad: np.ndarray) -> np.ndarray:
    """Scalar-last quaternions (..., 4) of rotations by ``ang_rad`` (rad) about axis ``i``
    (0 = x, 1 = y, 2 = z) of the frame they act in (elementary rotations of the ISB chains)."""
    q = np.zeros(np.shape(ang_rad) + (4,))
    q[..., i] = np.sin(0.5 * ang_rad)
    q[..., 3] = np.cos(0.5 * ang_rad)
    return q


def _q_zxy(z: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Scalar-last quaternions of the intrinsic Z-X-Y rotation from angle series in degrees."""
    return qmul(qmul(qaxis(2, np.radians(z)), qaxis(0, np.radians(x))), qaxis(1, np.radians(y)))


def side_sign(side: str) -> float:
    """+1 for the right leg, -1 for the left (lateral = side_sign * z in ISB frames)."""
    return 1.0 if side == "R" else -1.0


def _apply(R: Rotation, origin: np.ndarray, off: np.ndarray) -> np.ndarray:
    """origin (K,3) + R (K) applied to off ((3,) or (K,3)), m."""
    return origin + R.apply(np.ascontiguousarray(off))


def knee_coupling(
    flex_deg: np.ndarray, traits: dict, on: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Non-hinge knee: (adduction deg, internal rotation deg, rollback m) from flexion.

    Tibial internal rotation grows with flexion (screw-home, Lafortune et al. 1992),
    varus-valgus couples weakly, the shank origin moves posteriorly with flexion
    (femoral rollback, a moving flexion axis). All zero when ``on`` is False.
    """
    if not on:
        z = np.zeros_like(flex_deg)
        return z, z.copy(), z.copy()
    f = flex_deg
    add = traits["knee_add_per_flex"] * f + traits["knee_add_quad"] * f * f
    rot = traits["knee_rot_per_flex"] * f
    roll = -traits["knee_rollback_m_per_90deg"] * f / 90.0
    return add, rot, roll


def build_chain(sub, plan: MotionPlan, switches: dict) -> dict:
    """Bone rotations (segment -> lab) and origins (K,3 m) of all segments.

    Returns dict with ``bone_R``, ``bone_origin_m`` and per-side knee (flex, add, rot) in
    ``knee_input`` (the generating angles). Paper sec. 3.3 (truth = bone kinematics).
    """
    # quaternion arrays (scalar last) composed in NumPy; Rotation objects only at the end
    q_pel = qmul(
        qmul(qaxis(2, plan.yaw_rad), _B.as_quat()),
        _q_zxy(-plan.pelvis_tilt_deg, plan.pelvis_obl_deg, plan.pelvis_rot_deg),
    )
    pelvis_R = Rotation.from_quat(q_pel)
    k = plan.t_s.size
    pelvis_o = np.column_stack([plan.pelvis_xy_m, plan.pelvis_z_m])
    bone_R = {"pelvis": pelvis_R}
    bone_o = {"pelvis": pelvis_o}
    knee_in = {}
    hip_r = sub.hip_centre_local_m
    for s in ("R", "L"):
        sg = side_sign(s)
        j = plan.joints[s]
        add, rot, roll = knee_coupling(j["knee_flex"], sub.traits, switches["nonhinge_knee"])
        q_th = qmul(q_pel, _q_zxy(j["hip_flex"], sg * j["hip_add"], sg * j["hip_rot"]))
        q_sh = qmul(q_th, _q_zxy(-j["knee_flex"], sg * add, sg * rot))
        q_ft = qmul(
            q_sh,
            qmul(
                qaxis(2, np.radians(j["ankle"])),
                qaxis(1, np.full(k, np.radians(-sg * sub.traits["toe_out_deg"]))),
            ),
        )
        thigh_R, shank_R, foot_R = (
            Rotation.from_quat(q_th),
            Rotation.from_quat(q_sh),
            Rotation.from_quat(q_ft),
        )
        hip_o = _apply(pelvis_R, pelvis_o, np.array([hip_r[0], hip_r[1], sg * hip_r[2]]))
        knee_off = np.zeros((k, 3))
        knee_off[:, 0] = roll
        knee_off[:, 1] = -sub.thigh_length_m
        knee_o = _apply(thigh_R, hip_o, knee_off)
        ankle_o = _apply(shank_R, knee_o, np.array([0.0, -sub.shank_length_m, 0.0]))
        bone_R.update({f"thigh_{s}": thigh_R, f"shank_{s}": shank_R, f"foot_{s}": foot_R})
        bone_o.update({f"thigh_{s}": hip_o, f"shank_{s}": knee_o, f"foot_{s}": ankle_o})
        knee_in[s] = (j["knee_flex"], add, rot)
    return {"bone_R": bone_R, "bone_origin_m": bone_o, "knee_input": knee_in}


def knee_jcs_deg(thigh_R: Rotation, shank_R: Rotation, side: str) -> np.ndarray:
    """Knee (flexion, adduction, internal rotation), deg, Grood & Suntay JCS (K,3).

    Intrinsic Z-X-Y decomposition of thigh^-1 * shank; flexion = -Z angle (+ in flexion),
    adduction/rotation side-signed. Paper sec. 3.3 (truth knee angle).
    """
    eul = rmul(thigh_R.inv(), shank_R).as_euler("ZXY", degrees=True)
    sg = side_sign(side)
    return np.column_stack([-eul[:, 0], sg * eul[:, 1], sg * eul[:, 2]])


def anatomical_offsets(sub) -> dict[str, tuple[str, np.ndarray]]:
    """Nominal anatomical marker positions: name -> (segment, offset in segment frame, m).

    Marker centres sit one marker radius above the skin/bony landmark. Names follow
    docs/architecture.md (modified Cleveland Clinic set) plus HEAD (on the "trunk").
    """
    mr = sub.marker_radius_m
    pw, pd = sub.pelvis_width_m, sub.pelvis_depth_m
    out: dict[str, tuple[str, np.ndarray]] = {}
    for s in ("R", "L"):
        sg = side_sign(s)
        lt, ls = sub.thigh_length_m, sub.shank_length_m
        r_mid = 0.5 * sub.thigh_width_m
        out[f"{s}ASI"] = ("pelvis", np.array([0.0, 0.0, sg * pw / 2]))
        out[f"{s}PSI"] = ("pelvis", np.array([-pd, 0.0, sg * 0.045]))
        out[f"{s}THI"] = (
            f"thigh_{s}",
            np.array([0.0, -0.55 * lt, sg * (r_mid * (1 + sub.thigh_taper * (0.5 - 0.55)) + mr)]),
        )
        out[f"{s}KNE"] = (f"thigh_{s}", np.array([0.0, -lt, sg * (sub.knee_width_m / 2 + mr)]))
        out[f"{s}KNM"] = (f"thigh_{s}", np.array([0.0, -lt, -sg * (sub.knee_width_m / 2 + mr)]))
        out[f"{s}TIB"] = (
            f"shank_{s}",
            np.array([0.0, -0.55 * ls, sg * (sub.shank_radius_m + 0.012 + mr)]),
        )
        out[f"{s}ANK"] = (
            f"shank_{s}",
            np.array([-0.006, -ls - 0.004, sg * (sub.ankle_width_m / 2 + mr)]),
        )
        out[f"{s}ANM"] = (
            f"shank_{s}",
            np.array([0.006, -ls + 0.004, -sg * (sub.ankle_width_m / 2 + mr)]),
        )
        fl, ha = sub.foot_length_m, sub.ankle_height_m
        out[f"{s}HEE"] = (f"foot_{s}", np.array([-0.25 * fl - mr, -ha + 0.035, 0.0]))
        out[f"{s}TOE"] = (f"foot_{s}", np.array([0.50 * fl, -ha + 0.02 + mr, 0.0]))
    return out


_SKIN_GAINS = {
    "KNE": ("knee", "knee_skin_per_90deg_mm"),
    "KNM": ("knee", "knee_skin_per_90deg_mm"),
    "THI": ("knee", "thigh_skin_per_90deg_mm"),
    "ASI": ("hip", "pelvis_skin_per_90deg_mm"),
    "PSI": ("hip", "pelvis_skin_per_90deg_mm"),
}


def anatomical_markers(
    sub, plan: MotionPlan, chain: dict, params: dict, rng: np.random.Generator, switches: dict
) -> dict[str, np.ndarray]:
    """Anatomical markers + HEAD in the lab (K,3 m), exact positions of the physical markers.

    Includes the subject's fixed palpation error (``sub.landmark_error_m``) and, if
    switched on, skin artefact: flexion-coupled sliding at the knee/thigh/pelvis markers
    (Cappozzo et al. 1996; Leardini et al. 2005) and a few-mm smooth random motion.
    """
    mp = params["markers"]
    t = plan.t_s
    offs = anatomical_offsets(sub)
    names = list(offs)
    skin = switches["skin_markers"]
    noise = (
        smooth_noise(
            rng, t, 3 * len(names), float(mp["skin_knot_s"]), float(mp["skin_noise_mm"]) * 1e-3
        )
        if skin
        else None
    )
    if skin:
        # isotropic smooth skin motion: statistically the same in the bone or the lab frame,
        # so it is added in the lab frame (saves one rotation per marker)
        noise = noise.reshape(t.size, 3, len(names))
    drivers = {}
    for s in ("R", "L"):
        drivers[("knee", s)] = plan.joints[s]["knee_flex"] * (1e-3 / 90.0)
        drivers[("hip", s)] = plan.joints[s]["hip_flex"] * (1e-3 / 90.0)
    out = {}
    for seg in dict.fromkeys(offs[n][0] for n in names):
        idx = [i for i, n in enumerate(names) if offs[n][0] == seg]
        ctx = (names, offs, chain, mp, drivers, noise)
        out.update(_segment_markers(sub, seg, idx, ctx, rng, switches))
    out["HEAD"] = _head_marker(sub, plan, chain, mp, rng, switches)
    return out


def _segment_markers(sub, seg, idx, ctx, rng, switches):
    """The anatomical markers of one segment (lab, m): nominal offset + palpation error, then
    skin noise and flexion-coupled skin sliding (one random sliding direction per marker);
    ``ctx = (names, offsets, chain, marker parameters, sliding drivers, skin noise)``, the same
    for every segment."""
    names, offs, chain, mp, drivers, noise = ctx
    kk = chain["bone_origin_m"][seg].shape[0]
    skin = switches["skin_markers"]
    m = len(idx)
    c_loc = np.zeros((3, m))
    u_loc = np.zeros((3, m))
    drv = np.zeros((kk, m))
    zero = np.zeros(kk)
    for jj, i in enumerate(idx):
        name = names[i]
        c_loc[:, jj] = offs[name][1]
        if switches["landmark_error"]:
            c_loc[:, jj] += sub.landmark_error_m.get(name, np.zeros(3))
        if skin:
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            g = _SKIN_GAINS.get(name[1:])
            if g is not None:
                u_loc[:, jj] = float(mp[g[1]]) * u
                drv[:, jj] = drivers[(g[0], name[0])]
            else:
                drv[:, jj] = zero
    rm = chain["bone_R"][seg].as_matrix().reshape(3 * kk, 3)  # (K*3, 3): BLAS products
    o = chain["bone_origin_m"][seg]
    out = {}
    for jj, i in enumerate(idx):
        p_i = o + (rm @ c_loc[:, jj]).reshape(kk, 3)
        if skin:
            p_i += noise[:, :, i]
            if u_loc[:, jj].any():
                p_i += (rm @ u_loc[:, jj]).reshape(kk, 3) * drv[:, jj : jj + 1]
        out[names[i]] = p_i
    return out


def _head_marker(sub, plan: MotionPlan, chain: dict, mp: dict, rng, switches) -> np.ndarray:
    """HEAD: vertex above the trunk; trunk = pelvis frame flexed by the lumbar share of lean,
    vertical when standing (lab, m)."""
    t = plan.t_s
    trunk_R = rmul(
        Rotation.from_quat(qaxis(2, plan.yaw_rad)),
        _B,
        Rotation.from_quat(qaxis(2, np.radians(-plan.trunk_tilt_deg))),
    )
    _, az = sagittal_chain(
        sub.traits["pelvis_tilt_deg"],
        sub.traits["knee_stand_deg"] - sub.traits["ankle_stand_deg"],
        sub.traits["ankle_stand_deg"],
        sub.hip_centre_local_m,
        sub.thigh_length_m,
        sub.shank_length_m,
    )
    head_len = sub.height_m - (sub.ankle_height_m - az) + 0.0
    tau = np.radians(sub.traits["pelvis_tilt_deg"])
    # head vector in the (anteriorly tilted) pelvis frame so that it is vertical when standing
    head_off = np.array([-0.03, head_len, 0.0])
    head_off = np.array(
        [
            head_off[0] * np.cos(tau) - head_off[1] * np.sin(tau),
            head_off[0] * np.sin(tau) + head_off[1] * np.cos(tau),
            0.0,
        ]
    )
    hoff = np.broadcast_to(head_off, (t.size, 3)).copy()
    if switches["landmark_error"]:
        hoff += sub.landmark_error_m.get("HEAD", np.zeros(3))
    if switches["skin_markers"]:
        hoff += smooth_noise(rng, t, 3, float(mp["skin_knot_s"]), float(mp["skin_noise_mm"]) * 1e-3)
    return _apply(trunk_R, chain["bone_origin_m"]["pelvis"], hoff)
