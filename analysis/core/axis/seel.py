"""Gyroscope-only hinge-axis identification of Seel et al. (comparison method, paper section 4.1).

McGrath et al. (2018, section 4.1 and Table 1 column "RMSE0 (simSeel)") compare their PCA
axis with the axis identification of Seel, Raisch & Schauer (2014), "IMU-based joint angle
measurement for gait analysis", Sensors 14:6891-6909 (their section 3.1, after Seel,
Schauer & Raisch 2012, "Joint axis and position estimation from inertial measurement data by
exploiting kinematic constraints", IEEE CCA), and then compute the flexion angle with the
paper's own eq. 2/3 method. This module provides only the axis: plug ``axis_A`` /
``axis_B`` into the PCA module's "given axes" entry point.

Model
-----
For a hinge joint the angular velocities of the two segments, each measured in its own
sensor frame, differ only by a rotation about the joint axis plus a rate about that axis.
Their components orthogonal to the axis therefore have equal length at every sample k:

    e_k(j1, j2) = ||g1_k x j1|| - ||g2_k x j2|| = 0,                    (Seel 2014, eq. 1)

with ``g1`` the thigh (frame A) and ``g2`` the shank (frame B) gyroscope, rad/s, and ``j1``,
``j2`` the unit axis in frames A and B. The axes are parametrised in spherical coordinates

    j(phi, theta) = [cos(phi) cos(theta), cos(phi) sin(theta), sin(phi)]   (Seel 2014, eq. 2)

and ``sum_k e_k^2`` is minimised over ``x = (phi1, theta1, phi2, theta2)`` by Gauss-Newton with
Levenberg damping (Levenberg-Marquardt): the step solves ``(J^T J + lam diag(J^T J + 1e-12))
dx = -J^T e``; a step that lowers the cost is accepted and ``lam`` divided by 10, otherwise
``lam`` is multiplied by 10 and the step retried. The Jacobian is analytic:
``d||g x j|| / dj = (|g|^2 j - (g.j) g) / ||g x j||``, chained with ``dj/dphi``, ``dj/dtheta``.
Everything is vectorised over samples.

Multiple starts
---------------
The cost is not convex (and singular at phi = +-pi/2). ``seel_axis`` runs the optimiser
from a deterministic set of starts -- any caller-given starts first, then ``n_starts`` pairs of
directions drawn uniformly on the sphere from ``numpy.random.default_rng(rng_seed)`` -- and
keeps the lowest final cost. (On the real knees of ``../shared/realdata`` 60 random starts all
end in one minimum, 59 of 60 on the Xsens pair, and the optimiser started at the PCA or the
Olsson axes ends there too: local minima are not what limits this estimator on human motion.)

One physical axis (departure from Seel et al. 2014)
---------------------------------------------------
Seel's two unknowns ``j1``, ``j2`` are the same physical axis seen from two sensors; the
gyroscope constraint alone does not say *how* the two are paired beyond their tilt magnitudes
when the motion is nearly planar. If both segments turn about the hinge axis only, ``g1 = a j``
and ``g2 = b j`` (frames A, B), then ``||g1 x j1'|| = |a| sin(a1)`` and ``||g2 x j2'|| = |b|
sin(a2)`` for axes tilted by a1, a2 from the truth in *any* directions: the cost cannot tell
directions apart, and when ``|b| / |a|`` is constant (a squat, hip angle proportional to knee
angle) every pair with ``|a| sin(a1) = |b| sin(a2)`` fits exactly (tests/core/axis/test_seel.py:
``make_leg("squat")``, an exact hinge, gives two free axes 9.5 and 22.5 deg off at zero cost).
Level walking is close to that case: only the small out-of-sagittal rotations carry the
information, and on real legs soft-tissue motion of the housings is of the same size. Measured
(scratch diagnosis, not in the repository): Seel's RMS residual at its optimum is 0.55-0.70 of
the RMS out-of-axis rate on the real human knees of ``../shared/realdata`` (qmt full-body legs,
OpenSim's Xsens pair, the marker clusters of the OpenSim walk) against 0.12-0.33 in the
synthetic cohort world (level walks and TUGs, eight subjects), which therefore does not break
it; a 5 deg step along the least determined direction raises the cost by 0.03-1.0 % on those
knees (1.9-6.2 % in the cohort world, 105-259 % on the APDM pendulum's mechanical hinges).
The optimum then wanders along that valley, mostly in the shank axis, and the two axes end up
mutually inconsistent: on the OpenSim walk (left leg) the median of ``(D_AB j2) . j1`` is 0.86
(30 deg) and the zero-mean knee-angle RMSE against its OpenSim reference is 3.23 deg, 2.21 deg
when the thigh axis is carried into B through the orientations instead; the paper's angle
(eqs. 2-3) needs ``a_A = D_AB a_B`` (section 2), so an inconsistent pair leaks the other
rotations into flexion.

Hence, when both orientations are given (``tie_axes``, the default), the two axes are also
estimated as one: ``j1 = R_AB j2`` with ``R_AB`` the chordal L2 mean rotation of the
``D_AB,k = D_GA,k^T D_GB,k`` (``scipy.spatial.transform.Rotation.mean``; for a hinge
``D_AB,k j2 = j1`` at every sample, so every such mean maps j2 to j1), and Seel's cost ``sum_k
e_k^2`` -- the same gyroscope residual, on the raw gyroscopes -- is minimised over the shank
axis' (phi2, theta2) by the same Levenberg-Marquardt iteration (analytic Jacobian
``(d1 R_AB - d2) dj2/dx``), started from the untied optimum's shank axis and from its thigh
axis carried into B (adding the random starts found no lower minimum on any data set of the
diagnosis). The untied optimum is still computed and returned (``free_axis_A``,
``free_axis_B``, ``free_cost``). Measured effect (before -> after): the OpenSim walk
(``opensim-moco-walk``, marker-triad IMUs), zero-mean RMSE vs its reference 3.39 / 3.23 ->
3.26 / 2.41 deg (right / left; PCA 3.26 / 2.32); OpenSim's Xsens pair (onboard orientations),
zero-mean RMS difference of the Seel-axis and PCA-axis knee angles 6.58 -> 2.38 deg (Olsson
vs PCA: 5.98); ``tests/synthetic.py: wobbly_gait`` (2 deg housing wobble), median axis error
over six walks 10.0 -> 4.6 deg;
``make_leg("squat")`` 9.5 / 22.5 -> 0.0 / 0.0 deg.

The price: a kept tie carries the orientation filter's relative error into the axis. The tie is
therefore kept only where the gyroscopes do not contradict it: if it raises Seel's cost by at
most :data:`MAX_TIE_COST_RISE` (25 %; ``tie_cost / free_cost - 1``). Measured rises: 0.7-3 % on
the wobble walks and the Xsens pair and 10-15 % on the short OpenSim walk, where the tie helped;
57-74 % on the qmt legs with the file's orientations (whose stored quaternions are not of the
gyroscope frame; even frame-corrected, PCA's shank axis is 57-65 deg out of the horizontal
while the leg is still, which a knee axis is not) and 128-890 % on the APDM pendulum, whose
clean hinge constraint sees the filter's orientation error (tied, its Seel and Olsson axes
would be 5.4-7.0 deg apart in frame A instead of 1.0-1.2): those keep Seel's free axes, as
before. Known costs of kept ties: in the synthetic cohort world (eight subjects, trial 6,
onboard filter; rises 0.1-133 %, the walks above 25 % go untied) the median zero-mean RMSE of
level walks goes from 1.86 to 1.91 deg and of TUGs from 3.41 to 3.46 deg (one TUG +0.40 deg;
PCA 1.99 / 3.32, Olsson 1.85 / 3.18); on the qmt legs with ``orientation="vqf6d-heading"``
(rises 8 and 17 %) the Seel-axis knee angle moves from 2.8 / 2.7 to 7.3 / 9.9 deg RMS from the
PCA-axis angle (Olsson's: 3.5 / 3.1). ``tie_axes=False`` gives Seel's two independent axes
(an orientation-free axis, or orientations known to be poor).

Tried on the same data and not adopted (no consistent gain): a Huber loss on ``e_k`` with a
MAD scale (Olsson et al. 2020's robust loss; the top 1 % of samples carry 33-46 % of the cost
on the human knees, yet the OpenSim walk went 3.39 / 3.23 -> 3.41 / 3.47 deg, also on top of
the tie no gain on the wobble walks); dropping samples whose slower segment turns at < 0.2-1
rad/s (noise floor; <= 3.1 deg change on the qmt legs, and 20 s of standing with 0.02 rad/s
noise and bias moves the synthetic axis by <= 0.4 deg); zero-phase low-pass filtering of the
gyroscopes at 3-20 Hz (moves the qmt axes by up to 90 deg, no consistent gain on the
synthetic walks at 2-12 Hz); sample weights ``1 / (|g1| + |g2| + eps)`` on top of the tie
(a 0.2-0.5 deg smaller median error on eight wobble walks); the PCA axis as an extra start (it
converges to the same minimum); the ``max_samples`` stride (stride 2 on the 10000-sample qmt
legs moves the axes by <= 1.6 deg).

Sign pairing
------------
The cost is invariant to the sign of each axis, so the optimiser returns (+-j1, +-j2).
The physically consistent pair is the one where both vectors are the *same* direction of the
joint axis (by construction when tied). The untied pair is resolved by, in order of preference:

* ``"orientation"`` (orientations of both sensors given, as in the paper's angle method):
  the same physical vector satisfies ``j1 = D_AB j2`` with ``D_AB = D_GA^T D_GB`` at every
  sample, so the sign of j2 is chosen to make the median of ``j1 . (D_AB,k j2)`` positive.
* ``"gyro"`` (``rate_hz`` given, no orientations): the hinge constraint says that the
  in-plane angle of the gyro component orthogonal to the axis advances, between the two
  frames, by exactly the joint angle ``q = int (g2.j2 - g1.j1) dt`` (up to a constant and the
  sign convention of the joint angle). For each sign of j2 the phase residual
  ``psi2 - psi1 -+ q`` is computed and the sign whose residual is most nearly constant
  (largest weighted mean resultant length) is kept. This is a heuristic that needs the
  integration to drift little over the record (gyro bias x duration << 1 rad); rows with NaN
  are dropped before integrating, so long gaps should be avoided. On synthetic gait the
  score is ~0.999 for the right sign and ~0.3 for the wrong one, also with 0.02 rad/s noise
  and a 0.02 rad/s bias (tests/core/axis/test_seel.py).
* ``"none"``: no pairing information; both axes returned in canonical form.

In all cases j1 is finally put in canonical form (its largest-magnitude component positive)
and j2 follows j1's flip, so the pairing is preserved. Which side of the body the axis points
to is not decided here (the flexion sign rule of the PCA module does that).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.core.kinematics.linalg import cross3, row_norms
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix
from analysis.errors import InputError

__all__ = [
    "SeelResult",
    "SeelSettings",
    "SeelSettings",
    "seel_axis",
    "seel_cost",
    "sphere_to_axis",
    "axis_to_sphere",
    "MAX_TIE_COST_RISE",
    "TIE_RESIDUAL_FLOOR_RAD_S",
]

#: the tie (module docstring, "One physical axis") is kept only if it raises Seel's cost by at
#: most this fraction of the untied optimum's cost; above, the gyroscopes contradict the
#: orientations' pairing and Seel's two free axes are returned.
MAX_TIE_COST_RISE = 0.25

#: ... plus this RMS residual, rad/s, so that an exact, noise-free hinge (both costs at the
#: rounding floor) keeps its tie: far below any MEMS gyroscope's noise (0.01-0.05 rad/s).
TIE_RESIDUAL_FLOOR_RAD_S = 1e-3


@dataclass(frozen=True)
class SeelResult:
    """Result of :func:`seel_axis`.

    Attributes
    ----------
    axis_A : (3,) unit hinge axis in the thigh sensor frame A (dimensionless).
    axis_B : (3,) unit hinge axis in the shank sensor frame B, sign-paired with ``axis_A``
        (``axis_A ~= D_AB axis_B`` when ``sign_method`` is ``"orientation"``).
    cost : final ``sum_k e_k^2`` of the best start, (rad/s)^2.
    n_iter : Levenberg-Marquardt iterations of the best start.
    converged : whether the best start met the tolerance before ``max_iter``.
    starts_tried : number of starts of the (untied) multi-start search.
    rms_residual_rad_s : ``sqrt(cost / N)``, rad/s (N = finite samples used).
    sign_method : ``"orientation"``, ``"gyro"`` or ``"none"`` (see module docstring).
    start_costs : (starts_tried,) final cost of every start of that search, in the order tried,
        on the optimisation samples (``max_samples``).
    tied : whether the returned axes are one physical axis through the orientations (module
        docstring, "One physical axis"); then ``n_iter`` is that of the tied fit and
        ``converged`` says that both the untied search and the tied fit converged.
    free_cost : ``sum_k e_k^2`` of Seel's untied optimum (two independent axes) on the same
        samples as ``cost``, (rad/s)^2.
    tie_cost : the same for the tied optimum (NaN when no tie was tried);
        ``tie_cost / free_cost - 1`` is what the tie costs in the hinge constraint, the tie is
        kept when that is at most :data:`MAX_TIE_COST_RISE` (above a residual floor of
        :data:`TIE_RESIDUAL_FLOOR_RAD_S`).
    free_axis_A, free_axis_B : the untied optimum, sign-paired as ``sign_method`` says.
    """

    axis_A: np.ndarray
    axis_B: np.ndarray
    cost: float
    n_iter: int
    converged: bool
    starts_tried: int
    rms_residual_rad_s: float
    sign_method: str
    start_costs: np.ndarray
    tied: bool = False
    free_cost: float = float("nan")
    tie_cost: float = float("nan")
    free_axis_A: np.ndarray | None = None
    free_axis_B: np.ndarray | None = None


def sphere_to_axis(phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Unit vector ``[cos phi cos theta, cos phi sin theta, sin phi]`` (Seel 2014 eq. 2).

    phi, theta : rad (arrays broadcast); returns (..., 3).
    """
    phi = np.asarray(phi, dtype=float)
    theta = np.asarray(theta, dtype=float)
    return np.stack(
        [np.cos(phi) * np.cos(theta), np.cos(phi) * np.sin(theta), np.sin(phi)], axis=-1
    )


