"""The method's options, one frozen object that validates itself once (sections 2, 4.3, 5).

:class:`MethodOptions` is what the command line, the stages and the one estimation path
(:mod:`analysis.core.estimate`) pass whole: the PCA reference frame (section 2: the paper's B),
the knee-axis estimator (the paper's PCA, Seel et al. 2014, Olsson et al. 2020), the orientation
source of measured IMUs (the file's onboard filter or one estimated from the raw signals,
:mod:`analysis.core.sensors.orientation`), the absolute-angle datum (:mod:`analysis.core.datum.resolve`) and the
standing recording or interval of the ``static`` datum (:class:`StaticRecording`, or ``(t0, t1)``
seconds). A bad value is a one-line :class:`~analysis.errors.InputError` naming the field, as
``MethodOptions.<field>`` (:func:`field_name`); the command line maps field names to its flags
(:mod:`analysis.cli`).

>>> MethodOptions(axis="seel").axis
'seel'
>>> MethodOptions(static=(0.5, 2.0)).static_interval_s
(0.5, 2.0)
>>> MethodOptions(datum="zero")
Traceback (most recent call last):
...
analysis.errors.InputError: MethodOptions.datum: unknown datum 'zero'; expected one of auto, static, paper
>>> MethodOptions(datum="static")
Traceback (most recent call last):
...
analysis.errors.InputError: MethodOptions.datum: 'static' needs MethodOptions.static (a standing recording: a static file or an interval)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analysis.core.datum.resolve import DATUMS
from analysis.core.sensors.orientation import ORIENTATIONS
from analysis.errors import InputError

__all__ = [
    "MethodOptions",
    "StaticRecording",
    "AXES",
    "FRAMES",
    "DATUMS",
    "ORIENTATIONS",
    "field_name",
]

#: the knee-axis estimators: the paper's PCA (section 2), Seel et al. 2014, Olsson et al. 2020
AXES = ("pca", "seel", "olsson")
#: the PCA reference frame whose axis is the sign reference (section 2: the paper's "B", shank)
FRAMES = ("B", "A")
#: what each option is called in an error message
_NOUNS = {
    "frame": "PCA reference frame",
    "axis": "axis estimator",
    "orientation": "orientation source",
    "datum": "datum",
}


def field_name(name: str) -> str:
    """How field ``name`` of :class:`MethodOptions` is named in an error message.

    >>> field_name("datum")
    'MethodOptions.datum'
    """
    return f"MethodOptions.{name}"


@dataclass(frozen=True)
class StaticRecording:
    """A standing recording of the same two sensors, for ``datum="static"``
    (:func:`analysis.core.datum.resolve.static_datum`). Triads: ``thigh`` and ``shank`` are three
    (N, 3) marker arrays each (lab, mm; the same labels as the trial) at ``rate_hz``. IMUs:
    two :class:`analysis.core.sensors.imu.ImuSeries` (``rate_hz`` unused). ``where`` names it in error
    messages."""

    thigh: object
    shank: object
    rate_hz: float = float("nan")
    where: str = "static"


@dataclass(frozen=True)
class MethodOptions:
    """The method's options (module docstring); checked when built.

    frame : one of :data:`FRAMES`. axis : one of :data:`AXES`. orientation : one of
    :data:`ORIENTATIONS` (measured IMUs only; marker triads have their own orientation).
    datum : one of :data:`DATUMS`, applied after the sign. static : the standing reference of
    the ``static`` datum: a :class:`StaticRecording`, ``(t0, t1)`` seconds of the recording
    itself (the output's time base), or the path of a standing recording that the file-level
    API (:mod:`analysis.angle`) reads with the same labels into a :class:`StaticRecording`;
    needed by ``datum="static"``, and otherwise used to report the static datum beside the
    chosen one. Errors name the fields (:func:`field_name`).
    """

    frame: str = "B"
    axis: str = "pca"
    orientation: str = "onboard"
    datum: str = "auto"
    static: StaticRecording | tuple[float, float] | Path | None = None

    def __post_init__(self):
        for name, allowed in (
            ("frame", FRAMES),
            ("axis", AXES),
            ("orientation", ORIENTATIONS),
            ("datum", DATUMS),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise InputError(
                    self.where(name),
                    f"unknown {_NOUNS[name]} {value!r}; expected one of {', '.join(allowed)}",
                )
        if isinstance(self.static, str | Path):
            object.__setattr__(self, "static", Path(self.static))
        elif not (self.static is None or isinstance(self.static, StaticRecording)):
            object.__setattr__(self, "static", self._interval(self.static))
        if self.datum == "static" and self.static is None:
            raise InputError(
                self.where("datum"),
                f"'static' needs {field_name('static')} (a standing recording: a static file "
                "or an interval)",
            )

    def where(self, name: str) -> str:
        """How field ``name`` is named in an error message (:func:`field_name`)."""
        return field_name(name)

    def _interval(self, value) -> tuple[float, float]:
        try:
            t0, t1 = (float(v) for v in value)
        except (TypeError, ValueError):
            raise InputError(
                self.where("static"),
                f"expected an interval (T0, T1) in seconds with T0 < T1, got {value!r}",
            ) from None
        if not (np.isfinite(t0) and np.isfinite(t1) and t0 < t1):
            raise InputError(
                self.where("static"),
                f"expected an interval (T0, T1) in seconds with T0 < T1, got {t0:g},{t1:g}",
            )
        return (t0, t1)

    @property
    def static_recording(self) -> StaticRecording | None:
        """The standing recording, when ``static`` is one (a path must have been read into one
        first: ValueError)."""
        if isinstance(self.static, Path):
            raise ValueError(f"static recording {self.static} not read (analysis.angle reads it)")
        return self.static if isinstance(self.static, StaticRecording) else None

    @property
    def static_path(self) -> Path | None:
        """The standing recording's file, when ``static`` is one still to be read."""
        return self.static if isinstance(self.static, Path) else None

    @property
    def static_interval_s(self) -> tuple[float, float] | None:
        """The standing interval (s), when ``static`` is one."""
        return self.static if isinstance(self.static, tuple) else None

    def check_triads(self) -> None:
        """InputError when an option applies to measured IMUs only (marker triads)."""
        if self.orientation != "onboard":
            raise InputError(
                self.where("orientation"),
                "only with measured IMUs (marker triads have their own orientation)",
            )
