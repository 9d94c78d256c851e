"""Magnetic field of the motion-capture room: Earth field plus ferromagnetic dipoles.

The IMUs' onboard filter takes its heading from the magnetometer (paper, section 3.3: the
manufacturer's filter fuses the ±8 gauss magnetometer). Indoors that field is not the
homogeneous Earth field: steel in the floor, force plates and the stool the subject sits on
distort it, most strongly close to the objects. This module models that room field as the
Earth field plus a few point dipoles (field ∝ 1/r³), evaluated vectorised over positions.

Frames: the lab (Vicon) frame, Z up (docs/architecture.md). Positions in metres, field in
microtesla (µT).

Reference for the dipole field: J. D. Jackson, *Classical Electrodynamics*, 3rd ed., eq. 5.56:
``B(r) = µ0/(4π) · (3 r̂ (r̂·m) − m) / |r|³``; with µ0/(4π) = 1e-7 T·m/A the field of a
moment m in A·m² is ``0.1 · (3 r̂ (r̂·m) − m)/|r|³`` µT for r in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "MU0_OVER_4PI_UT_M3_PER_AM2",
    "RoomField",
    "earth_field_ut",
    "dipole_field_ut",
    "FAR_FIELD_STRIDE",
    "field_at",
    "field_along_path",
    "steel_grid",
    "build_room",
]

MU0_OVER_4PI_UT_M3_PER_AM2 = 0.1  # 1e-7 T m / A expressed in µT·m³/(A·m²)


@dataclass(frozen=True)
class RoomField:
    """Earth field (lab frame, µT) plus point dipoles (positions m, moments A·m²).

    ``far_pos_m`` / ``far_moment_am2``: the distributed steel below the floor (at least its
    depth away from any sensor), whose field varies slowly along a trajectory; see
    :func:`field_at`.
    """

    earth_ut: np.ndarray
    dipole_pos_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    dipole_moment_am2: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    min_distance_m: float = 0.05
    far_pos_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    far_moment_am2: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def __call__(self, pos_m: np.ndarray) -> np.ndarray:
        """Field in µT (lab frame) at positions ``pos_m`` (..., 3) m; see :func:`field_at`."""
        return field_at(self, pos_m)

    def along_path(self, path_m: np.ndarray) -> np.ndarray:
        """Field along a densely sampled trajectory (N, 3) m; see :func:`field_along_path`."""
        return field_along_path(self, path_m)


def earth_field_ut(magnitude_ut: float, inclination_deg: float, north_heading_deg: float):
    """Earth field vector in the lab frame, µT.

    ``north_heading_deg`` is the angle of magnetic north from lab +X, counter-clockwise
    about +Z (so the lab heading relative to north is arbitrary, docs/architecture.md
    "Earth frame of the IMUs"); the inclination is positive downward (northern hemisphere,
    e.g. ≈ 65–67° in Massachusetts, NOAA World Magnetic Model 2015).
    """
    inc = np.deg2rad(inclination_deg)
    hd = np.deg2rad(north_heading_deg)
    horiz = np.array([np.cos(hd), np.sin(hd), 0.0])
    return magnitude_ut * (np.cos(inc) * horiz + np.array([0.0, 0.0, -np.sin(inc)]))


def dipole_field_ut(
    pos_m: np.ndarray,
    dipole_pos_m: np.ndarray,
    moment_am2: np.ndarray,
    min_distance_m: float = 0.05,
) -> np.ndarray:
    """Sum of point-dipole fields (Jackson eq. 5.56) at ``pos_m`` (..., 3) m → (..., 3) µT.

    ``dipole_pos_m`` (D, 3) m, ``moment_am2`` (D, 3) A·m². Distances are floored at
    ``min_distance_m`` so a sensor cannot sit inside an object's singularity.
    """
    pos = np.asarray(pos_m, dtype=float)
    dp = np.asarray(dipole_pos_m, dtype=float).reshape(-1, 3)
    mm = np.asarray(moment_am2, dtype=float).reshape(-1, 3)
    out = np.zeros(pos.shape, dtype=float)
    if dp.shape[0] == 0:
        return out
    flat = pos.reshape(-1, 3)
    acc = np.zeros_like(flat)
    for d in range(dp.shape[0]):
        r = flat - dp[d]
        dist = np.maximum(np.sqrt(r[:, 0] ** 2 + r[:, 1] ** 2 + r[:, 2] ** 2), min_distance_m)
        inv3 = MU0_OVER_4PI_UT_M3_PER_AM2 / dist**3
        rdotm = (r[:, 0] * mm[d, 0] + r[:, 1] * mm[d, 1] + r[:, 2] * mm[d, 2]) / dist**2
        acc += (3.0 * rdotm * inv3)[:, None] * r - inv3[:, None] * mm[d]
    return out + acc.reshape(pos.shape)


#: the far (steel) field along a trajectory is evaluated every this many samples
FAR_FIELD_STRIDE = 8


def field_at(room: RoomField, pos_m: np.ndarray) -> np.ndarray:
    """Room field in µT (lab frame) at positions ``pos_m`` (..., 3) m: Earth + all dipoles."""
    pos = np.asarray(pos_m, dtype=float)
    out = np.broadcast_to(room.earth_ut, pos.shape) + dipole_field_ut(
        pos, room.dipole_pos_m, room.dipole_moment_am2, room.min_distance_m
    )
    if room.far_pos_m.shape[0] == 0:
        return out
    return out + dipole_field_ut(pos, room.far_pos_m, room.far_moment_am2, room.min_distance_m)


def field_along_path(room: RoomField, path_m: np.ndarray) -> np.ndarray:
    """:func:`field_at` along a densely sampled trajectory ``path_m`` (N, 3) m, µT.

    The near dipoles are evaluated at every sample; the far ones (the steel, at least the
    floor depth away from a sensor) every :data:`FAR_FIELD_STRIDE` samples and at the last,
    linearly interpolated between: along a 1000 Hz trajectory (a few mm per sample) their
    field changes by far less than the magnetometer noise between those samples.
    """
    pos = np.asarray(path_m, dtype=float)
    n = pos.shape[0]
    if room.far_pos_m.shape[0] == 0 or pos.ndim != 2 or n <= 4 * FAR_FIELD_STRIDE:
        return field_at(room, pos)
    out = np.broadcast_to(room.earth_ut, pos.shape) + dipole_field_ut(
        pos, room.dipole_pos_m, room.dipole_moment_am2, room.min_distance_m
    )
    idx = np.unique(np.append(np.arange(0, n, FAR_FIELD_STRIDE), n - 1))
    far = dipole_field_ut(pos[idx], room.far_pos_m, room.far_moment_am2, room.min_distance_m)
    rows = np.arange(n)
    return out + np.column_stack([np.interp(rows, idx, far[:, c]) for c in range(3)])


def steel_grid(steel: dict) -> tuple[np.ndarray, np.ndarray]:
    """Distributed steel of the building (reinforcing bars, beams) as a grid of point dipoles.

    ``steel`` (params ``magfield.steel``): ``spacing_m`` grid step, ``depth_m`` below the floor,
    ``extent_m`` [x0, x1, y0, y1] relative to the stool, ``moment_sd_am2`` SD of each moment
    component (A·m², normal), ``seed`` of the room (the same lab for every subject and trial).
    Returns (positions (D, 3) m relative to the stool, moments (D, 3) A·m²). The moment SD is
    fitted to the measured height profile of a motion lab's heading disturbance (de Vries et
    al. 2009, Gait Posture 29:535: SD 29 deg at 5 cm above the floor, 3 deg above 1 m).
    """
    x0, x1, y0, y1 = (float(v) for v in steel["extent_m"])
    h = float(steel["spacing_m"])
    xs = np.arange(x0, x1 + 0.5 * h, h)
    ys = np.arange(y0, y1 + 0.5 * h, h)
    gx, gy = np.meshgrid(xs, ys)
    pos = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, -float(steel["depth_m"]))])
    rng = np.random.default_rng(np.random.SeedSequence(int(steel["seed"]), spawn_key=(30000,)))
    return pos, float(steel["moment_sd_am2"]) * rng.standard_normal(pos.shape)


def build_room(
    params: dict,
    seat_xy_m: np.ndarray,
    *,
    disturbance: bool = True,
    extra_dipoles: list[tuple[np.ndarray, np.ndarray]] | None = None,
) -> RoomField:
    """Room field from the ``magfield`` section of params/cohort.yaml.

    Dipole positions in the parameters are given relative to the stool (the seat's
    horizontal position ``seat_xy_m`` at the start of the trial, lab frame, metres; the
    walkway runs along +X from there): the named objects of ``dipoles`` and, when present,
    the distributed steel of ``steel`` (:func:`steel_grid`). ``disturbance_scale`` (default 1)
    multiplies every room dipole moment (0 = the undisturbed Earth field). ``disturbance=False``
    keeps only the Earth field (used for the ideal-configuration tests). ``extra_dipoles``
    (position m, moment A·m²) adds objects, e.g. the magnetised-object fault of
    :mod:`analysis.cohort.faults`.
    """
    earth = earth_field_ut(
        float(params["earth_ut"]),
        float(params["inclination_deg"]),
        float(params["north_heading_deg"]),
    )
    pos, mom, far_pos, far_mom = [], [], np.zeros((0, 3)), np.zeros((0, 3))
    if disturbance:
        origin = np.array([seat_xy_m[0], seat_xy_m[1], 0.0])
        k = float(params.get("disturbance_scale", 1.0))
        for d in params.get("dipoles", []):
            pos.append(origin + np.asarray(d["pos_m"], dtype=float))
            mom.append(k * np.asarray(d["moment_am2"], dtype=float))
        if params.get("steel") and float(params["steel"]["moment_sd_am2"]) > 0:
            sp, sm = steel_grid(params["steel"])
            far_pos, far_mom = origin + sp, k * sm
    for p, m in extra_dipoles or []:
        pos.append(np.asarray(p, dtype=float))
        mom.append(np.asarray(m, dtype=float))
    return RoomField(
        earth_ut=earth,
        dipole_pos_m=np.array(pos, dtype=float).reshape(-1, 3),
        dipole_moment_am2=np.array(mom, dtype=float).reshape(-1, 3),
        min_distance_m=float(params.get("min_distance_m", 0.05)),
        far_pos_m=far_pos,
        far_moment_am2=far_mom,
    )
