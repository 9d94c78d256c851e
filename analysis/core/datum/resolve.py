"""The absolute-angle datum: which eq.-3 angle is the anatomical zero (the straight leg).

Eq. 3 (section 2) gives the knee angle about the PCA axis between two segment frames whose
x axes are the projection of each IMU's own x axis (eq. 2's "initial x-axis") on the plane
perpendicular to the axis. That angle has the right waveform but an arbitrary constant: its
zero is wherever the two IMUs' x axes happen to line up, which depends only on how the
housings sit on the leg (on real trials anything from about 1 to about 210 deg away from the
anatomical angle). The paper reports it as such and names datums as an open problem (sections
3.5 and 4.3). The anatomical convention is 0 deg with the leg straight, flexion positive: the
angle between the segments' long axes about the knee axis. This module finds the eq.-3 angle
of the straight leg from the recording's own physics and subtracts it; the output is always
wrapped into (-180, 180].

The common tool is :func:`vertical_angle_deg`: given one direction seen in each sensor frame
(``v_a`` in A, ``v_b`` in B), the eq.-3 angle of the pose in which those two directions
coincide in the plane perpendicular to the knee axis (``D_S1_S2 ~ Rz(theta)`` maps S2 to S1,
so ``theta = angle(v_S1) - angle(v_S2)`` in that plane).

Evidence, in the order :func:`auto_datum` trusts it (each a
:class:`~analysis.core.datum.evidence.DatumEvidence` with a value, a one-sigma uncertainty and
one line of numbers, :mod:`analysis.core.datum.evidence`; all of them go into the JSON sidecar),
each read on the windows of the motion it is valid for (:func:`analysis.core.motion.classify.
classify_motion`, computed with the flexion sign; ``docs/motion.md``):

* **quiet-upright**: in quiet upright stance anywhere in the recording the thigh and the shank
  are both close to vertical, so the upward vertical seen in each sensor frame gives the eq.-3
  angle of the standing leg. The vertical is the accelerometer's specific force during quiet
  samples (IMUs: free of the onboard filter's tilt error) or the lab vertical through the triad
  orientation (markers). *Quiet*: in a 0.5 s window each sensor's vertical moves by less than
  1 deg RMS (IMUs: gyroscopes below 0.25 rad/s, accelerometer magnitude within 0.5 m/s^2 of g;
  :mod:`analysis.core.kinematics.vertical`). *Upright*: the knee-centre -> sensor vectors point up the
  thigh and down the shank within 45 deg of the vertical; the motion classes can only take
  samples away (a still seated posture, the pause of a squat). Relaxed standing knee flexion of
  healthy adults is 0-5 deg (Perry & Burnfield 2010), hence the one-sigma; a recording that
  extends more than :data:`MAX_BEYOND_STANDING_DEG` beyond its standing posture is flagged. The
  same evidence on a standing recording (a separate static file or an interval) is the
  ``static`` datum.
* **gait-extension:walking**: in level walking the knee comes within a few degrees of full
  extension once per stride (0-5 deg, Perry & Burnfield 2010, ch. 7; Kadaba et al. 1990): the
  median stride minimum of the strides inside the walking and turn windows (a turn is
  stepped) is taken as 2.5 deg.
* **gait-extension:running**: running never extends as far, and less the faster (Novacheck
  1998): each running stride's minimum is taken as a cadence-dependent flexion (15 deg at 150
  steps/min to 25 deg at 250; flagged).
* **sit-to-stand:standing**: every rise ends, and every sit starts, at the standing posture
  (flagged): a repeated sit-to-stand has no standing pause long enough for the quiet test.
* **standing**: relaxed standing, not quiet (flagged).
* **jump**: a jump alone gives no datum (take-off, flight and landing hold no known knee
  angle); flagged when nothing else applies.
* **most-extended** (fallback, flagged): the most extended upright posture of the recording
  (2nd percentile over upright samples), when the geometric straight-leg angle agrees within
  the sensor-bias bound.
* **geometry** (last fallback, flagged): the eq.-3 angle at which the knee-centre -> sensor
  vectors are collinear; sensors off the bone line bias it by tens of degrees.

Where no evidence applies the paper's datum is kept with a warning. Every decision that is
not a quiet-upright stance or a walking recording of at least :data:`MIN_CONFIDENT_STRIDES`
strides is flagged (``confident`` False, a warning line): never a silent guess. A quiet stance or
a walk whose one-sigma exceeds :data:`MAX_CONFIDENT_UNCERTAINTY_DEG` (5 deg) is flagged too.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from analysis.core.datum.evidence import (
    DatumEvidence,
    finite_or_none,
    geometry_evidence,
    jump_datum,
    most_extended_evidence,
    quiet_upright_evidence,
    running_datum,
    sit_to_stand_datum,
    standing_datum,
    standing_evidence,
    walking_datum,
)
from analysis.core.kinematics.geometry import SegmentGeometry
from analysis.core.kinematics.rotations import wrap_deg
from analysis.core.kinematics.vertical import MIN_QUIET_UPRIGHT_S, Vertical
from analysis.core.motion.classify import MotionTimeline
from analysis.errors import InputError

__all__ = [
    "DATUMS",
    "DatumEvidence",
    "DatumResult",
    "DatumInputs",
    "StandingReference",
    "auto_datum",
    "static_datum",
    "paper_datum",
    "unavailable_datum",
    "interval_mask",
    "resolve_datums",
    "apply_datum",
]

#: the datum options (CLI ``--datum``, :class:`analysis.core.options.MethodOptions`)
DATUMS = ("auto", "static", "paper")
#: at least this many strides for a confident gait datum
MIN_CONFIDENT_STRIDES = 3
#: a datum is confident only when its one-sigma uncertainty is at most this (issue 23, step 3):
#: a quiet stance that sways or a walk whose strides disagree is flagged, whatever its rule
MAX_CONFIDENT_UNCERTAINTY_DEG = 5.0
#: two decisive evidences disagreeing by more than this many combined sigmas are reported
CONFLICT_SIGMAS = 2.0
#: a recording that extends this far beyond its standing posture (2nd percentile) says the
#: stance was not straight (a bent standing knee); knees hyperextend a few degrees at most
MAX_BEYOND_STANDING_DEG = 8.0


@dataclass(frozen=True)
class DatumResult:
    """The datum applied to the eq.-3 angle (``flexion = wrap(theta_eq3 - value_deg)``).

    method : "auto", "static" or "paper". value_deg : deg (0 for "paper"; NaN = unavailable).
    uncertainty_deg : one-sigma of the absolute angle's offset from the anatomical angle (NaN
    for the paper datum: unbounded). rule : the evidence that decided. confident : False when
    a fallback decided or evidences disagreed. evidence : every evidence considered.
    warnings : one line each. source : the static recording (file or interval), if any.
    """

    method: str
    value_deg: float
    uncertainty_deg: float
    rule: str
    confident: bool
    evidence: tuple[DatumEvidence, ...] = field(default_factory=tuple)
    warnings: tuple[str, ...] = field(default_factory=tuple)
    source: str = ""

    def as_dict(self) -> dict:
        """JSON-friendly dict for the CLI's sidecar (NaN -> None)."""
        return {
            "method": self.method,
            "value_deg": finite_or_none(self.value_deg),
            "uncertainty_deg": finite_or_none(self.uncertainty_deg),
            "rule": self.rule,
            "confident": bool(self.confident),
            "source": self.source,
            "evidence": [e.as_dict() for e in self.evidence],
            "warnings": list(self.warnings),
        }


