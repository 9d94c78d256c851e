"""Command line: ``python -m analysis angle ...`` (McGrath et al. 2018, sections 2 and 3.3).

``angle --markers FILE --thigh M1,M2,M3 --shank M4,M5,M6 [--frame B|A] --out OUT.csv``
    Simulated IMUs from two marker triads (:mod:`analysis.core.sensors.simimu`, section 3.3) through the
    PCA method (:func:`analysis.angle.angle_from_markers`), flexion sign from the functional knee
    centre (:func:`analysis.core.kinematics.geometry.geometry_from_poses`).
``angle --imu FILE.h5 --thigh LABEL --shank LABEL [--frame B|A] --out OUT.csv``
    Measured IMUs (APDM Opal HDF5, :func:`analysis.angle.angle_from_imu`): filtered orientation
    and gyroscope through the same function, sign from the accelerometer joint position
    (:func:`analysis.core.kinematics.geometry.geometry_from_accelerometers`).

``angle --bids ROOT --subject ID --task T [--session S] [--run R] [--tracksys K] --thigh ...``
or ``angle --motion FILE_motion.tsv --thigh ...``
    A BIDS-Motion recording (:func:`analysis.angle.angle_from_motion`, docs/bids.md): three
    marker labels per segment take the markers path (POS tracked points), one name per segment
    the IMU path (IMU tracked points, e.g. ``--thigh leftThigh``). ``--out-bids DERIV_ROOT``
    also writes a BIDS derivative (:func:`analysis.angle.write_bids_derivative`).

Absolute-angle datum (:mod:`analysis.core.datum.resolve`), both inputs:
``--datum auto`` (default) anatomical zero (straight leg) from the recording alone;
``--datum static --static FILE`` zero at a standing recording of the same subject and sensors
(same labels, same kind of file) or ``--datum static --static-interval T0,T1`` at a standing
interval of this recording (seconds, the output's ``time_s``); ``--datum paper`` eq. 3 as
published. The angle is always wrapped into (-180, 180].

Method options (:class:`analysis.core.options.MethodOptions`, built once from the flags and
checked there): ``--axis pca|seel|olsson`` (both inputs) chooses the knee-axis estimator (the
paper's PCA, Seel et al. 2014, Olsson et al. 2020); ``--orientation
onboard|vqf-offline|vqf6d-heading`` (``--imu`` only) the orientation source: the file's onboard
filter (default), VQF's offline 9D estimate from the raw signals, or magnetometer-free 6D VQF
with the relative heading from the hinge constraint (:mod:`analysis.core.sensors.orientation`). The
sidecar records both, with the axis quality figure and the orientation diagnostics.

Outputs (:func:`analysis.angle.write_outputs`): ``OUT.mot``/``OUT.sto`` is an OpenSim Storage
table ``time, knee_angle_<side>`` in degrees (``--side``, else from the thigh's name);
``OUT.csv`` with header ``time_s,flexion_deg``,
one row per input sample (empty ``flexion_deg`` where it cannot be computed), ``OUT.parquet``
the same two columns as a Parquet table (null where not computable), and ``OUT.json``
(same stem) with the knee axis in both IMU frames, PCA quality, sample rate, sign rule and
margin, the datum (value, rule, evidence, one-sigma uncertainty), the inputs (file, sha256,
labels) and the package version.

An Opal file longer than :data:`analysis.core.daylong.LONG_RECORDING_S` (2 h) with the onboard
orientation is read in pieces in bounded memory (:func:`analysis.angle.angle_from_long_opal`:
the method on its informative windows, every sample's angle, a summary of the day's motion
classes in the sidecar).

Bad input (missing file, unknown extension, corrupt file, unknown label, too few usable
frames, undefined axis, a bad datum option, a static recording that is not a quiet upright
stance) prints one line ``error: <where>: <what>`` on stderr and exits 2
(:func:`analysis.errors.exit_status`).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

from analysis import __version__
from analysis.angle import (
    MAX_GAP_FILL_S,
    angle_from_imu,
    angle_from_imu_files,
    angle_from_imu_folder,
    angle_from_markers,
    angle_from_motion,
    write_bids_derivative,
    write_outputs,
)
from analysis.core.kinematics.filtering import PAPER_LOWPASS_HZ
from analysis.core.options import AXES, DATUMS, ORIENTATIONS, MethodOptions
from analysis.errors import AxisError, InputError, exit_status
from analysis.files import check_input_file
from analysis.io.imu import ReadWarning

__all__ = ["main", "build_parser", "method_options", "FLAGS", "flag_words"]

#: the method options' fields (:func:`analysis.core.options.field_name`, how core names them
#: in its errors and warnings) as the command line names them
FLAGS = {
    "MethodOptions.frame": "--frame",
    "MethodOptions.axis": "--axis",
    "MethodOptions.orientation": "--orientation",
    "MethodOptions.datum": "--datum",
    "MethodOptions.static": "--static/--static-interval",
}


def flag_words(text: str, static_flag: str = "--static/--static-interval") -> str:
    """``text`` with the options' field names in the command line's words (:data:`FLAGS`;
    ``MethodOptions.static`` as ``static_flag``, the flag that gave it).

    >>> flag_words("MethodOptions.datum: 'static' needs MethodOptions.static")
    "--datum: 'static' needs --static/--static-interval"
    """
    for name, flag in FLAGS.items():
        text = text.replace(name, static_flag if name == "MethodOptions.static" else flag)
    return text


def _cli_error(exc: InputError, static_flag: str = "--static/--static-interval") -> InputError:
    """A core error (naming fields) as the command line's (naming flags)."""
    return InputError(flag_words(exc.where, static_flag), flag_words(exc.what, static_flag))


