"""Pieces the readers and writers of :mod:`analysis.io` share.

:class:`MarkerData` (what every marker reader returns, with label resolution), the reading
notes (:class:`ReadWarning`, :func:`read_note`), unit factors
(:data:`UNIT_TO_MM`), the marker writers' input checks, label disambiguation
(:func:`unique_labels`). The atomic writers are on the ground floor (:mod:`analysis.files`).
"""

from __future__ import annotations

import difflib
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analysis.core.sensors.imu import ImuSeries
from analysis.errors import InputError
from analysis.files import check_input_file

__all__ = [
    "ReadWarning",
    "read_note",
    "unique_labels",
    "MarkerData",
    "UNIT_TO_MM",
    "check_writer_inputs",
    "STANDARD_GRAVITY_M_S2",
    "NOMINAL_EARTH_FIELD_UT",
    "IMU_UNITS",
    "IMU_QUANTITY",
    "imu_unit_factor",
    "SensorKey",
    "resolve_sensor",
    "read_text",
    "NA_VALUES",
    "parse_numeric_rows",
]

#: at most this many labels are listed in a "marker not found" message
_MAX_LISTED = 40
#: a label renamed by :func:`unique_labels`: ``<label>#<k>`` or ``<label>#col<k>``
_REPEATED = re.compile(r"(.*)#(?:col)?[0-9]+")


class ReadWarning(UserWarning):
    """A legal but unusual file was read with a documented rule (one line, names the file)."""


def read_note(notes: list[str], where: str | Path, what: str) -> None:
    """Record a reading note ``"<where>: <what>"`` in ``notes`` and emit it as a ReadWarning."""
    msg = f"{where}: {' '.join(str(what).split())}"
    notes.append(msg)
    warnings.warn(msg, ReadWarning, stacklevel=3)


def unique_labels(labels: Sequence[str], where: str | Path, notes: list[str]) -> list[str]:
    """Labels made unique: a label found k > 1 times becomes ``label#1`` ... ``label#k``.

    Files may repeat a label (ezc3d and OpenSim read such files); a request for the bare
    label is then ambiguous and :meth:`MarkerData.resolve_label` says so. One note lists the
    repeated labels.
    """
    labels = [str(s) for s in labels]
    counts: dict[str, int] = {}
    for s in labels:
        counts[s] = counts.get(s, 0) + 1
    dup = sorted(s for s, c in counts.items() if c > 1)
    if not dup:
        return labels
    seen: dict[str, int] = {}
    out = []
    for s in labels:
        if counts[s] > 1:
            seen[s] = seen.get(s, 0) + 1
            out.append(f"{s}#{seen[s]}")
        else:
            out.append(s)
    if len(set(out)) != len(out):  # "#k" collided with a real label: number by column
        out = [f"{s}#col{i + 1}" if counts[s] > 1 else s for i, s in enumerate(labels)]
    shown = ", ".join(repr(s) for s in dup[:10])
    read_note(notes, where, f"repeated labels {shown} are read as '<label>#1', '<label>#2', ...")
    return out