# --------------------------------------------------------------------------------------------
# the three datums
# --------------------------------------------------------------------------------------------
def _conflicts(first: DatumEvidence, others: list[DatumEvidence]) -> list[str]:
    out = []
    for e in others:
        sig = CONFLICT_SIGMAS * float(np.hypot(first.uncertainty_deg, e.uncertainty_deg))
        d = float(wrap_deg(e.value_deg - first.value_deg))
        if abs(d) > sig:
            out.append(
                f"datum evidences disagree: {e.rule} {e.value_deg:+.1f} deg is {d:+.1f} deg from "
                f"{first.rule} {first.value_deg:+.1f} deg (> {sig:.1f} deg); {first.rule} kept"
            )
    return out


@dataclass(frozen=True)
class DatumInputs:
    """What the datum reads of one recording (:func:`auto_datum`, :func:`resolve_datums`).

    theta_deg : (N,) eq.-3 angle in the output sign (deg) at ``rate_hz`` (Hz).
    axis_a, axis_b : (3,) the signed knee axes in A and B.
    vertical : the gravity direction for quiet samples (accelerometer or lab vertical).
    tilt : the vertical at every sample (lab vertical or onboard orientation).
    geometry : the recording's :class:`analysis.core.kinematics.geometry.SegmentGeometry`
        (its ``u_a``, ``u_b`` knee-centre -> sensor vectors and ``source``), or None.
    timeline : the motion classes of the same samples (:func:`analysis.core.motion.classify.
        classify_motion`), or None (only the quiet-upright evidence and the fallbacks).
    """

    theta_deg: np.ndarray
    rate_hz: float
    axis_a: np.ndarray
    axis_b: np.ndarray
    vertical: Vertical
    tilt: Vertical
    geometry: SegmentGeometry | None = None
    timeline: MotionTimeline | None = None