def _triad_labels(text: str, option: str) -> list[str]:
    labels = [s.strip() for s in text.split(",")]
    if len(labels) != 3 or not all(labels):
        raise InputError(option, f"expected three comma-separated marker labels, got {text!r}")
    dup = sorted({lab for lab in labels if labels.count(lab) > 1})
    if dup:  # a triad of two markers has no orientation
        raise InputError(option, f"marker {dup[0]!r} twice in one triad")
    return labels


def build_parser() -> argparse.ArgumentParser:
    """argparse parser with subcommands (currently ``angle``)."""
    p = argparse.ArgumentParser(
        prog="python -m analysis",
        description="Knee flexion from IMUs with the PCA method of McGrath et al. (2018).",
    )
    p.add_argument("--version", action="version", version=f"analysis {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    a = sub.add_parser("angle", help="knee flexion angle from marker triads or IMUs")
    src = a.add_mutually_exclusive_group(required=True)
    src.add_argument("--markers", metavar="FILE", help="C3D or TRC marker file")
    src.add_argument(
        "--imu",
        metavar="FILE",
        help="one IMU file holding the sensors (APDM .h5 or .csv, OpenSim .sto tables, a C3D "
        "file's analog IMU channels, an Xsens .txt, or a table with --columns)",
    )
    src.add_argument(
        "--thigh-imu",
        metavar="FILE",
        help="one Xsens export per sensor: the thigh's (with --shank-imu)",
    )
    src.add_argument(
        "--imu-folder",
        metavar="DIR",
        help="an OpenSense folder of Xsens exports <trial prefix><sensor ID>.txt (with --mappings)",
    )
    src.add_argument(
        "--bids",
        metavar="ROOT",
        help="a BIDS dataset: the _motion.tsv of --subject, --task [--session] [--run] "
        "[--tracksys] (docs/bids.md)",
    )
    src.add_argument(
        "--motion", metavar="FILE", help="one BIDS-Motion *_motion.tsv (its siblings beside it)"
    )
    _bids_arguments(a)
    a.add_argument("--shank-imu", metavar="FILE", help="with --thigh-imu: the shank's export")
    a.add_argument("--mappings", metavar="XML", help="--imu-folder: OpenSense's myIMUMappings.xml")
    a.add_argument(
        "--trial",
        metavar="PREFIX",
        help="--imu-folder: the trial prefix of the file names (default: the mappings')",
    )
    a.add_argument(
        "--columns", metavar="MAP.yaml", help="--imu: a column map for a plain CSV/TSV table"
    )
    a.add_argument(
        "--rate-hz",
        type=float,
        metavar="HZ",
        help="Xsens exports whose header states no sample rate (and no SampleTimeFine)",
    )
    a.add_argument(
        "--thigh",
        help="thigh triad M1,M2,M3 (--markers) or sensor name (--imu, --imu-folder)",
    )
    a.add_argument(
        "--shank",
        help="shank triad M4,M5,M6 (--markers) or sensor name (--imu, --imu-folder)",
    )
    _method_arguments(a)
    a.add_argument(
        "--out",
        metavar="OUT.csv",
        help="output CSV, OUT.parquet for a Parquet table, or OUT.mot / OUT.sto for an OpenSim "
        "Storage table (+ .json)",
    )
    a.add_argument(
        "--out-bids",
        metavar="DERIV_ROOT",
        help="--bids/--motion: also write a BIDS derivative dataset (desc-knee JNTANG)",
    )
    a.add_argument(
        "--side",
        choices=["r", "l", "R", "L"],
        help="the leg of knee_angle_<side> (.mot, --out-bids; default: from --thigh's name)",
    )
    return p


def _bids_arguments(a: argparse.ArgumentParser) -> None:
    """The entities that select a recording of a BIDS dataset (``--bids``)."""
    a.add_argument("--subject", metavar="ID", help="--bids: the sub- label")
    a.add_argument("--task", metavar="T", help="--bids: the task- label")
    a.add_argument("--session", metavar="S", help="--bids: the ses- label")
    a.add_argument("--run", metavar="R", help="--bids: the run- index")
    a.add_argument(
        "--tracksys",
        metavar="K",
        help="--bids: the tracksys- label (default: the one system with the named channels)",
    )


def _method_arguments(a: argparse.ArgumentParser) -> None:
    """The method options' flags (:class:`analysis.core.options.MethodOptions`)."""
    a.add_argument("--frame", choices=["A", "B"], default="B", help="PCA reference frame")
    a.add_argument(
        "--lowpass-hz",
        type=float,
        default=PAPER_LOWPASS_HZ,
        metavar="HZ",
        help="--markers only: zero-phase marker low-pass cutoff after filling gaps up to "
        f"{MAX_GAP_FILL_S:g} s (paper: {PAPER_LOWPASS_HZ:g} Hz; 0 = use the markers as stored)",
    )
    a.add_argument(
        "--datum",
        default="auto",
        metavar="|".join(DATUMS),
        help="absolute-angle datum: auto (default; straight leg = 0 from the recording alone), "
        "static (zero at --static FILE or --static-interval), paper (eq. 3 as published)",
    )
    a.add_argument(
        "--static",
        metavar="FILE",
        help="--datum static: a standing recording of the same subject and sensors, in the "
        "input's form (same labels, same kind of file; THIGH,SHANK files with --thigh-imu; "
        "a trial prefix with --imu-folder)",
    )
    a.add_argument(
        "--static-interval",
        metavar="T0,T1",
        help="--datum static: a standing interval of this recording (s, the output's time_s)",
    )
    a.add_argument(
        "--axis",
        default="pca",
        metavar="|".join(AXES),
        help="knee-axis estimator: pca (default, the paper), seel (Seel et al. 2014), "
        "olsson (Olsson et al. 2020, gyroscopes + accelerometers, robust loss)",
    )
    a.add_argument(
        "--orientation",
        default=None,
        metavar="|".join(ORIENTATIONS),
        help="--imu only: orientation source: onboard (default, the file's), vqf-offline "
        "(VQF offline 9D from the raw signals), vqf6d-heading (magnetometer-free 6D VQF, "
        "relative heading from the hinge constraint)",
    )


def method_options(args: argparse.Namespace, form: str = "markers") -> MethodOptions:
    """The flags as one :class:`~analysis.core.options.MethodOptions` (errors name the flags).

    The flag combinations are the command line's own rule: ``--static`` and
    ``--static-interval`` only with ``--datum static``, and not both; the options object checks
    every value. ``--static`` is the standing recording in the input's ``form`` (a file for
    ``markers``/``imu``, ``THIGH,SHANK`` files for ``files``, a trial prefix for ``folder``;
    the file-level functions of :mod:`analysis.angle` read it)."""
    if args.datum != "static":
        for opt, val in (("--static", args.static), ("--static-interval", args.static_interval)):
            if val is not None:
                raise InputError(opt, f"only with --datum static (got --datum {args.datum})")
    if args.static is not None and args.static_interval is not None:
        raise InputError("--static/--static-interval", "give one of them, not both")
    if args.datum == "static" and args.static is None and args.static_interval is None:
        raise InputError("--datum static", "needs --static FILE or --static-interval T0,T1")
    static = None
    if args.static is not None:
        static = {"files": lambda t: _static_pair(t)[0], "folder": Path}.get(
            form, check_input_file
        )(args.static)
    elif args.static_interval is not None:
        static = tuple(args.static_interval.split(","))
    if form == "markers" and args.orientation is not None:
        raise InputError(
            "--orientation", "only with --imu (marker triads have their own orientation)"
        )
    try:
        return MethodOptions(
            frame=args.frame,
            axis=args.axis,
            orientation=args.orientation or "onboard",
            datum=args.datum,
            static=static,
        )
    except InputError as exc:
        flag = "--static-interval" if args.static_interval is not None else "--static"
        raise _cli_error(exc, flag) from None


def _inputs(args: argparse.Namespace) -> str:
    """Check which flags the input form takes (one-line InputError naming the flag); returns
    the form: "markers", "imu", "files" or "folder"."""
    form = (
        "markers"
        if args.markers
        else "imu"
        if args.imu
        else "files"
        if args.thigh_imu
        else "bids"
        if args.bids or args.motion
        else "folder"
    )
    _bids_inputs(args)
    rules = {
        "--out-bids": (args.out_bids, form == "bids", "only with --bids or --motion"),
        "--shank-imu": (args.shank_imu, form == "files", "only with --thigh-imu"),
        "--mappings": (args.mappings, form == "folder", "only with --imu-folder"),
        "--trial": (args.trial, form == "folder", "only with --imu-folder"),
        "--columns": (args.columns, form == "imu", "only with --imu"),
        "--rate-hz": (args.rate_hz, form not in ("markers", "bids"), "only with IMU inputs"),
    }
    for flag, (value, allowed, why) in rules.items():
        if value is not None and not allowed:
            raise InputError(flag, why)
    needed = {"files": ("--shank-imu",), "folder": ("--mappings",)}.get(form, ())
    for flag in needed:
        if getattr(args, flag[2:].replace("-", "_")) is None:
            raise InputError(
                flag, f"required with --{'thigh-imu' if form == 'files' else 'imu-folder'}"
            )
    for flag in ("--thigh", "--shank"):
        given = getattr(args, flag[2:]) is not None
        if form == "files" and given:
            raise InputError(flag, "not with --thigh-imu/--shank-imu (each file is one sensor)")
        if form != "files" and not given:
            raise InputError(flag, "required" + _offered(args, form, flag))
    if args.rate_hz is not None and not args.rate_hz > 0:
        raise InputError("--rate-hz", f"must be > 0, got {args.rate_hz}")
    return form


#: at most this many of a file's marker labels or sensor names are listed by :func:`_offered`
OFFERED_MAX = 40


def _offered(args: argparse.Namespace, form: str, flag: str) -> str:
    """What a missing ``--thigh``/``--shank`` could name, for its one-line error: the marker
    labels of ``--markers`` or the sensor names of ``--imu`` (at most :data:`OFFERED_MAX`);
    empty for the other forms, or when the file cannot be read (its own error then comes
    once the flag is given)."""
    seg = flag[2:]
    if form not in ("markers", "imu"):
        return ""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ReadWarning)  # said when the file is read for use
            if form == "markers":
                from analysis.io.markers import read_markers  # on use (analysis/angle.py)

                names = list(read_markers(args.markers).labels)
            else:
                from analysis.io.imu import imu_sensor_names

                names = imu_sensor_names(args.imu, columns=args.columns)
    except InputError:
        return ""
    what = f"three {seg} markers M1,M2,M3" if form == "markers" else f"the {seg} sensor's name"
    shown = ", ".join(names[:OFFERED_MAX])
    more = f", ... ({len(names) - OFFERED_MAX} more)" if len(names) > OFFERED_MAX else ""
    return f": {what}; {Path(args.markers or args.imu).name} has {shown or '(none)'}{more}"


