"""Published numbers at the precision they carry (README, *Checking the published outputs*).

Every computed value carries the precision of the arithmetic that made it. Double precision
rounds each operation to about 1.1e-16 of its magnitude, and the method chains some 1e2
operations (rotations, products, the PCA's eigen decomposition, the RMSE) on angles of tens of
degrees: a residual below :data:`ROUNDING_FLOOR_DEG` = 1e-12° is that arithmetic's rounding
noise, not a measured error. Its digits change with the CPU and the BLAS kernel (the exact
hinge's zero-mean RMSE was published as 8.0e-15°; one machine printed 8.13e-15°, 8.21e-15°
and 8.26e-15° under three OpenBLAS kernels), so it is
published as ``< 1e-12°``, the bound it carries. Every other number is published with a fixed
number of significant digits, 6 in what a figure draws and records
(:data:`analysis.report.figures.DRAWN_DIGITS`).
"""

from __future__ import annotations

import math

__all__ = ["ROUNDING_FLOOR_DEG", "angle_deg_text", "axis_angle_deg"]

#: below this an angle (deg) computed by the method is double-precision rounding noise
ROUNDING_FLOOR_DEG = 1e-12


def angle_deg_text(value_deg: float, spec: str = ".2g", floor_deg: float = ROUNDING_FLOOR_DEG):
    """An angle as published, with its relation: ``"= 0.52°"``, or ``"< 1e-12°"`` when its
    magnitude is below ``floor_deg`` (rounding noise, module docstring); ``"= n/a"`` when not
    finite. ``spec``: the format of a value above the floor (e.g. ``".2g"``, ``".2f"``).

    For the exact-hinge example (section 2: the method recovers an exact hinge's angle), whose
    zero-mean RMSE (eq. 4) is rounding noise.
    """
    v = float(value_deg)
    if not math.isfinite(v):
        return "= n/a"
    if abs(v) < floor_deg:
        return f"< {floor_deg:g}°"
    return f"= {v:{spec}}°"


def axis_angle_deg(a, b) -> float:
    """Angle between the lines of two 3-vectors (sign-insensitive), deg, in [0, 90].

    ``atan2(|a × b|, |a · b|)``, accurate to rounding for any angle: ``arccos`` of the dot
    product (section 3.4's axis error) loses half the digits near 0° (one rounding step of the
    dot product below 1 is 8.5e-7°), which would publish noise as an error.
    """
    ax, ay, az = (float(v) for v in a)
    bx, by, bz = (float(v) for v in b)
    cross = math.hypot(ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx)
    return math.degrees(math.atan2(cross, abs(ax * bx + ay * by + az * bz)))
