"""The method's options, one frozen object that validates itself once (sections 2, 4.3, 5).

:class:`MethodOptions` is what the command line, the stages and the one estimation path
(:mod:`analysis.core.estimate`) pass whole: the PCA reference frame (section 2: the paper's B),
the knee-axis estimator (the paper's PCA, Seel et al. 2014, Olsson et al. 2020), the orientation
source of measured IMUs (the file's onboard filter or one estimated from the raw signals,
:mod:`analysis.core.sensors.orientation`), the absolute-angle datum (:mod:`analysis.core.datum.resolve`) and the
standing recording or interval of the ``static`` datum (:class:`StaticRecording`, or ``(t0, t1)``
seconds). A bad value is a one-line :class:`~analysis.errors.InputError` naming the option, as
``options:<name>``, or as the command-line flag when the options come from the command line
(``names="cli"``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analysis.core.datum.resolve import DATUMS
from analysis.core.sensors.orientation import ORIENTATIONS
from analysis.errors import InputError

__all__ = ["MethodOptions", "StaticRecording", "AXES", "FRAMES", "DATUMS", "ORIENTATIONS"]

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
#: how each option is named in an error message from the command line
_CLI_NAMES = {
    "frame": "--frame",
    "axis": "--axis",
    "orientation": "--orientation",
    "datum": "--datum",
    "static": "--static/--static-interval",
    "static_interval": "--static-interval",
}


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
    chosen one. names : ``"cli"`` names the options by their
    command-line flags in error messages.
    """

    frame: str = "B"
    axis: str = "pca"
    orientation: str = "onboard"
    datum: str = "auto"
    static: StaticRecording | tuple[float, float] | Path | None = None
    names: str = field(default="", compare=False, repr=False)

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
            what = (
                "needs --static FILE or --static-interval T0,T1"
                if self.names == "cli"
                else "needs a standing recording (a static file or an interval)"
            )
            raise InputError(f"{self.where('datum')} static", what)

    def where(self, name: str) -> str:
        """How option ``name`` is named in an error message."""
        return _CLI_NAMES.get(name, name) if self.names == "cli" else f"options:{name}"

    def _interval(self, value) -> tuple[float, float]:
        try:
            t0, t1 = (float(v) for v in value)
        except (TypeError, ValueError):
            raise InputError(
                self.where("static_interval"),
                f"expected T0,T1 in seconds with T0 < T1, got {value!r}",
            ) from None
        if not (np.isfinite(t0) and np.isfinite(t1) and t0 < t1):
            raise InputError(
                self.where("static_interval"),
                f"expected T0,T1 in seconds with T0 < T1, got {t0:g},{t1:g}",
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
            imus = "--imu" if self.names == "cli" else "measured IMUs"
            raise InputError(
                self.where("orientation"),
                f"only with {imus} (marker triads have their own orientation)",
            )