def axis_to_sphere(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`sphere_to_axis`: (..., 3) vector -> (phi, theta) in rad."""
    v = np.asarray(v, dtype=float)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    phi = np.arcsin(np.clip(v[..., 2], -1.0, 1.0))
    theta = np.arctan2(v[..., 1], v[..., 0])
    return phi, theta


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _norm_grad(g: np.ndarray, j: np.ndarray, eps: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """``||g_k x j||`` (N,) and its gradient w.r.t. j (N, 3):
    ``(|g|^2 j - (g.j) g) / ||g x j||``."""
    n = row_norms(cross3(g, j))
    gg = np.einsum("ij,ij->i", g, g)
    d = (gg[:, None] * j - (g @ j)[:, None] * g) / np.maximum(n, eps)[:, None]
    return n, d


def _sphere_jacobian(phi: float, theta: float) -> np.ndarray:
    """(3, 2) derivative of :func:`sphere_to_axis` w.r.t. (phi, theta)."""
    return np.array(
        [
            [-np.sin(phi) * np.cos(theta), -np.cos(phi) * np.sin(theta)],
            [-np.sin(phi) * np.sin(theta), np.cos(phi) * np.cos(theta)],
            [np.cos(phi), 0.0],
        ]
    )


def _residual_jacobian(
    x: np.ndarray, g1: np.ndarray, g2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Residuals e (N,) in rad/s and their analytic Jacobian (N, 4) w.r.t. x (rad)."""
    phi1, th1, phi2, th2 = x
    n1, d1 = _norm_grad(g1, sphere_to_axis(phi1, th1))
    n2, d2 = _norm_grad(g2, sphere_to_axis(phi2, th2))
    jac = np.hstack([d1 @ _sphere_jacobian(phi1, th1), -(d2 @ _sphere_jacobian(phi2, th2))])
    return n1 - n2, jac


def _tied_residual_jacobian(
    x: np.ndarray, g1: np.ndarray, g2: np.ndarray, r_ab: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Residuals e (N,) with ``j1 = R_AB j2`` (module docstring, "One physical axis") and their
    analytic Jacobian (N, 2) w.r.t. x = (phi2, theta2) of the shank axis."""
    phi, th = x
    j2 = sphere_to_axis(phi, th)
    n1, d1 = _norm_grad(g1, r_ab @ j2)
    n2, d2 = _norm_grad(g2, j2)
    dj2_dx = _sphere_jacobian(phi, th)
    return n1 - n2, (d1 @ r_ab - d2) @ dj2_dx


def seel_cost(
    gyro_thigh_rad_s: np.ndarray,
    gyro_shank_rad_s: np.ndarray,
    axis_A: np.ndarray,
    axis_B: np.ndarray,
) -> float:
    """Seel (2014, eq. 1) cost ``sum_k (||g1_k x j1|| - ||g2_k x j2||)^2``, (rad/s)^2.

    gyro_* : (N, 3) body-frame angular velocity of the thigh (frame A) / shank (frame B),
    rad/s; rows with NaN are ignored. axis_A, axis_B : (3,) axes in frames A and B (normalised
    here).
    """
    g1, g2 = _clean(gyro_thigh_rad_s, gyro_shank_rad_s)
    e = row_norms(cross3(g1, _unit(np.asarray(axis_A, float)))) - row_norms(
        cross3(g2, _unit(np.asarray(axis_B, float)))
    )
    return float(e @ e)


def _clean(g1: np.ndarray, g2: np.ndarray, where: str = "seel_axis") -> tuple:
    g1 = np.asarray(g1, dtype=float)
    g2 = np.asarray(g2, dtype=float)
    if g1.ndim != 2 or g1.shape[1] != 3 or g2.shape != g1.shape:
        raise InputError(where, f"gyro arrays must both be (N, 3), got {g1.shape} and {g2.shape}")
    ok = np.isfinite(g1).all(axis=1) & np.isfinite(g2).all(axis=1)
    return g1[ok], g2[ok]


def _levenberg_marquardt(
    x0: np.ndarray, resjac, max_iter: int, tol: float
) -> tuple[np.ndarray, float, int, bool]:
    """Damped Gauss-Newton from x0 (rad) on ``resjac(x) -> (e, J)``; returns x, cost,
    iterations, converged."""
    x = np.array(x0, dtype=float)
    e, jac = resjac(x)
    cost = float(e @ e)
    lam = 1e-3
    for it in range(1, max_iter + 1):
        jtj = jac.T @ jac
        grad = jac.T @ e
        improved = False
        for _ in range(30):
            a = jtj + lam * np.diag(np.diag(jtj) + 1e-12)
            try:
                dx = -np.linalg.solve(a, grad)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            x_new = x + dx
            e_new, jac_new = resjac(x_new)
            cost_new = float(e_new @ e_new)
            if cost_new <= cost:
                improved = True
                break
            lam *= 10.0
        if not improved:
            return x, cost, it, True  # no descent direction left: at a (local) minimum
        rel = (cost - cost_new) / max(cost, 1e-300)
        x, e, jac, cost = x_new, e_new, jac_new, cost_new
        lam = max(lam / 10.0, 1e-12)
        if rel < tol or np.linalg.norm(dx) < 1e-12:
            return x, cost, it, True
    return x, cost, max_iter, False


def _canonical_flip(v: np.ndarray) -> float:
    """+1 or -1 such that the largest-magnitude component of sign * v is positive."""
    return 1.0 if v[np.argmax(np.abs(v))] >= 0 else -1.0


def _phase_coherence(g1, g2, j1, j2, rate_hz) -> float:
    """Gyro-only pairing score (module docstring, "gyro"): best mean resultant length."""
    w1 = g1 - (g1 @ j1)[:, None] * j1
    w2 = g2 - (g2 @ j2)[:, None] * j2
    # fixed in-plane bases
    x1 = _unit(cross3(j1, np.eye(3)[np.argmin(np.abs(j1))]))
    y1 = cross3(j1, x1)
    x2 = _unit(cross3(j2, np.eye(3)[np.argmin(np.abs(j2))]))
    y2 = cross3(j2, x2)
    psi1 = np.arctan2(w1 @ y1, w1 @ x1)
    psi2 = np.arctan2(w2 @ y2, w2 @ x2)
    qdot = g2 @ j2 - g1 @ j1
    q = np.concatenate([[0.0], np.cumsum(0.5 * (qdot[1:] + qdot[:-1]))]) / rate_hz
    wt = row_norms(w1) * row_norms(w2)
    if wt.sum() <= 0:
        return 0.0
    best = 0.0
    for s in (1.0, -1.0):
        r = psi2 - psi1 - s * q
        best = max(best, float(np.abs(np.sum(wt * np.exp(1j * r))) / wt.sum()))
    return best


def _starts(initial, n_starts: int, rng_seed: int) -> list[np.ndarray]:
    """Start pairs ``[j1, j2]``: the caller's first, then ``n_starts`` seeded random pairs."""
    starts = []
    if initial is not None:
        starts.extend(list(np.asarray(initial, dtype=float).reshape(-1, 2, 3)))
    if n_starts > 0:
        rng = np.random.default_rng(rng_seed)
        starts.extend(list(_unit(rng.standard_normal((n_starts, 2, 3)))))
    if not starts:
        raise InputError("seel_axis", "no start given (n_starts = 0 and no initial)")
    return starts


def _relative_orientations(quat_a, quat_b, n_all: int) -> np.ndarray:
    """(N, 3, 3) ``D_AB = D_GA^T D_GB`` of the two scalar-first sensor -> global orientations
    (NaN rows stay NaN); InputError when they are not (N, 4) like the gyros."""
    qa = np.asarray(quat_a, dtype=float)
    qb = np.asarray(quat_b, dtype=float)
    if qa.shape != (n_all, 4) or qb.shape != qa.shape:
        raise InputError(
            "seel_axis",
            f"orientations must be (N, 4) like the gyros, got {qa.shape}, {qb.shape}",
        )
    return np.einsum("kji,kjl->kil", quat_wxyz_to_matrix(qa), quat_wxyz_to_matrix(qb))


def _pair_signs(j1, j2, g1, g2, d_ab, rate_hz):
    """Sign pairing of the two axes (module docstring): through the orientations
    (``j1 = D_AB j2``, ``d_ab`` from :func:`_relative_orientations`) when given, else the gyro
    phase coherence when ``rate_hz`` is given, else none; then the canonical sign. Returns
    ``(j1, j2, sign_method)``."""
    if d_ab is not None:
        dots = np.einsum("i,kij,j->k", j1, d_ab, j2)
        dots = dots[np.isfinite(dots)]
        if dots.size == 0:
            raise InputError("seel_axis", "orientations are all NaN")
        if np.median(dots) < 0:
            j2 = -j2
        sign_method = "orientation"
    elif rate_hz is not None:
        if not rate_hz > 0:
            raise InputError("seel_axis:rate_hz", f"must be positive, got {rate_hz}")
        if _phase_coherence(g1, g2, j1, -j2, rate_hz) > _phase_coherence(g1, g2, j1, j2, rate_hz):
            j2 = -j2
        sign_method = "gyro"
    else:
        sign_method = "none"
    flip = _canonical_flip(j1)
    j1, j2 = flip * j1, flip * j2
    if sign_method == "none":
        j2 = _canonical_flip(j2) * j2
    return j1, j2, sign_method


def _best_of(starts_x: list[np.ndarray], resjac, max_iter: int, tol: float):
    """Levenberg-Marquardt from every start; ``((x, cost, n_iter, converged), start costs)`` of
    the lowest final cost (the first one on ties: deterministic)."""
    best = None
    costs = np.empty(len(starts_x))
    for i, x0 in enumerate(starts_x):
        sol = _levenberg_marquardt(x0, resjac, max_iter, tol)
        costs[i] = sol[1]
        if best is None or sol[1] < best[1]:
            best = sol
    return best, costs


def _mean_relative_orientation(d_ab: np.ndarray) -> np.ndarray:
    """(3, 3) chordal L2 mean rotation of the finite ``D_AB`` rows (scipy ``Rotation.mean``)."""
    ok = np.isfinite(d_ab.reshape(-1, 9)).all(axis=1)
    if not ok.any():
        raise InputError("seel_axis", "orientations are all NaN")
    return Rotation.from_matrix(d_ab[ok]).mean().as_matrix()


def _tied_fit(j1_free, j2_free, d_ab, g1o, g2o, max_iter, tol):
    """Seel's cost over one physical axis (module docstring, "One physical axis"), started from
    the untied optimum: its shank axis, and its thigh axis carried into B. Returns
    ``(j1, j2, (x, cost, n_iter, converged), start costs)``."""
    r_ab = _mean_relative_orientation(d_ab)
    best, costs = _best_of(
        [np.array(axis_to_sphere(v)) for v in (j2_free, r_ab.T @ j1_free)],
        lambda x: _tied_residual_jacobian(x, g1o, g2o, r_ab),
        max_iter,
        tol,
    )
    j2 = sphere_to_axis(best[0][0], best[0][1])
    j1 = r_ab @ j2
    flip = _canonical_flip(j1)
    return flip * j1, flip * j2, best, costs


@dataclass(frozen=True)
class SeelSettings:
    """The search of :func:`seel_axis` (module docstring).

    n_starts : number of random start pairs (uniform on the sphere, seeded by ``rng_seed``).
    max_iter : Levenberg-Marquardt iterations per start.
    tol : relative cost decrease below which a start counts as converged.
    max_samples : if more finite samples than this, the optimisation uses an evenly strided
        subset of about this size (the sign pairing always uses all samples); None = all.
    tie_axes : with both orientations given, also estimate one physical axis, ``j1 = R_AB j2``
        with ``R_AB`` the mean relative orientation, and return it unless it raises Seel's cost
        by more than :data:`MAX_TIE_COST_RISE` (module docstring, "One physical axis"); False =
        Seel's two independent axes, paired in sign only.
    """

    n_starts: int = 12
    max_iter: int = 200
    rng_seed: int = 0
    tol: float = 1e-10
    max_samples: int | None = 5000
    tie_axes: bool = True


def seel_axis(
    gyro_thigh_rad_s: np.ndarray,
    gyro_shank_rad_s: np.ndarray,
    *,
    quat_thigh_wxyz: np.ndarray | None = None,
    quat_shank_wxyz: np.ndarray | None = None,
    rate_hz: float | None = None,
    initial: np.ndarray | None = None,
    settings: SeelSettings = SeelSettings(),
) -> SeelResult:
    """Identify the knee hinge axis from two gyroscopes (Seel et al. 2014, section 3.1).

    Parameters
    ----------
    gyro_thigh_rad_s, gyro_shank_rad_s : (N, 3) angular velocity of the thigh sensor (frame A)
        and shank sensor (frame B), each in its own body frame, rad/s, same time base. Rows
        with any NaN are dropped.
    initial : optional (K, 2, 3) start pairs ``[j1, j2]`` (frames A, B) tried before the
        random ones (e.g. a previous solution, or the PCA axis).
    quat_thigh_wxyz, quat_shank_wxyz : optional (N, 4) scalar-first orientations sensor ->
        global of A and B (same samples as the gyros); when both are given the two axes are
        one physical axis (``tie_axes``) and the sign pairing uses ``j1 = D_AB j2`` (module
        docstring).
    rate_hz : sample rate, Hz; enables the gyro-only sign pairing when no orientations are
        given.
    settings : :class:`SeelSettings`, the search (starts, iterations, tolerance, the sample
        stride, whether to tie the two axes into one physical axis).

    Returns
    -------
    :class:`SeelResult` with unit axes in frames A and B.

    Raises
    ------
    InputError if the arrays are not (N, 3) or fewer than 10 finite samples remain, or the
    orientation arrays do not match the gyros.
    """
    n_starts, max_iter, rng_seed = settings.n_starts, settings.max_iter, settings.rng_seed
    tol, max_samples, tie_axes = settings.tol, settings.max_samples, settings.tie_axes
    g1_all = np.asarray(gyro_thigh_rad_s, dtype=float)
    g1, g2 = _clean(g1_all, gyro_shank_rad_s)
    if g1.shape[0] < 10:
        raise InputError("seel_axis", f"only {g1.shape[0]} finite gyro samples (need >= 10)")
    step = 1
    if max_samples is not None and g1.shape[0] > max_samples:
        step = int(np.ceil(g1.shape[0] / max_samples))
    g1o, g2o = g1[::step], g2[::step]
    d_ab = None
    if quat_thigh_wxyz is not None and quat_shank_wxyz is not None:
        d_ab = _relative_orientations(quat_thigh_wxyz, quat_shank_wxyz, g1_all.shape[0])
    starts = _starts(initial, n_starts, rng_seed)
    best, costs = _best_of(
        [np.r_[axis_to_sphere(s[0]), axis_to_sphere(s[1])] for s in starts],
        lambda x: _residual_jacobian(x, g1o, g2o),
        max_iter,
        tol,
    )
    x = best[0]
    f1, f2, sign_method = _pair_signs(
        sphere_to_axis(x[0], x[1]), sphere_to_axis(x[2], x[3]), g1, g2, d_ab, rate_hz
    )
    j1, j2, n_iter, converged = f1, f2, *best[2:]
    free_cost, tie_cost, tied = seel_cost(g1, g2, f1, f2), float("nan"), False
    if tie_axes and d_ab is not None:
        t1, t2, fit, _ = _tied_fit(f1, f2, d_ab, g1o, g2o, max_iter, tol)
        tie_cost = seel_cost(g1, g2, t1, t2)
        floor = g1.shape[0] * TIE_RESIDUAL_FLOOR_RAD_S**2
        tied = tie_cost <= (1.0 + MAX_TIE_COST_RISE) * free_cost + floor
        if tied:
            j1, j2, n_iter, converged = t1, t2, fit[2], converged and fit[3]
    cost_all = seel_cost(g1, g2, j1, j2)
    return SeelResult(
        axis_A=j1,
        axis_B=j2,
        cost=cost_all,
        n_iter=int(n_iter),
        converged=bool(converged),
        starts_tried=len(costs),
        rms_residual_rad_s=float(np.sqrt(cost_all / g1.shape[0])),
        sign_method=sign_method,
        start_costs=costs,
        tied=bool(tied),
        free_cost=free_cost,
        tie_cost=tie_cost,
        free_axis_A=f1,
        free_axis_B=f2,
    )