def _triads(args: argparse.Namespace) -> tuple[list[str], list[str]]:
    # a marker in both triads (a shared knee marker) is allowed, with a warning
    # (analysis.angle.shared_markers)
    thigh = _triad_labels(args.thigh, "--thigh")
    shank = _triad_labels(args.shank, "--shank")
    if not args.lowpass_hz >= 0:
        raise InputError("--lowpass-hz", f"must be >= 0, got {args.lowpass_hz}")
    return thigh, shank


def _bids_inputs(args: argparse.Namespace) -> None:
    """The output flags and the entity flags of ``--bids`` (one-line InputError)."""
    if args.out is None and args.out_bids is None:
        raise InputError("--out", "required (or --out-bids with --bids/--motion)")
    for flag in ("--subject", "--task", "--session", "--run", "--tracksys"):
        if getattr(args, flag[2:]) is not None and not args.bids:
            raise InputError(flag, "only with --bids")
    if args.bids:
        for flag in ("--subject", "--task"):
            if getattr(args, flag[2:]) is None:
                raise InputError(flag, "required with --bids")


def _markers(args: argparse.Namespace, opts: MethodOptions):
    thigh, shank = _triads(args)
    return angle_from_markers(args.markers, thigh, shank, opts, lowpass_hz=args.lowpass_hz)


