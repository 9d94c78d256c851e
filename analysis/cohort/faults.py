"""Injected IMU faults, as the paper reports them (section 3.2).

Of the 150 analysed TUG trials (trials 6–15), four were excluded for missing or incomplete
IMU data and three for poor/diverging onboard orientation estimates. The generator draws
which trials from the seed (independently of which subset is generated) and injects:

* ``missing`` faults, one of each kind: ``sensor_missing`` (one sensor absent from the
  file), ``stops_mid_trial`` (the recording ends inside the Vicon trial), ``dropout`` (a
  multi-second wireless dropout: samples missing, Time jumps), ``file_absent`` (no Opal file
  on disk and no manifest row);
* ``diverge`` faults, caused physically so that the onboard filter's own output goes wrong:
  ``knock_bias_step`` (a knock on the housing: a high-g shock that saturates the
  accelerometer and gyroscope, after which the gyroscope bias has shifted by 15–30 °/s, well
  beyond VQF's bias clip of 2 °/s, so the estimate drifts) and ``magnetised_object`` (a
  magnetised object carried next to the sensor, a hard-iron offset of 50–90 µT in the
  sensor frame, so the filter's heading reference turns with the segment).

The list goes only into the generator log (generator truth); the pipeline must detect the
faults from the files. Units: s (lab clock), rad/s, m/s², µT.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "MISSING_KINDS",
    "DIVERGE_KINDS",
    "draw_faults",
    "describe",
    "apply_physical_fault",
    "apply_file_fault",
]

MISSING_KINDS = ("sensor_missing", "stops_mid_trial", "dropout", "file_absent")
DIVERGE_KINDS = ("knock_bias_step", "magnetised_object")


def draw_faults(
    seed_seq: np.random.SeedSequence, subjects: list[str], analysed: list[int], cfg: dict
) -> dict[tuple[str, int], dict]:
    """Choose the faulted trials and their details from ``seed_seq`` (section 3.2).

    ``cfg`` (params ``faults``): ``n_missing`` (4), ``n_diverge`` (3) and the detail ranges.
    Returns {(subject, trial): {"category", "kind", "sensor", ...detail}} over the full cohort
    (``subjects`` × ``analysed``), so a subset run sees the same faults.
    """
    rng = np.random.default_rng(seed_seq)
    pool = [(s, t) for s in subjects for t in analysed]
    n_m, n_d = int(cfg["n_missing"]), int(cfg["n_diverge"])
    pick = rng.choice(len(pool), size=n_m + n_d, replace=False)
    kinds_m = [MISSING_KINDS[i % len(MISSING_KINDS)] for i in rng.permutation(n_m)]
    kinds_d = [DIVERGE_KINDS[i % len(DIVERGE_KINDS)] for i in rng.permutation(n_d)]
    out: dict[tuple[str, int], dict] = {}
    for i, k in enumerate(pick):
        cat, kind = ("missing", kinds_m[i]) if i < n_m else ("diverge", kinds_d[i - n_m])
        d = {
            "category": cat,
            "kind": kind,
            "sensor": str(rng.choice(["thigh", "shank"])),
            "frac": float(rng.uniform(*cfg["event_frac"])),
            "dropout_s": float(rng.uniform(*cfg["dropout_s"])),
            "bias_step_deg_s": float(rng.uniform(*cfg["bias_step_deg_s"])),
            "hard_iron_ut": float(rng.uniform(*cfg["hard_iron_ut"])),
            "direction": rng.normal(size=3) / 1.0,
        }
        d["direction"] = d["direction"] / np.linalg.norm(d["direction"])
        out[pool[int(k)]] = d
    return out


def describe(fault: dict | None) -> str:
    """One-line description of a fault for the generator log ('' for none)."""
    if not fault:
        return ""
    k = fault["kind"]
    if k == "sensor_missing":
        return f"{fault['sensor']} sensor absent from the file"
    if k == "stops_mid_trial":
        return f"recording stops at {fault['frac']:.2f} of the Vicon trial"
    if k == "dropout":
        return f"{fault['dropout_s']:.2f} s dropout from {fault['frac']:.2f} of the Vicon trial"
    if k == "file_absent":
        return "Opal file not written, not in the manifest"
    if k == "knock_bias_step":
        return (
            f"{fault['sensor']} knocked at {fault['frac']:.2f} of the trial; gyro bias "
            f"step {fault['bias_step_deg_s']:.1f} deg/s"
        )
    if k == "magnetised_object":
        return f"{fault['sensor']}: magnetised object, hard-iron {fault['hard_iron_ut']:.0f} uT"
    return k


def apply_physical_fault(
    fault: dict | None,
    sensor: str,
    t_imu_s: np.ndarray,
    raw: dict,
    t_event_s: float,
    rate_hz: float,
) -> dict:
    """Apply a ``diverge`` fault to one sensor's raw signals before saturation (section 3.2).

    ``knock_bias_step``: from ``t_event_s`` a 40 ms damped shock (≈30 g, ≈2500 °/s peak,
    zero-mean so the housing does not really turn) and a persistent gyroscope bias step of
    ``bias_step_deg_s`` along ``direction``. ``magnetised_object``: constant sensor-frame
    hard-iron offset ``hard_iron_ut`` along ``direction`` for the whole recording.
    Other faults and other sensors: returned unchanged.
    """
    if not fault or fault["category"] != "diverge" or fault["sensor"] != sensor:
        return raw
    out = {k: v.copy() for k, v in raw.items()}
    u = np.asarray(fault["direction"], dtype=float)
    if fault["kind"] == "knock_bias_step":
        after = t_imu_s >= t_event_s
        out["gyro_rad_s"][after] += np.deg2rad(fault["bias_step_deg_s"]) * u
        tau = t_imu_s[after] - t_event_s
        env = np.exp(-tau / 0.01) * np.sin(2 * np.pi * 60.0 * tau)
        env[tau > 0.04] = 0.0
        perp = np.cross(u, [0.0, 0.0, 1.0])
        perp = perp / max(np.linalg.norm(perp), 1e-9)
        out["gyro_rad_s"][after] += np.deg2rad(2500.0) * env[:, None] * perp
        out["acc_m_s2"][after] += 30 * 9.81 * env[:, None] * u
    elif fault["kind"] == "magnetised_object":
        out["mag_ut"] = out["mag_ut"] + fault["hard_iron_ut"] * u
    return out


def apply_file_fault(
    fault: dict | None, sensors: dict, t_phys_s: np.ndarray, vicon_end_s: float
) -> dict | None:
    """Apply a ``missing`` fault to the per-sensor file content (section 3.2).

    ``sensors``: {placement -> dict of per-sample arrays (N, ...) and scalars};
    ``t_phys_s`` (N,) lab-clock instants of the samples. Returns the modified dict, or None
    for ``file_absent``. Samples are removed (not NaN-filled), as a lost wireless packet is.
    """
    if not fault or fault["category"] != "missing":
        return sensors
    kind = fault["kind"]
    if kind == "file_absent":
        return None
    if kind == "sensor_missing":
        return {k: v for k, v in sensors.items() if k != fault["sensor"]}
    if kind == "stops_mid_trial":
        keep = t_phys_s < fault["frac"] * vicon_end_s
    else:  # dropout
        t0 = fault["frac"] * vicon_end_s
        keep = (t_phys_s < t0) | (t_phys_s >= t0 + fault["dropout_s"])
    out = {}
    for name, d in sensors.items():
        out[name] = {
            k: (v[keep] if isinstance(v, np.ndarray) and v.shape[:1] == keep.shape else v)
            for k, v in d.items()
        }
    return out