@dataclass
class MarkerData:
    """Marker trajectories of one trial.

    Attributes
    ----------
    labels : list[str]
        Marker labels, whitespace-stripped, in file order, unique (a label repeated in the
        file is read as ``label#1``, ``label#2``, ...: :func:`unique_labels`).
    points_mm : ndarray, shape (N, M, 3), float64
        Positions in millimetres, lab frame as stored in the file; NaN where missing.
    rate_hz : float
        Marker sample rate.
    first_frame : int
        Frame number of the first sample as stored in the file (C3D header
        ``first_frame``, 1-based in the file, reported here as ezc3d gives it: 0-based;
        TRC: the first ``Frame#``).
    analog : dict[str, ndarray (Na,)]
        Analog channels by label, in their file units (C3D only; empty for TRC).
    analog_rate_hz : float or None
        Analog sample rate, None when there are no analog channels.
    source : str
        The file the data were read from (or a free-form description).
    start_time_s : float
        Time of the first sample. 0 for C3D (docs/architecture.md: the C3D clock starts
        at its first frame); the first ``Time`` value for TRC.
    notes : list[str]
        Reading notes: legal but unusual features of the file and the rule applied to each
        (each was also emitted once as a :class:`ReadWarning`). Empty for ordinary files.
    analog_units : dict[str, str]
        Unit of each analog channel as the file states it (C3D ``ANALOG:UNITS``, stripped;
        ``""`` when the file gives none); empty for TRC.
    """

    labels: list[str]
    points_mm: np.ndarray
    rate_hz: float
    first_frame: int = 0
    analog: dict[str, np.ndarray] = field(default_factory=dict)
    analog_rate_hz: float | None = None
    source: str = ""
    start_time_s: float = 0.0
    notes: list[str] = field(default_factory=list)
    analog_units: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.labels = [str(lab) for lab in self.labels]
        self.points_mm = np.asarray(self.points_mm, dtype=np.float64)
        where = self.source or "MarkerData"
        if self.points_mm.ndim != 3 or self.points_mm.shape[2] != 3:
            raise InputError(
                where, f"points_mm must have shape (N, M, 3), got {self.points_mm.shape}"
            )
        if self.points_mm.shape[1] != len(self.labels):
            raise InputError(
                where,
                f"{len(self.labels)} labels but {self.points_mm.shape[1]} markers in points_mm",
            )
        if len(set(self.labels)) != len(self.labels):
            dup = sorted({lab for lab in self.labels if self.labels.count(lab) > 1})
            raise InputError(where, f"duplicate marker labels: {', '.join(dup)}")
        if not np.isfinite(self.rate_hz) or self.rate_hz <= 0:
            raise InputError(where, f"marker rate must be > 0 Hz, got {self.rate_hz}")
        self.rate_hz = float(self.rate_hz)

    @property
    def n_frames(self) -> int:
        """Number of samples N."""
        return int(self.points_mm.shape[0])

    @property
    def time_s(self) -> np.ndarray:
        """Sample times in seconds, shape (N,): ``start_time_s + arange(N) / rate_hz``."""
        return self.start_time_s + np.arange(self.n_frames, dtype=np.float64) / self.rate_hz

    @property
    def analog_time_s(self) -> np.ndarray | None:
        """Analog sample times in seconds on the same clock as :attr:`time_s`, or None."""
        if not self.analog or self.analog_rate_hz is None:
            return None
        n = len(next(iter(self.analog.values())))
        return self.start_time_s + np.arange(n, dtype=np.float64) / self.analog_rate_hz

    def find_label(self, label: str) -> str | None:
        """The file's label for a marker name, or None when the file has no such marker.

        Rules, in order: (1) the exact label; (2) the label ignoring leading/trailing spaces;
        (3) a unique ``<prefix>:<label>`` (Vicon subject prefixes, e.g. ``Subject:RTH1`` for
        ``RTH1``). A one-line InputError naming ``source:label`` when the name is ambiguous:
        a label repeated in the file (read as ``label#1``, ``label#2``) or a name found under
        several prefixes (the message lists them).
        """
        if label in self.labels:
            return label
        want = str(label).strip()
        where = f"{self.source}:{want}"
        stripped = [lab for lab in self.labels if lab.strip() == want]
        repeated = [lab for lab in self.labels if (m := _REPEATED.fullmatch(lab)) and m[1] == want]
        if len(stripped) == 1 and not repeated:
            return stripped[0]
        if repeated or stripped:
            cands = repeated or stripped
            raise InputError(
                where,
                f"label occurs {len(cands)} times in the file ({', '.join(cands)}); name one of them",
            )
        prefixed = [
            lab for lab in self.labels if ":" in lab and lab.rpartition(":")[2].strip() == want
        ]
        if len(prefixed) > 1:
            pre = ", ".join(lab.rpartition(":")[0] for lab in prefixed)
            raise InputError(
                where,
                f"ambiguous: found under prefixes {pre}; give the full label, e.g. {prefixed[0]}",
            )
        return prefixed[0] if prefixed else None

    def resolve_label(self, label: str) -> str:
        """The file's label for a requested marker name: :meth:`find_label`, and a one-line
        InputError naming ``source:label`` when it is absent, listing the labels (or, for
        more than 40, the close ones) and the subject prefixes found in the file."""
        found = self.find_label(label)
        if found is None:
            raise InputError(
                f"{self.source}:{str(label).strip()}", self._not_found_text(str(label).strip())
            )
        return found

    def _not_found_text(self, want: str) -> str:
        prefixes = sorted({lab.rpartition(":")[0] for lab in self.labels if ":" in lab})
        pre = f"; prefixes in the file: {', '.join(prefixes)}" if prefixes else ""
        if len(self.labels) <= _MAX_LISTED:
            return f"marker not found; available: {', '.join(self.labels) or '(none)'}{pre}"
        bare = {lab.rpartition(":")[2]: lab for lab in self.labels}
        close = difflib.get_close_matches(want, list(bare), n=6, cutoff=0.5)
        near = ", ".join(bare[c] for c in close) or "(none)"
        return f"marker not found among {len(self.labels)} labels; close labels: {near}{pre}"

    def require_labels(self, names: Sequence[str], what: str = "markers missing") -> list[str]:
        """The file's labels of the markers ``names`` (:meth:`find_label` of each); one
        InputError naming :attr:`source` and listing every name the file lacks, after
        ``what`` (e.g. "required anatomical markers missing")."""
        found = [self.find_label(m) for m in names]
        absent = [m for m, f in zip(names, found, strict=True) if f is None]
        if absent:
            raise InputError(self.source, f"{what}: {' '.join(absent)}")
        return found

    def resolve_labels(self, labels: Sequence[str]) -> list[str]:
        """:meth:`resolve_label` of each name; InputError when two names give the same marker."""
        out = [self.resolve_label(lab) for lab in labels]
        for i, lab in enumerate(out):
            if lab in out[:i]:
                j = out.index(lab)
                raise InputError(
                    f"{self.source}:{labels[i]}",
                    f"marker requested twice ({labels[j]!r} and {labels[i]!r} are both {lab!r})",
                )
        return out

    def label_index(self, label: str) -> int:
        """Column of a marker in :attr:`points_mm` (axis 1), via :meth:`resolve_label`."""
        return self.labels.index(self.resolve_label(label))

    def marker(self, label: str) -> np.ndarray:
        """Positions of one marker, shape (N, 3), millimetres, lab frame, NaN gaps.

        The name is resolved by :meth:`resolve_label` (InputError naming ``source:label``
        when it is absent or ambiguous).
        """
        return self.points_mm[:, self.label_index(label), :].copy()

    def markers(self, labels: Sequence[str]) -> np.ndarray:
        """Positions of several markers, shape (N, len(labels), 3), millimetres.

        Names resolved by :meth:`resolve_labels` (a marker requested twice is an InputError).
        """
        idx = [self.labels.index(lab) for lab in self.resolve_labels(labels)]
        return self.points_mm[:, idx, :].copy()

    def analog_channel(self, label: str) -> np.ndarray:
        """One analog channel, shape (Na,), file units; InputError when absent."""
        if label not in self.analog:
            raise InputError(
                f"{self.source}:{label}",
                f"analog channel not found; available: {', '.join(self.analog) or '(none)'}",
            )
        return np.asarray(self.analog[label]).copy()


