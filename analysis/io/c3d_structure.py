"""The structure of a C3D file, checked in pure Python before ezc3d sees it.

Robustness. ezc3d 1.7.2 raises assorted exceptions (OSError, RuntimeError, ...) on bad files,
silently returns fewer frames for a file truncated inside its data section, and can crash the
interpreter (SIGSEGV) on some corrupted parameter sections. :func:`validate_c3d_structure`
therefore checks, in pure Python and before ezc3d sees the file, what ezc3d needs not to crash
and to read the data it announces: a header with the 0x50 key and a parameter section inside
the file; a processor type ezc3d reads (84 Intel, 85 DEC; 86 MIPS/SGI is refused by ezc3d
1.7.2 itself, and the error says so); parameter records inside the file that follow each
other (ezc3d requires contiguous records) with a known type, at most 7 dimensions, a group id,
character parameters with dimensions, POINT/ANALOG counts and rates stored as numbers, not
empty and convertible; ANALOG:SCALE/OFFSET with a value per channel when present; and a data
section as long as ezc3d's own reading of the sizes needs (like ezc3d, the parameters POINT:USED,
POINT:FRAMES, POINT:SCALE, ANALOG:USED and ANALOG:RATE / point rate decide, not the header).
A parameter of an undeclared group is ignored, as ezc3d ignores it. Every exception ezc3d
still raises becomes a one-line :class:`InputError` naming the file. The fuzzing harness
tests/io/c3d_fuzz.py measures that none of its corrupt files crashes the reader and that no
file from which ezc3d reads the undamaged data is refused (``python tests/io/c3d_fuzz.py N``).

:func:`with_defaults` writes the copy of a file with the parameters a legal file may omit and
ezc3d 1.7.2 needs (the C3D defaults: ANALOG:SCALE 1, OFFSET 0; POINT:USED, POINT:SCALE,
ANALOG:USED, ANALOG:RATE from the header), which :mod:`analysis.io.c3d` hands to ezc3d.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analysis.errors import InputError

__all__ = ["C3dLayout", "c3d_error", "inspect_c3d", "validate_c3d_structure", "with_defaults"]


_BLOCK = 512
_INTEL, _DEC, _MIPS = 84, 85, 86


def c3d_error(path: Path, what: str) -> InputError:
    """The one-line error of a file that is not a valid C3D file (``file: not a valid C3D
    file: what``)."""
    return InputError(path, f"not a valid C3D file: {what}")


# ----------------------------------------------------------------------------- numbers
def _f32(raw: bytes, proc: int) -> float:
    """One 32-bit float of a C3D file: IEEE little-endian (Intel) or VAX F (DEC).

    A DEC float is an IEEE float with its 16-bit words swapped and its exponent 2 higher
    (C3D User Guide, "DEC floating point"); 0 stays 0.
    """
    if proc == _DEC:
        b = bytearray((raw[2], raw[3], raw[0], raw[1]))
        if b[3] or b[2]:
            b[3] = (b[3] - 1) & 0xFF
        raw = bytes(b)
    return struct.unpack("<f", raw)[0]


def _f32_bytes(values, proc: int) -> bytes:
    """Inverse of :func:`_f32` for a sequence of values."""
    out = bytearray()
    for v in values:
        b = bytearray(struct.pack("<f", float(v)))
        if proc == _DEC and float(v) != 0.0:
            b[3] = (b[3] + 1) & 0xFF
            b = bytearray((b[2], b[3], b[0], b[1]))
        out += b
    return bytes(out)


# ----------------------------------------------------------------------------- structure
@dataclass
class _Record:
    """One parameter record: group id, upper-case name, type, dimensions, byte positions."""

    gid: int
    name: str
    ptype: int
    dims: list[int]
    data_pos: int
    link_pos: int
    end: int

    @property
    def count(self) -> int:
        """Number of values (characters count as one string per column for type -1)."""
        n = int(np.prod(self.dims, dtype=np.int64)) if self.dims else 1
        if self.ptype == -1 and self.dims:
            return n // max(self.dims[0], 1) if self.dims[0] else 0
        return n


@dataclass
class C3dLayout:
    """What :func:`validate_c3d_structure` learns about a file (byte positions absolute).

    ``add`` holds the parameters the reader will add before ezc3d reads the file
    ({(group, name): (type, values)}); :meth:`value` sees them as if they were in the file.
    """

    data: bytes
    proc: int
    param_start: int
    data_start_block: int
    n_points: int
    analog_per_frame: int
    samples_per_frame: int
    first_frame: int
    last_frame: int
    header_scale: float
    header_rate_hz: float
    groups: dict[int, str] = field(default_factory=dict)
    params: dict[tuple[str, str], _Record] = field(default_factory=dict)
    add: dict[tuple[str, str], tuple[int, list]] = field(default_factory=dict)
    last_record: _Record | None = None
    max_gid: int = 0

    def value(self, group: str, name: str):
        """First value of a numeric parameter, or None when absent, empty or characters."""
        if (group, name) in self.add:
            return self.add[(group, name)][1][0]
        r = self.params.get((group, name))
        if r is None or r.ptype == -1 or r.count == 0:
            return None
        raw = self.data[r.data_pos : r.data_pos + abs(r.ptype)]
        if r.ptype == 1:
            return struct.unpack("b", raw)[0]
        if r.ptype == 2:
            return struct.unpack("<h", raw)[0]
        return _f32(raw, self.proc)

    def has(self, group: str, name: str) -> bool:
        """Whether the parameter is in the file or among those to be added."""
        return (group, name) in self.params or (group, name) in self.add

    # ezc3d 1.7.2 takes the sizes of the data section from the parameters, not the header
    @property
    def point_rate_hz(self) -> float:
        """POINT:RATE, or the header rate when it is absent or 0 (ezc3d's rule)."""
        v = self.value("POINT", "RATE")
        return float(v) if v else float(self.header_rate_hz)

    @property
    def points(self) -> int:
        """Points per frame ezc3d reads: POINT:USED (0 when absent)."""
        return int(self.value("POINT", "USED") or 0)

    @property
    def channels(self) -> int:
        """Analog channels ezc3d reads: ANALOG:USED (0 when absent)."""
        return int(self.value("ANALOG", "USED") or 0)

    @property
    def subframes(self) -> int:
        """Analog samples per frame ezc3d reads: int(ANALOG:RATE / point rate), or the
        header's samples per frame when the point rate is below 1 Hz (ezc3d's rule)."""
        rate = self.point_rate_hz
        if abs(rate) < 1:
            return self.samples_per_frame
        return int((self.value("ANALOG", "RATE") or 0.0) / rate)

    @property
    def frames(self) -> int:
        """Frames ezc3d reads: POINT:FRAMES when non-zero (int16 read as unsigned, as ezc3d
        does for files of more than 32767 frames), else the header's last - first + 1."""
        v = self.value("POINT", "FRAMES")
        r = self.params.get(("POINT", "FRAMES"))
        if v:
            return int(v) & 0xFFFF if r is not None and r.ptype == 2 else max(int(v), 0)
        return self.last_frame - self.first_frame + 1

    @property
    def float_data(self) -> bool:
        """Float storage: POINT:SCALE < 0 (ezc3d's rule; its default -1 when absent)."""
        v = self.value("POINT", "SCALE")
        return (v if v is not None else -1.0) < 0


def _header(p: Path, data: bytes) -> C3dLayout:
    size = len(data)
    if size == 0:
        raise c3d_error(p, "file is empty")
    if size < _BLOCK + 4:
        raise c3d_error(p, f"file is too short ({size} bytes) for a header and a parameter section")
    if data[1] != 0x50:
        raise c3d_error(p, "header key byte is not 0x50")
    if data[0] < 2:
        raise c3d_error(p, f"parameter section pointer {data[0]} is invalid")
    ps = (data[0] - 1) * _BLOCK
    if ps + 4 > size:
        raise c3d_error(p, "parameter section lies beyond the end of the file (truncated)")
    proc = data[ps + 3]
    if proc == _MIPS:
        raise InputError(
            p,
            "C3D file of the MIPS (SGI) processor type: ezc3d 1.7.2 cannot read this variant "
            "(convert the file to the Intel type with another C3D tool)",
        )
    if proc not in (_INTEL, _DEC):
        raise c3d_error(p, f"unknown processor type {proc} (expected 84 Intel, 85 DEC or 86 MIPS)")
    w = struct.unpack("<5H", data[2:12])
    data_start, spf = struct.unpack("<2H", data[16:20])
    return C3dLayout(
        data=data,
        proc=proc,
        param_start=ps,
        data_start_block=data_start,
        n_points=w[0],
        analog_per_frame=w[1],
        samples_per_frame=spf,
        first_frame=w[2],
        last_frame=w[3],
        header_scale=_f32(data[12:16], proc),
        header_rate_hz=_f32(data[20:24], proc),
    )


def _name(raw: bytes) -> str:
    return "".join(ch if ch.isprintable() else "?" for ch in raw.decode("latin-1")).upper()


def _parameter_record(p: Path, data: bytes, q: int, name: str, gid: int, link_pos: int):
    """Parse the body of a parameter record starting at ``q`` (after the link)."""
    size = len(data)
    if q + 2 > size:
        raise c3d_error(p, f"parameter record {name!r} is cut short")
    ptype = struct.unpack("b", data[q : q + 1])[0]
    ndim = data[q + 1]
    if ptype not in (-1, 1, 2, 4):
        raise c3d_error(p, f"parameter {name!r} has invalid type {ptype}")
    if ndim > 7:  # ezc3d 1.7.2 crashes on e.g. 171 dimensions
        raise c3d_error(p, f"parameter {name!r} has {ndim} dimensions (max 7)")
    q += 2
    if q + ndim > size:
        raise c3d_error(p, f"parameter {name!r} dimensions run past the end of the file")
    dims = list(data[q : q + ndim])
    data_pos = q + ndim
    nbytes = abs(ptype) * (int(np.prod(dims, dtype=np.int64)) if ndim else 1)
    q = data_pos + nbytes
    if q + 1 > size or q + 1 + data[q] > size:
        raise c3d_error(p, f"parameter {name!r} runs past the end of the file")
    return _Record(gid, name, ptype, dims, data_pos, link_pos, q + 1 + data[q])


def _one_record(p: Path, lay: C3dLayout, pos: int) -> tuple[_Record, int]:
    """The group or parameter record at byte ``pos`` and its link (bytes to the next)."""
    data, size = lay.data, len(lay.data)
    nchar, gid = struct.unpack("bb", data[pos : pos + 2])
    if gid == 0:
        raise c3d_error(p, f"parameter record at byte {pos} has group id 0")
    link_pos = pos + 2 + abs(nchar)
    if link_pos + 2 > size:
        raise c3d_error(p, f"parameter record at byte {pos} runs past the end of the file")
    name = _name(data[pos + 2 : link_pos])
    (link,) = struct.unpack("<h", data[link_pos : link_pos + 2])
    q = link_pos + 2
    if gid > 0:
        rec = _parameter_record(p, data, q, name, gid, link_pos)
        if rec.ptype == -1 and not rec.dims:  # ezc3d's Python layer segfaults on these
            where = f"{lay.groups.get(gid, '?')}:{name}"
            raise c3d_error(p, f"parameter {where} is a character parameter without dimensions")
        return rec, link
    if q + 1 > size or q + 1 + data[q] > size:
        raise c3d_error(p, f"group record {name!r} runs past the end of the file")
    lay.groups[-gid] = name
    return _Record(gid, name, 0, [], q, link_pos, q + 1 + data[q]), link


def _walk_parameters(p: Path, lay: C3dLayout) -> None:
    """Walk the parameter records as ezc3d does: contiguous records until a zero link or a
    zero name length; fills ``lay.groups``, ``lay.params`` and ``lay.last_record``."""
    pos, size = lay.param_start + 4, len(lay.data)
    records: list[_Record] = []
    while pos + 2 <= size and lay.data[pos] != 0:
        rec, link = _one_record(p, lay, pos)
        records.append(rec)
        if link == 0:
            break
        if rec.link_pos + link != rec.end:
            raise c3d_error(
                p,
                f"the link of parameter record {rec.name!r} does not point to the next record "
                "(ezc3d 1.7.2 refuses such files)",
            )
        pos = rec.end
    if not lay.groups:
        raise c3d_error(p, "parameter section has no groups")
    for r in records:  # a parameter of an undeclared group is ignored, as ezc3d does
        if r.gid in lay.groups:
            lay.params[(lay.groups[r.gid], r.name)] = r
    lay.max_gid = max(abs(r.gid) for r in records)
    lay.last_record = records[-1]


#: parameters that ezc3d reads as numbers (characters there crash ezc3d 1.7.2)
_NUMERIC = {
    "USED",
    "SCALE",
    "RATE",
    "DATA_START",
    "FRAMES",
    "GEN_SCALE",
    "OFFSET",
    "BITS",
    "GAIN",
    "RATIO",
    "TYPE",
    "ZERO",
    "CORNERS",
    "ORIGIN",
    "CHANNEL",
    "CAL_MATRIX",
}
_CHAR = {"LABELS", "DESCRIPTIONS", "UNITS", "FORMAT"}
_CORE_GROUPS = {"POINT", "ANALOG", "FORCE_PLATFORM", "ROTATION"}
#: scalars ezc3d reads as ``values[0]`` (an empty one is read out of bounds)
_SCALARS = [("POINT", n) for n in ("USED", "SCALE", "RATE", "FRAMES")] + [
    ("ANALOG", n) for n in ("USED", "RATE", "GEN_SCALE")
]


def _check_parameter_types(p: Path, lay: C3dLayout) -> None:
    """Types, shapes and values of the parameters ezc3d dereferences without checking."""
    for (gname, name), r in lay.params.items():
        if gname not in _CORE_GROUPS:
            continue
        where = f"{gname}:{name}"
        if name in _NUMERIC and r.ptype == -1:
            raise c3d_error(p, f"parameter {where} must be numeric, found characters")
        if name.rstrip("0123456789") in _CHAR and r.ptype != -1:
            raise c3d_error(p, f"parameter {where} must be a character array")
    _check_parameter_values(p, lay)


def _check_parameter_values(p: Path, lay: C3dLayout) -> None:
    """Scalars present but empty, negative counts and rates ezc3d cannot convert."""
    for key in _SCALARS:
        if key in lay.params and lay.params[key].count == 0:
            raise c3d_error(p, f"parameter {key[0]}:{key[1]} has no value")
    for key in (("POINT", "USED"), ("ANALOG", "USED")):
        v = lay.value(*key)
        if v is not None and v < 0:
            raise c3d_error(p, f"parameter {key[0]}:{key[1]} is {v}")
    # ezc3d converts the rates to unsigned integers: a negative or non-finite one is undefined
    rate, analog_rate = lay.point_rate_hz, lay.value("ANALOG", "RATE") or 0.0
    if not np.isfinite(rate) or rate <= -1:
        raise c3d_error(p, f"point rate {rate:g} Hz (POINT:RATE, header)")
    if abs(rate) >= 1 and not (np.isfinite(analog_rate / rate) and analog_rate / rate >= 0):
        raise c3d_error(
            p, f"parameter ANALOG:RATE is {analog_rate:g} Hz for a point rate of {rate:g} Hz"
        )


def _series_count(lay: C3dLayout, group: str, name: str) -> int | None:
    """Values of NAME, NAME2, NAME3 ... together (ezc3d concatenates them), None if absent."""
    if (group, name) not in lay.params:
        return None
    n, k = lay.params[(group, name)].count, 2
    while (group, f"{name}{k}") in lay.params:
        n += lay.params[(group, f"{name}{k}")].count
        k += 1
    return n


def _plan_defaults(p: Path, lay: C3dLayout) -> None:
    """Fill ``lay.add``: the parameters ezc3d needs to read the data the header announces.

    Absent POINT:USED / POINT:SCALE / ANALOG:USED / ANALOG:RATE take the header's values
    (ezc3d would read 0 points, float storage, 0 channels, 0 samples per frame); absent
    ANALOG:SCALE / ANALOG:OFFSET take the C3D defaults 1 and 0 (ezc3d 1.7.2 would crash).
    InputError when SCALE or OFFSET is present with fewer values than channels.
    """
    spf = lay.samples_per_frame
    hdr_channels = lay.analog_per_frame // spf if spf else 0
    from_header = [
        ("POINT", "USED", 2, lay.n_points, lay.n_points),
        ("POINT", "SCALE", 4, lay.header_scale, lay.n_points),
        ("ANALOG", "USED", 2, hdr_channels, hdr_channels),
        ("ANALOG", "RATE", 4, lay.point_rate_hz * spf, hdr_channels),
    ]
    for group, name, ptype, value, needed in from_header:
        if needed and not lay.has(group, name):
            lay.add[(group, name)] = (ptype, [value])
    na = lay.channels
    for name, ptype, default in (("SCALE", 4, 1.0), ("OFFSET", 2, 0)):
        n = _series_count(lay, "ANALOG", name)
        if na and n is None:
            lay.add[("ANALOG", name)] = (ptype, [default] * na)
        elif na and n < na:
            raise c3d_error(p, f"parameter ANALOG:{name} has {n} values for {na} analog channels")


def _check_data_length(p: Path, lay: C3dLayout) -> None:
    """The data section must hold the frames announced (ezc3d would silently read fewer)."""
    if lay.data_start_block < 1:
        raise c3d_error(p, "data section pointer is 0")
    per_frame = 4 * lay.points + lay.subframes * lay.channels
    if not per_frame:
        return
    n = lay.frames
    if n < 0:
        raise c3d_error(p, f"last frame {lay.last_frame} is before first frame {lay.first_frame}")
    word = 4 if lay.float_data else 2
    need = (lay.data_start_block - 1) * _BLOCK + n * per_frame * word
    if need > len(lay.data):
        raise c3d_error(
            p,
            f"truncated: {n} frames need {need} bytes but the file has {len(lay.data)} bytes",
        )


def validate_c3d_structure(path: str | Path) -> dict:
    """Check a C3D file's header, parameter section and data length without ezc3d.

    Follows the C3D file format specification (c3d.org, "The C3D File Format User Guide":
    512-byte blocks, header block, parameter section of group and parameter records, data
    section) and the limits of ezc3d 1.7.2 (module docstring). Returns a dict
    (``processor``, ``param_block``, ``data_start_block``, ``n_points``, ``n_analog``,
    ``analog_per_frame`` (samples of all channels per frame), ``n_frames``,
    ``first_frame``, ``last_frame`` (header), ``float_data``, ``header_rate_hz``,
    ``defaults``: the parameters the reader adds, as ``"GROUP:NAME"``) and raises
    :class:`InputError` naming the file when ezc3d would crash, refuse the file or read less
    data than it announces.
    """
    p = Path(path)
    lay = inspect_c3d(p, p.read_bytes())
    return {
        "processor": lay.proc,
        "param_block": lay.data[0],
        "data_start_block": lay.data_start_block,
        "n_points": lay.points,
        "n_analog": lay.channels,
        "analog_per_frame": lay.subframes * lay.channels,
        "n_frames": lay.frames,
        "first_frame": lay.first_frame,
        "last_frame": lay.last_frame,
        "float_data": lay.float_data,
        "header_rate_hz": lay.header_rate_hz,
        "defaults": [f"{g}:{n}" for g, n in lay.add],
    }


def inspect_c3d(p: Path, data: bytes) -> C3dLayout:
    lay = _header(p, data)
    _walk_parameters(p, lay)
    _check_parameter_types(p, lay)
    _plan_defaults(p, lay)
    _check_data_length(p, lay)
    return lay


# ----------------------------------------------------------------------------- patching
def _new_record(name: str, gid: int, body: bytes, last: bool) -> bytes:
    """A group (``gid`` < 0) or parameter record; ``last`` sets the link to 0 (end of list)."""
    nm = name.encode("ascii")
    link = 0 if last else len(body) + 2
    return struct.pack("bb", len(nm), gid) + nm + struct.pack("<h", link) + body


def _new_records(lay: C3dLayout) -> bytes:
    """Records for the parameters ``lay.add`` (and group records for groups not in the file).

    A list of more than 255 values is split into NAME, NAME2, ... (a dimension is one byte;
    ezc3d concatenates the continuations).
    """
    gids = {name: gid for gid, name in lay.groups.items()}
    items: list[tuple[str, int, bytes]] = []
    for (group, name), (ptype, values) in lay.add.items():
        if group not in gids:
            gids[group] = max(lay.max_gid, *gids.values()) + 1
            items.append((group, -gids[group], b"\x00"))
        for k in range(0, len(values), 255):
            chunk = values[k : k + 255]
            if ptype == 4:
                payload = _f32_bytes(chunk, lay.proc)
            else:
                payload = b"".join(struct.pack("<h", int(v)) for v in chunk)
            body = struct.pack("bBB", ptype, 1, len(chunk)) + payload + b"\x00"
            items.append((name if k == 0 else f"{name}{k // 255 + 1}", gids[group], body))
    return b"".join(
        _new_record(nm, gid, body, k == len(items) - 1) for k, (nm, gid, body) in enumerate(items)
    )


def with_defaults(p: Path, lay: C3dLayout) -> bytes:
    """A copy of the file with the parameters ``lay.add`` appended after the last record.

    Missing groups get a group record first. When the parameter section needs more blocks,
    the data section moves and the header's and POINT:DATA_START's data pointers follow.
    """
    data, last, ps = lay.data, lay.last_record, lay.param_start
    body = bytearray(data[ps : last.end])
    body[last.link_pos - ps : last.link_pos - ps + 2] = struct.pack("<h", last.end - last.link_pos)
    section = bytes(body) + _new_records(lay)
    n_blocks = -(-len(section) // _BLOCK)
    if n_blocks > 255:
        raise c3d_error(p, "no room in the parameter section for the default parameters")
    section = bytearray(section.ljust(n_blocks * _BLOCK, b"\x00"))
    section[2] = n_blocks
    param_block = data[0]
    data_block = max(lay.data_start_block, param_block + n_blocks)
    head = bytearray(data[:ps])
    head[16:18] = struct.pack("<H", data_block)
    gap = b"\x00" * ((data_block - param_block - n_blocks) * _BLOCK)
    out = bytearray(head + section + gap + data[(lay.data_start_block - 1) * _BLOCK :])
    ds = lay.params.get(("POINT", "DATA_START"))
    if ds is not None and ds.ptype == 2 and ds.count:
        out[ds.data_pos : ds.data_pos + 2] = struct.pack("<h", data_block)
    return bytes(out)


# ----------------------------------------------------------------------------- reading