def _bids_recording(args: argparse.Namespace, markers: bool) -> Path:
    """The ``_motion.tsv`` of ``--motion``, or of ``--bids`` and the entities: the one whose
    channels hold what ``--thigh`` names (POS tracked points for marker triads, else IMU
    tracked points) when the entities leave several tracking systems."""
    from analysis.io.bids import find_motion, read_motion  # on use (analysis/angle.py)

    if args.motion:
        return check_input_file(args.motion)
    files = find_motion(args.bids, args.subject, args.task, args.session, args.run, args.tracksys)
    if len(files) == 1:
        return files[0]
    want = _triad_labels(args.thigh, "--thigh")[0] if markers else args.thigh
    types = ["POS"] if markers else ["ACCEL", "GYRO", "ANGVEL", "MAGN", "ORNT"]
    hits = []
    for f in files:
        points = read_motion(f).tracked_points(types)
        if any(_fold(p) == _fold(want) for p in points):
            hits.append(f)
    if len(hits) != 1:
        names = ", ".join(f.name for f in (hits or files))
        raise InputError(
            args.bids,
            f"{len(hits)} recordings have {want!r} among their {'/'.join(types)} tracked points "
            f"({names}); give --tracksys (or --run, --session)",
        )
    return hits[0]


def _fold(name: str) -> str:
    return "".join(str(name).split()).casefold()