#: multiply positions in these units by this factor to get millimetres
UNIT_TO_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0}


def check_writer_inputs(target: Path, labels, points_mm, rate_hz: float, units: str):
    """Shared input checks of the marker writers (``c3d.write_c3d``, ``trc.write_trc``).

    Returns ``(units, labels, points)`` normalised (lower-case unit, str labels, float64
    (N, M, 3) array); raises a one-line InputError naming the file or ``file:field``.
    """
    units = units.strip().lower()
    if units not in UNIT_TO_MM:
        raise InputError(f"{target}:units", f"unsupported units {units!r}; expected m, cm or mm")
    pts = np.asarray(points_mm, dtype=np.float64)
    labels = [str(s) for s in labels]
    if pts.ndim != 3 or pts.shape[2] != 3 or pts.shape[1] != len(labels):
        raise InputError(target, f"points_mm must be (N, {len(labels)}, 3), got {pts.shape}")
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise InputError(f"{target}:rate_hz", f"invalid rate {rate_hz}")
    return units, labels, pts


# ----------------------------------------------------------------------------- IMU readers
#: standard gravity (m/s^2), the factor of an accelerometer in g (CGPM 1901, ISO 80000-3)
STANDARD_GRAVITY_M_S2 = 9.80665

#: µT per "arbitrary unit" of a magnetometer normalised to the local field (Xsens' a.u.): a
#: nominal Earth-field magnitude (25-65 µT at the surface); only the field's direction and
#: relative size matter to the method (VQF takes any unit)
NOMINAL_EARTH_FIELD_UT = 50.0