@dataclass(frozen=True)
class StandingReference:
    """A standing recording for the ``static`` datum (:func:`resolve_datums`): ``vertical``, a
    separate file's vertical in the two sensor frames, or ``select``, a boolean mask of an
    interval of the recording's own vertical; ``where`` names it in error messages."""

    vertical: Vertical | None = None
    select: np.ndarray | None = None
    where: str = "static"


def _u(geometry: SegmentGeometry | None) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """``(u_a, u_b, source)`` of a geometry, or ``(None, None, "")`` without one."""
    if geometry is None:
        return None, None, ""
    return geometry.u_a, geometry.u_b, geometry.source


def _evidence(inputs: DatumInputs):
    """Every datum evidence of :func:`auto_datum`, in its order (module docstring)."""
    theta_deg, axis_a, axis_b = inputs.theta_deg, inputs.axis_a, inputs.axis_b
    vertical, tilt, timeline = inputs.vertical, inputs.tilt, inputs.timeline
    u_a, u_b, source = _u(inputs.geometry)
    geo = geometry_evidence(axis_a, axis_b, u_a, u_b, source)
    ev = [quiet_upright_evidence(vertical, axis_a, axis_b, u_a, u_b, timeline)]
    if timeline is None:
        ev.append(DatumEvidence("gait-extension", False, np.nan, np.nan, 0, "no motion classes"))
    else:
        ev += [
            walking_datum(theta_deg, timeline),
            running_datum(theta_deg, timeline),
            sit_to_stand_datum(theta_deg, timeline),
            standing_datum(tilt, axis_a, axis_b, u_a, u_b, timeline),
            jump_datum(timeline),
        ]
    most = most_extended_evidence(theta_deg, tilt, u_a, u_b, geo.value_deg, timeline)
    return ev + [most, _widened(geo, most)]


def _widened(geo: DatumEvidence, most: DatumEvidence) -> DatumEvidence:
    """The geometry evidence with its one-sigma at least its distance from the most extended
    upright posture (when there is one): two fallbacks that disagree by more than the
    geometry's stated spread cannot both be right, and the geometry, which alone is left
    when they disagree beyond :data:`~analysis.core.datum.evidence.GEOMETRY_BIAS_BOUND_DEG`,
    then states that disagreement. It decides no datum on the real trials here: where the
    geometry decided, the most extended posture was missing or its own one-sigma was larger
    (docs/motion.md, "Other cluster triads")."""
    if not (geo.applicable and np.isfinite(most.value_deg)):
        return geo
    gap = abs(float(wrap_deg(most.value_deg - geo.value_deg)))
    if not gap > geo.uncertainty_deg:
        return geo
    return replace(
        geo,
        uncertainty_deg=gap,
        detail=f"{geo.detail}; {gap:.0f} deg from the most extended upright posture: "
        "one-sigma widened to that",
    )


