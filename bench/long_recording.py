"""Long two-sensor Opal v5 recordings for the benchmarks of day-long use (issue 26).

The content is the cohort generator's (:func:`analysis.cohort.recording.simulate_recording`):
one subject's TUG trials (sitting, sit-to-stand, walking, a turn, stand-to-sit), a sit-to-stand
test, a level walk and a standing trial, simulated once at the cohort's 128 Hz and tiled into
a periodic day: each cycle is those segments in turn, each turned about the vertical to start at the
heading the last one ended at and joined to it by a 1.5-s turn at a constant rate (the
gyroscope that rate, the accelerometer gravity), followed by a long quiet sit (the TUG's first seated second of raw signals
repeated, the orientation held) so that most of the file is sitting, as a day is. The
magnetometer is the segments' own (not turned): the onboard path does not use it. Written in
chunks with h5py in the layout :func:`analysis.io.opal.write_opal` writes (float32 signals,
as the Opal's own files store them; ``uint64`` microsecond timestamps), into ``build/bench/``;
never committed.

``python bench/long_recording.py --hours 1 --out build/bench/day_1h.h5``
"""

from __future__ import annotations

import argparse
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

#: seconds of quiet sitting appended to each cycle (a day is mostly sitting)
SIT_S = 240.0
#: seconds of the turn that joins two segments
TRANSITION_S = 1.5
#: cohort subject and trials whose motions are tiled
SUBJECT, TUG_TRIALS = "Y1", (6, 7, 8)
LABELS = {"thigh": "Left Thigh", "shank": "Left Shank"}
SIGNALS = (("Accelerometer", "acc_m_s2"), ("Gyroscope", "gyro_rad_s"), ("Magnetometer", "mag_ut"))


def _transition(q0: Rotation, q1: Rotation, mag_ut, rate_hz: float, dur_s: float = TRANSITION_S):
    """A join between two segments: the orientation turned at a constant body rate from ``q0``
    to ``q1`` in ``dur_s``, its gyroscope that rate, its accelerometer gravity in the sensor
    frame; the magnetometer held."""
    n = int(round(dur_s * rate_hz))
    rotvec = (q0.inv() * q1).as_rotvec()
    frac = (np.arange(n) + 0.5) / n
    q = q0 * Rotation.from_rotvec(frac[:, None] * rotvec)
    return {
        "quat_wxyz": q.as_quat(scalar_first=True).astype(np.float32),
        "gyro_rad_s": np.tile(rotvec * rate_hz / n, (n, 1)).astype(np.float32),
        "acc_m_s2": q.inv().apply([0.0, 0.0, 9.81]).astype(np.float32),
        "mag_ut": np.tile(np.asarray(mag_ut, np.float32), (n, 1)),
    }