def _bids(args: argparse.Namespace, opts: MethodOptions):
    """``--bids`` / ``--motion``: marker triads when ``--thigh`` names three, else IMUs."""
    markers = "," in (args.thigh or "")
    path = _bids_recording(args, markers)
    if markers:
        thigh, shank = _triads(args)
        return angle_from_motion(path, thigh, shank, opts, lowpass_hz=args.lowpass_hz)
    return angle_from_motion(path, args.thigh, args.shank, opts)


def _imus(args: argparse.Namespace, form: str, opts: MethodOptions):
    """The IMU forms: one file, one Xsens file per sensor, an OpenSense folder."""
    if form == "imu":
        return angle_from_imu(
            args.imu, args.thigh, args.shank, opts, columns=args.columns, rate_hz=args.rate_hz
        )
    if form == "files":
        pair = None if args.static is None else _static_pair(args.static)
        return angle_from_imu_files(
            args.thigh_imu, args.shank_imu, opts, static_paths=pair, rate_hz=args.rate_hz
        )
    return angle_from_imu_folder(
        args.imu_folder,
        args.trial,
        args.mappings,
        args.thigh,
        args.shank,
        opts,
        static_prefix=args.static,
        rate_hz=args.rate_hz,
    )


def _static_pair(text: str) -> tuple[Path, Path]:
    """``--static THIGH,SHANK`` of the one-file-per-sensor form, both files checked."""
    pair = [s.strip() for s in text.split(",")]
    if len(pair) != 2 or not all(pair):
        raise InputError("--static", f"with --thigh-imu: two files THIGH,SHANK, got {text!r}")
    return check_input_file(pair[0]), check_input_file(pair[1])


def _angle(args: argparse.Namespace) -> int:
    """The ``angle`` command (:func:`main`): compute, write, report; exit status."""
    form = _inputs(args)
    where = (
        args.markers or args.imu or args.thigh_imu or args.imu_folder or args.motion or args.bids
    )
    opts = method_options(
        args, ("markers" if "," in args.thigh else "imu") if form == "bids" else form
    )
    rec = None
    try:
        if form == "markers":
            time_s, res, info = _markers(args, opts)
        elif form == "bids":
            time_s, res, info, rec = _bids(args, opts)
        else:
            time_s, res, info = _imus(args, form, opts)
    except AxisError as e:
        raise InputError(where, f"knee axis undefined: {e}") from None
    except InputError as e:
        raise _cli_error(e) from None
    if args.out is not None:
        write_outputs(Path(args.out), time_s, res, info, side=args.side)
    if args.out_bids is not None:
        write_bids_derivative(args.out_bids, rec, time_s, res, info, side=args.side)
    for n in info.get("reading_notes", []):
        print(f"note: {n}", file=sys.stderr)
    for w in list(res.warnings) + list(info["method_options"].get("warnings", [])):
        print(f"warning: {where}: {flag_words(w)}", file=sys.stderr)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input)."""
    args = build_parser().parse_args(argv)

    def body() -> int:
        # the readers' notes are printed as "note:" lines, not as Python warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ReadWarning)
            return _angle(args)

    return exit_status(body)