def auto_datum(inputs: DatumInputs) -> DatumResult:
    """The ``auto`` datum from the recording alone (module docstring: evidence and precedence).

    ``inputs`` (:class:`DatumInputs`): the eq.-3 angle in the output sign, the signed knee
    axes, the quiet samples' vertical and every sample's, the geometry and the motion classes
    of the same samples. The first
    applicable evidence decides; a quiet-upright / walking disagreement beyond
    :data:`CONFLICT_SIGMAS` is a warning; everything but a quiet-upright stance or a walk of
    :data:`MIN_CONFIDENT_STRIDES` strides is flagged (``confident`` False, a warning line), and
    so is one whose one-sigma exceeds :data:`MAX_CONFIDENT_UNCERTAINTY_DEG`.
    """
    theta_deg = inputs.theta_deg
    ev = _evidence(inputs)
    chosen = next((e for e in ev if e.applicable), None)
    jumps = next((e for e in ev if e.rule == "jump" and e.n > 0), None)
    if chosen is None:
        why = f"; {jumps.detail}" if jumps is not None else ""
        return DatumResult(
            "auto", 0.0, float("nan"), "none", False, tuple(ev),
            ("absolute-angle datum undetermined (no standing, gait or geometry evidence"
             f"{why}): the eq.-3 datum is kept, the angle is not anatomical",),
        )  # fmt: skip
    firsts = [e for e in ev[:2] if e.applicable and e is not chosen]
    warnings = _conflicts(chosen, firsts)
    beyond = float(np.nanpercentile(wrap_deg(np.asarray(theta_deg, float) - chosen.value_deg), 2))
    if chosen.rule == "quiet-upright" and beyond < -MAX_BEYOND_STANDING_DEG:
        warnings.append(
            f"the knee extends {-beyond:.1f} deg beyond the standing posture (P2): the stance "
            "was probably not straight, the datum is off by that bend"
        )
    strong = chosen.rule == "quiet-upright" or (
        chosen.rule == "gait-extension:walking" and chosen.n >= MIN_CONFIDENT_STRIDES
    )
    if not strong:
        warnings.append(
            f"absolute-angle datum uncertain (+-{chosen.uncertainty_deg:.0f} deg): decided by "
            f"{chosen.rule}: {chosen.detail}"
        )
    elif not chosen.uncertainty_deg <= MAX_CONFIDENT_UNCERTAINTY_DEG:
        warnings.append(
            f"absolute-angle datum uncertain (+-{chosen.uncertainty_deg:.1f} deg, more than "
            f"{MAX_CONFIDENT_UNCERTAINTY_DEG:.0f}): decided by {chosen.rule}: {chosen.detail}"
        )
    if jumps is not None and chosen.rule in ("most-extended", "geometry"):
        warnings.append(f"{jumps.detail}: the datum rests on the fallback {chosen.rule}")
    return DatumResult(
        "auto",
        float(chosen.value_deg),
        float(chosen.uncertainty_deg),
        chosen.rule,
        bool(strong and not warnings),
        tuple(ev),
        tuple(warnings),
    )


def static_datum(
    vertical: Vertical,
    axis_a: np.ndarray,
    axis_b: np.ndarray,
    geometry: SegmentGeometry | None,
    *,
    where: str,
    kind: str = "file",
    select: np.ndarray | None = None,
) -> DatumResult:
    """The ``static`` datum: zero at a standing recording of the same sensors (lab practice).

    ``vertical`` is the standing recording's vertical in the two sensor frames (a separate
    static file, or the main recording with ``select`` marking the interval); the knee axes
    and ``geometry`` (its knee-centre -> sensor vectors; None: not checked upright) are the main
    recording's (the sensors did not move between the two).
    Raises InputError(``where``) when fewer than :data:`MIN_QUIET_UPRIGHT_S` of its samples are
    quiet and upright.
    """
    u_a, u_b, _ = _u(geometry)
    ev = standing_evidence(vertical, axis_a, axis_b, u_a, u_b, rule=f"static-{kind}", select=select)
    if not ev.applicable:
        raise InputError(
            where,
            f"not a quiet upright stance: {ev.detail} (need {MIN_QUIET_UPRIGHT_S:g} s quiet and "
            f"upright)",
        )
    warns = (
        ()
        if u_a is not None
        else ("static datum: upright posture not checked (no joint geometry)",)
    )
    return DatumResult(
        "static", ev.value_deg, ev.uncertainty_deg, ev.rule, True, (ev,), warns, source=where
    )


def paper_datum() -> DatumResult:
    """The paper's datum: eq. 3 exactly as published (value 0; not the anatomical angle)."""
    return DatumResult("paper", 0.0, float("nan"), "eq. 3 as published", False)


def unavailable_datum(method: str, reason: str) -> DatumResult:
    """A datum that could not be computed (value NaN), with the reason as its warning."""
    return DatumResult(method, float("nan"), float("nan"), "unavailable", False, (), (reason,))