#: multiply a value in this unit (lower case, spaces removed) by the factor to get the
#: compendium's unit: acceleration m/s^2, angular velocity rad/s, magnetic field µT, time s
IMU_UNITS: dict[str, dict[str, float]] = {
    "acc": {
        **dict.fromkeys(("m/s^2", "m/s2", "m/s²", "m.s-2", "ms-2", "m/s/s", "ms^-2"), 1.0),
        "g": STANDARD_GRAVITY_M_S2,
        "mg": STANDARD_GRAVITY_M_S2 / 1000.0,
    },
    "gyro": {
        **dict.fromkeys(("rad/s", "rad.s-1", "rads-1", "rad/sec", "rad s-1"), 1.0),
        **dict.fromkeys(
            ("deg/s", "°/s", "º/s", "dps", "deg.s-1", "degs-1", "deg/sec", "degrees/s", "degree/s"),
            np.pi / 180.0,
        ),
    },
    "mag": {
        **dict.fromkeys(("ut", "µt", "μt", "microtesla"), 1.0),
        "nt": 1e-3,
        "mt": 1e3,
        "t": 1e6,
        **dict.fromkeys(("g", "gauss"), 100.0),
        **dict.fromkeys(("mg", "mgauss"), 0.1),
        **dict.fromkeys(("a.u.", "au"), NOMINAL_EARTH_FIELD_UT),
    },
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "ns": 1e-9},
}
#: what each kind of IMU signal is, for messages
IMU_QUANTITY = {
    "acc": "acceleration",
    "gyro": "angular velocity",
    "mag": "magnetic field",
    "time": "time",
}


def imu_unit_factor(kind: str, unit: str, where: str | Path) -> float:
    """Factor from ``unit`` to the compendium's unit of ``kind`` (``acc`` -> m/s^2, ``gyro``
    -> rad/s, ``mag`` -> µT, ``time`` -> s; :data:`IMU_UNITS`). A raw voltage (``V``, ``mV``)
    or an unknown unit is a one-line InputError at ``where`` listing the units understood."""
    u = "".join(str(unit).split()).lower()
    table = IMU_UNITS[kind]
    if u in table:
        return table[u]
    if u in ("v", "mv", "uv", "µv", "volt", "volts"):
        raise InputError(
            where,
            f"{IMU_QUANTITY[kind]} channel in {unit!r}: a raw voltage, not a physical unit "
            f"(convert it, or state its unit: {', '.join(sorted(table))})",
        )
    shown = unit if str(unit).strip() else "(none)"
    raise InputError(
        where,
        f"unit {shown!r} is not a unit of {IMU_QUANTITY[kind]}; expected one of "
        f"{', '.join(sorted(table))}",
    )