@lru_cache(maxsize=1)
def cycle() -> dict:
    """One cycle of the day: {placement: {signal: (n, k) float32}}, 128 Hz, with its label
    ``rate_hz`` and ``sensor_id``; segments joined end to end (their headings differ, as the
    segments of a day do)."""
    from analysis.cohort.generate import load_params
    from analysis.cohort.recording import TrialOverrides, simulate_recording
    from analysis.cohort.world import load_world_params
    from analysis.layout import PARAMS_DIR

    params = load_params(PARAMS_DIR / "cohort.yaml")
    world_path = Path(params["world_params"])
    if not world_path.is_absolute():
        world_path = ROOT / world_path
    wp = {**load_world_params(world_path), "seed": int(params["seed"])}
    recs = [simulate_recording(params, wp, SUBJECT, t) for t in TUG_TRIALS]
    recs.append(simulate_recording(params, wp, SUBJECT, 10, overrides=TrialOverrides(kind="sts")))
    recs.append(simulate_recording(params, wp, SUBJECT, 9, overrides=TrialOverrides(kind="walk")))
    recs.append(simulate_recording(params, wp, SUBJECT, 0, overrides=TrialOverrides(with_imu=True)))
    rate = float(recs[0].sensors["thigh"]["rate_hz"])
    n_rec = [min(len(r.sensors[p]["time_us"]) for p in ("thigh", "shank")) for r in recs]
    # each segment turned about the vertical so that it starts at the heading the previous
    # one ended at (the two sensors share the Earth frame: one turn for both)
    yaw = [0.0]
    for prev, r, n_prev in zip(recs[:-1], recs[1:], n_rec[:-1], strict=True):
        end = Rotation.from_quat(prev.sensors["thigh"]["quat_wxyz"][n_prev - 1], scalar_first=True)
        start = Rotation.from_quat(r.sensors["thigh"]["quat_wxyz"][0], scalar_first=True)
        turn = (Rotation.from_euler("z", yaw[-1]) * end * start.inv()).as_euler("ZYX")[0]
        yaw.append(float(turn))
    out: dict = {}
    for plc in ("thigh", "shank"):
        parts = {k: [] for _, k in SIGNALS}
        parts["quat_wxyz"] = []
        prev = None
        for r, n, y in zip(recs, n_rec, yaw, strict=True):
            s = r.sensors[plc]
            q = Rotation.from_euler("z", y) * Rotation.from_quat(
                s["quat_wxyz"][:n], scalar_first=True
            )
            if prev is not None:
                for k, v in _transition(prev, q[0], s["mag_ut"][0], rate).items():
                    parts[k].append(v)
            for _, k in SIGNALS:
                parts[k].append(np.asarray(s[k][:n], np.float32))
            parts["quat_wxyz"].append(q.as_quat(scalar_first=True).astype(np.float32))
            prev = q[n - 1]
        # the long sit: the first TUG's first (seated) second of raw signals repeated, the
        # orientation held where that second starts
        sit = int(rate)
        q_sit = Rotation.from_quat(parts["quat_wxyz"][0][0].astype(float), scalar_first=True)
        for k, v in _transition(prev, q_sit, parts["mag_ut"][0][0], rate).items():
            parts[k].append(v)
        reps = int(round(SIT_S * rate / sit))
        for k in parts:
            seated = parts[k][0][:sit] if k != "quat_wxyz" else parts[k][0][:1]
            parts[k].append(np.tile(seated, (reps if k != "quat_wxyz" else reps * sit, 1)))
        out[plc] = {k: np.concatenate(v) for k, v in parts.items()}
        out[plc]["rate_hz"] = rate
        out[plc]["sensor_id"] = str(recs[0].sensors[plc]["sensor_id"])
    return out


def write_long_opal(path: str | Path, hours: float, chunk_s: float = 600.0) -> Path:
    """Write ``hours`` of the periodic day (:func:`cycle`) to ``path`` in ``chunk_s`` pieces;
    returns the path. Deterministic (the cohort's seeds)."""
    import h5py

    from analysis.io.opal import ANNOTATION_DTYPE, LIBVER

    cyc = cycle()
    rate = cyc["thigh"]["rate_hz"]
    n = int(round(hours * 3600.0 * rate))
    m = cyc["thigh"]["quat_wxyz"].shape[0]
    step = int(chunk_s * rate)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    ids = sorted(cyc[p]["sensor_id"] for p in cyc)
    with h5py.File(tmp, "w", libver=LIBVER) as f:
        f.attrs.create("FileFormatVersion", np.int32(5))
        f.attrs.create("CaseIdList", np.array([s.encode() for s in ids]))
        f.create_group("Sensors")
        f.create_group("Processed")
        for plc, c in cyc.items():
            g = f["Sensors"].create_group(c["sensor_id"])
            ds = {
                k: g.create_dataset(name, (n, 3), dtype="<f4", chunks=(min(step, n), 3))
                for name, k in SIGNALS
            }
            ds["quat_wxyz"] = (
                f["Processed"]
                .create_group(c["sensor_id"])
                .create_dataset("Orientation", (n, 4), dtype="<f4", chunks=(min(step, n), 4))
            )
            t_ds = g.create_dataset("Time", (n,), dtype="<u8", chunks=(min(step, n),))
            cfg = g.create_group("Configuration")
            cfg.attrs.create("Label 0", np.bytes_(LABELS[plc].encode()))
            cfg.attrs.create("Sample Rate", np.uint16(rate))
            for a in range(0, n, step):
                b = min(a + step, n)
                idx = np.arange(a, b) % m
                for k, d in ds.items():
                    d[a:b] = c[k][idx]
                t_ds[a:b] = (1_000_000_000 + np.arange(a, b) * (1e6 / rate)).astype(np.uint64)
        f.create_dataset("Annotations", data=np.zeros(0, ANNOTATION_DTYPE))
    tmp.replace(path)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    p = write_long_opal(args.out, args.hours)
    print(f"{p}: {args.hours:g} h, {p.stat().st_size / 1e6:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