# --------------------------------------------------------------------------------------------
# the datum step of the one estimation path (analysis.core.estimate)
# --------------------------------------------------------------------------------------------
def interval_mask(time_s: np.ndarray, interval_s: tuple[float, float], where: str) -> np.ndarray:
    """Samples of ``time_s`` inside ``interval_s = (t0, t1)`` (s, the output's time base).

    Raises InputError(``where``) unless ``t0 < t1`` are finite and inside the recording
    (half a sample period of tolerance at either end).
    """
    t = np.asarray(time_s, float)
    try:
        t0, t1 = (float(v) for v in interval_s)
    except (TypeError, ValueError):
        raise InputError(
            where, f"expected two times T0,T1 in seconds, got {interval_s!r}"
        ) from None
    if not (np.isfinite(t0) and np.isfinite(t1) and t0 < t1):
        raise InputError(where, f"expected T0 < T1 (seconds), got {t0:g},{t1:g}")
    tol = 0.5 * float(np.median(np.diff(t))) if t.size > 1 else 0.0
    if t0 < t[0] - tol or t1 > t[-1] + tol:
        raise InputError(
            where,
            f"interval {t0:g}-{t1:g} s outside the recording ({t[0]:.3f}-{t[-1]:.3f} s)",
        )
    return (t >= t0) & (t <= t1)


def resolve_datums(
    method: str, inputs: DatumInputs, standing: StandingReference | None = None
) -> tuple[DatumResult, dict[str, DatumResult]]:
    """All datums of one recording and the one ``method`` asks for (module docstring).

    ``method`` is one of :data:`DATUMS`, checked by :class:`analysis.core.options.MethodOptions`
    (which also makes sure that ``"static"`` comes with a standing recording). ``paper`` and
    ``auto`` are always computed (from ``inputs``, :class:`DatumInputs`); ``static`` when a
    ``standing`` recording is given (:class:`StandingReference`: a separate file's vertical,
    or a boolean mask of an interval of this recording's ``inputs.vertical``). A static
    recording that is not
    a quiet upright stance raises InputError only when ``method == "static"``; otherwise that
    datum is unavailable (NaN, with the reason). Returns ``(chosen, {method: DatumResult})``.
    """
    standing = StandingReference() if standing is None else standing
    static_vertical, static_select, static_where = (
        standing.vertical,
        standing.select,
        standing.where,
    )
    vertical, axis_a, axis_b = inputs.vertical, inputs.axis_a, inputs.axis_b
    out = {"paper": paper_datum(), "auto": auto_datum(inputs)}
    if static_vertical is not None or static_select is not None:
        kind = "file" if static_vertical is not None else "interval"
        sv = static_vertical if static_vertical is not None else vertical
        try:
            out["static"] = static_datum(
                sv,
                axis_a,
                axis_b,
                inputs.geometry,
                where=static_where,
                kind=kind,
                select=static_select,
            )
        except InputError as exc:
            if method == "static":
                raise
            out["static"] = unavailable_datum("static", str(exc))
    st, au = out.get("static"), out["auto"]
    if method == "static" and au.confident and au.evidence:
        first = DatumEvidence(st.rule, True, st.value_deg, st.uncertainty_deg, 0, "")
        chosen = next(e for e in au.evidence if e.rule == au.rule)
        extra = [
            w.replace("; " + st.rule + " kept", "; static kept")
            for w in _conflicts(first, [chosen])
        ]
        out["static"] = replace(st, warnings=st.warnings + tuple(extra))
    return out[method], out


def apply_datum(res, chosen: DatumResult):
    """``res`` (a :class:`analysis.core.flexion.FlexionResult`) with the datum applied:
    ``flexion = wrap(theta_eq3 - value)`` in (-180, 180], the straight-leg reference moved with
    it, the datum's warnings appended."""
    v = float(chosen.value_deg) if np.isfinite(chosen.value_deg) else 0.0
    return replace(
        res,
        flexion_deg=wrap_deg(np.asarray(res.flexion_deg, float) - v),
        straight_leg_deg=float(wrap_deg(res.straight_leg_deg - v)),
        warnings=tuple(res.warnings) + tuple(chosen.warnings),
    )