@dataclass(frozen=True)
class SensorKey:
    """How a recording's sensor can be named: its ``label``, its ``sensor_id``, and other
    ``aliases`` (e.g. an OpenSense body name without its ``_imu`` suffix); ``label`` may be
    ``""`` (then the ID stands for it)."""

    label: str
    sensor_id: str
    aliases: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """The name the sensor is listed and keyed by: its label, else its ID."""
        return self.label or self.sensor_id

    def described(self) -> str:
        """``"label (ID)"``, or the one of them there is (for "not found" messages)."""
        if self.label and self.sensor_id and self.label != self.sensor_id:
            return f"{self.label} ({self.sensor_id})"
        return self.name


def resolve_sensor(where: str | Path, keys: Sequence[SensorKey], name: str) -> int:
    """Index in ``keys`` of the sensor a user's ``name`` refers to, by the rule of
    :func:`analysis.io.opal.read_opal`: the exact label, else the sensor ID, else a unique
    case-insensitive label, else a unique alias. One-line InputError ``where:name`` when no
    sensor or several sensors match, listing what the recording offers."""
    name = str(name).strip()
    rules = (
        lambda k: k.label == name,
        lambda k: k.sensor_id == name,
        lambda k: k.label.casefold() == name.casefold() and bool(k.label),
        lambda k: any(a.casefold() == name.casefold() for a in k.aliases),
    )
    for match in rules:
        found = [i for i, k in enumerate(keys) if match(k)]
        if len(found) > 1:
            both = ", ".join(keys[i].described() for i in found)
            raise InputError(f"{where}:{name}", f"names several sensors ({both}); name one by ID")
        if found:
            return found[0]
    offered = ", ".join(k.described() for k in keys) or "(none)"
    raise InputError(f"{where}:{name}", f"sensor not found; available: {offered}")


def read_text(path: str | Path, what: str) -> str:
    """A text file's content with a UTF-8 byte-order mark removed and ``\\r\\n`` / ``\\r`` line
    ends read as ``\\n``; a file that is not UTF-8 is read as Latin-1 (old Windows exports).
    InputError naming the file when it holds NUL bytes (a binary file), saying it is not ``what``."""
    p = check_input_file(path)
    raw = p.read_bytes()
    if b"\x00" in raw[:4096]:
        raise InputError(p, f"not {what} (a binary file)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    return text.replace("\r\n", "\n").replace("\r", "\n")


#: spellings of a missing value in IMU text exports (besides an empty field)
NA_VALUES = ["", "NaN", "nan", "NAN", "-nan", "-NaN", "NA", "N/A", "null"]


def parse_numeric_rows(
    where: str | Path, lines: Sequence[str], sep: str, columns: Sequence[str], first_line: int
) -> np.ndarray:
    """The data lines of a delimited text table as an (N, len(columns)) float array.

    ``sep`` is one character (tab, comma, semicolon or a single space: consecutive
    separators are empty fields, as the Xsens space-delimited export writes them); an empty
    field or one of :data:`NA_VALUES` is NaN; fields beyond the columns must be empty (a
    trailing separator). ``first_line`` is the 1-based file line of ``lines[0]``, for
    messages. One-line InputError naming ``where`` and the line for a line with fewer
    fields than columns (a truncated file, or another separator inside the file) or with
    values beyond them, and ``where:<column>`` for a value that is not a number.
    """
    import io

    import pandas as pd

    n_cols = len(columns)
    if not lines:
        return np.zeros((0, n_cols))
    text = "\n".join(lines)
    counts = _fields_per_line(text, sep)
    short = np.flatnonzero(counts < n_cols)
    if short.size:
        i = int(short[0])
        raise InputError(
            where,
            f"line {first_line + i} has {counts[i]} fields for {n_cols} columns (a truncated "
            f"line, or a separator other than {sep!r} inside the file)",
        )
    width = int(counts.max())
    names = list(range(width))
    kw = {"sep": sep, "header": None, "names": names, "index_col": False}
    kw.update({"na_values": NA_VALUES, "keep_default_na": False, "engine": "c"})
    try:
        df = pd.read_csv(io.StringIO(text), dtype=np.float64, **kw)
    except (ValueError, pd.errors.ParserError):
        _raise_bad_cell(where, lines, kw, columns, first_line)
        raise  # pragma: no cover - _raise_bad_cell always raises
    vals = df.to_numpy(dtype=np.float64)
    extra = ~np.isnan(vals[:, n_cols:])
    if extra.any():
        i = int(np.flatnonzero(extra.any(axis=1))[0])
        raise InputError(where, f"line {first_line + i} has values beyond the {n_cols} columns")
    return vals[:, :n_cols]


def _fields_per_line(text: str, sep: str) -> np.ndarray:
    """Number of ``sep``-separated fields of each ``\n``-separated line of ``text``, counted
    on its bytes at once (``sep`` is one ASCII character)."""
    b = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    newline = np.flatnonzero(b == 10)
    starts = np.concatenate([[0], newline + 1])
    ends = np.concatenate([newline, [b.size]])
    at = np.flatnonzero(b == ord(sep))
    return np.searchsorted(at, ends) - np.searchsorted(at, starts) + 1


def _raise_bad_cell(where, lines, kw, columns, first_line) -> None:
    """InputError ``where:<column>`` for the first field of ``lines`` that is not a number."""
    import io

    import pandas as pd

    try:
        raw = pd.read_csv(io.StringIO("\n".join(lines)), dtype=str, **kw)
    except (ValueError, pd.errors.ParserError) as exc:
        raise InputError(where, f"unreadable table ({' '.join(str(exc).split())[:100]})") from None
    num = raw.apply(pd.to_numeric, errors="coerce")
    bad = (num.isna() & raw.notna()).to_numpy()
    i, j = (int(v[0]) for v in np.nonzero(bad))
    col = columns[j] if j < len(columns) else f"field {j + 1}"
    raise InputError(f"{where}:{col}", f"line {first_line + i}: not a number: {raw.iat[i, j]!r}")


# ----------------------------------------------------------------------------- IMU records
# What every IMU reader returns (re-exported by analysis.io.imu, the one way in), here so that
# a reader that io/imu dispatches to (io/bids) can build them without importing io/imu.
@dataclass(frozen=True)
class ImuSensorInfo:
    """What a recording says about one sensor: ``sensor_id`` (serial number or device ID;
    the label when the format has none), ``label`` (the file's name for it), ``rate_hz``,
    the ``format`` and ``path`` of the file it came from."""

    sensor_id: str
    label: str
    rate_hz: float
    format: str
    path: str


@dataclass(frozen=True)
class ImuRecording:
    """The sensors of one IMU recording (:mod:`analysis.io.imu`'s docstring): ``sensors``
    {name: ImuSeries} and
    ``info`` {name: ImuSensorInfo} keyed by the names asked for (or every sensor's name),
    ``notes`` (the reading notes, each also emitted as a ReadWarning), ``format`` (one of
    :data:`analysis.io.imu.IMU_FORMATS`) and ``clock`` (how ``time_s`` was made)."""

    sensors: Mapping[str, ImuSeries]
    info: Mapping[str, ImuSensorInfo]
    notes: tuple[str, ...]
    format: str
    clock: str

    def __getitem__(self, name: str) -> ImuSeries:
        """The series of the sensor keyed ``name``."""
        return self.sensors[name]

    @property
    def names(self) -> list[str]:
        """The keys of :attr:`sensors`, in reading order."""
        return list(self.sensors)
