"""OpenSim scaling of the project's generic model to a subject's static trial (section 3.3).

The paper's model is "scaled for each subject ... according to anthropometric measurements
derived from the subjects' marker data while static". :func:`scale_subject`: static trial
(C3D/TRC, lab frame, mm) -> mean static pose (gaps ignored; a required marker missing in more
than ``max_static_missing_fraction`` of the frames is an error) -> TRC in OpenSim's frame ->
ScaleTool setup XML (ModelScaler with measurement-based factors from the marker pairs of
``params/opensim.yaml`` ``scale.measurements``; MarkerPlacer moves the markers onto the static
pose) -> ``<out>/<S>_scaled.osim``.

=============  ==============================  ==========================
measurement    marker pairs                    scales
=============  ==============================  ==========================
pelvis_width   RASI-LASI                       pelvis Z (medio-lateral)
pelvis_depth   RASI-RPSI, LASI-LPSI            pelvis X, Y
thigh_r / _l   RASI-RKNE / LASI-LKNE           femur_r / femur_l X Y Z
shank_r / _l   RKNE-RANK, RKNM-RANM (L alike)  tibia_r / tibia_l X Y Z
foot_r / _l    RHEE-RTOE / LHEE-LTOE           calcn_r / calcn_l X Y Z
=============  ==============================  ==========================
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from analysis.errors import InputError
from analysis.files import atomic_path, atomic_write_text
from analysis.io.markers import read_markers
from analysis.io.trc import write_trc
from analysis.opensim.model import build_generic_model, lab_to_osim, model_marker_names
from analysis.opensim.runtime import DEFAULT_LOG, import_opensim, load_params, opensim_log

__all__ = ["scale_subject"]


def _scale_setup_xml(subject, generic, static_trc, t_range, mass_kg, prm, tasks, out) -> str:
    """The ScaleTool setup; ``tasks = (marker weights, coordinate tasks)`` of MarkerPlacer."""
    weights, coord_tasks = tasks
    meas = []
    for name, m in prm["scale"]["measurements"].items():
        pairs = "".join(
            f"<MarkerPair><markers> {escape(a)} {escape(b)}</markers></MarkerPair>"
            for a, b in m["pairs"]
        )
        bodies = "".join(
            f'<BodyScale name="{escape(b)}"><axes> {escape(ax)}</axes></BodyScale>'
            for b, ax in m["bodies"].items()
        )
        meas.append(
            f'<Measurement name="{escape(name)}"><apply>true</apply>'
            f"<MarkerPairSet><objects>{pairs}</objects></MarkerPairSet>"
            f"<BodyScaleSet><objects>{bodies}</objects></BodyScaleSet></Measurement>"
        )
    tasks = [
        f'<IKMarkerTask name="{escape(k)}"><apply>true</apply><weight>{w:g}</weight></IKMarkerTask>'
        for k, w in weights.items()
    ]
    for k, (v, w) in coord_tasks.items():
        tasks.append(
            f'<IKCoordinateTask name="{escape(k)}"><apply>true</apply><weight>{w:g}</weight>'
            f"<value_type>manual_value</value_type><value>{math.radians(v):.10g}</value></IKCoordinateTask>"
        )
    tr = f"{t_range[0]:.6f} {t_range[1]:.6f}"
    pmd = "true" if prm["scale"].get("preserve_mass_distribution", True) else "false"
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
<ScaleTool name="{escape(subject)}">
<mass>{mass_kg:g}</mass>
<height>-1</height>
<age>-1</age>
<GenericModelMaker><model_file>{escape(str(generic))}</model_file><marker_set_file>Unassigned</marker_set_file></GenericModelMaker>
<ModelScaler>
<apply>true</apply>
<scaling_order> measurements</scaling_order>
<MeasurementSet><objects>{"".join(meas)}</objects></MeasurementSet>
<ScaleSet><objects /></ScaleSet>
<marker_file>{escape(str(static_trc))}</marker_file>
<time_range> {tr}</time_range>
<preserve_mass_distribution>{pmd}</preserve_mass_distribution>
<output_scale_file>{escape(str(out["factors"]))}</output_scale_file>
</ModelScaler>
<MarkerPlacer>
<apply>true</apply>
<IKTaskSet><objects>{"".join(tasks)}</objects></IKTaskSet>
<marker_file>{escape(str(static_trc))}</marker_file>
<coordinate_file>Unassigned</coordinate_file>
<time_range> {tr}</time_range>
<output_motion_file>{escape(str(out["pose"]))}</output_motion_file>
<output_model_file>{escape(str(out["model"]))}</output_model_file>
<max_marker_movement>-1</max_marker_movement>
</MarkerPlacer>
</ScaleTool>
</OpenSimDocument>
"""


def scale_subject(
    static_path: str | Path,
    subject: str,
    out_dir: str | Path,
    *,
    generic_model: str | Path | None = None,
    mass_kg: float | None = None,
    params: dict | None = None,
    log_path: str | Path | None = None,
) -> dict:
    """Scale the generic model to one subject's static trial (paper section 3.3).

    ``static_path`` C3D/TRC, lab frame, mm. The mean static pose (per marker, over its
    finite frames; filtered like a trial) is written to ``<out>/<S>_static.trc`` in
    OpenSim's frame; the ScaleTool (ModelScaler with ``scale.measurements`` from
    ``params/opensim.yaml``, then MarkerPlacer with the IK weights) writes
    ``<out>/<S>_scaled.osim``. ``generic_model`` defaults to ``<out>/generic.osim`` built
    by :func:`analysis.opensim.model.build_generic_model`. Returns a dict with the paths
    (``model``, ``setup``, ``factors``, ``static_trc``, ``pose``) and ``scale_factors``
    {body: (sx, sy, sz)}. InputError when a required marker is missing in the static
    trial (absent, or NaN in more than ``max_static_missing_fraction`` of its frames).
    """
    osim = import_opensim()

    prm = params or load_params()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    static_path = Path(static_path)
    weights = {k: float(v) for k, v in prm["ik"]["marker_weights"].items() if float(v) > 0}
    needed = set(weights)
    for m in prm["scale"]["measurements"].values():
        needed.update(x for pair in m["pairs"] for x in pair)
    needed = sorted(needed)
    md = read_markers(static_path)
    static = _static_pose(md, needed, prm, static_path)
    t = np.array([0.0, 1.0 / md.rate_hz])
    names = {
        "model": out / f"{subject}_scaled.osim",
        "setup": out / f"{subject}_scale_setup.xml",
        "factors": out / f"{subject}_scale_factors.xml",
        "static_trc": out / f"{subject}_static.trc",
        "pose": out / f"{subject}_static_pose.mot",
    }
    write_trc(names["static_trc"], needed, static, md.rate_hz)
    generic = Path(generic_model) if generic_model else build_generic_model(out / "generic.osim")
    if not generic.is_file():
        raise InputError(generic, "generic model not found")
    lacking = [m for m in needed if m not in set(model_marker_names(generic))]
    if lacking:
        raise InputError(generic, f"model lacks required markers: {' '.join(lacking)}")
    ct = {
        k: (float(v["value_deg"]), float(v.get("weight", 1.0)))
        for k, v in (prm["scale"].get("marker_placer_coordinate_tasks") or {}).items()
    }
    mass = float(mass_kg if mass_kg is not None else prm["scale"].get("default_mass_kg", 75.0))
    # OpenSim 4.6's ScaleTool prefixes the setup file's folder even to absolute marker and
    # output paths, so everything but the generic model is named relative to ``out``.
    rel = {k: v.name for k, v in names.items()}
    setup = functools.partial(
        _scale_setup_xml, subject, generic.resolve(), rel["static_trc"], t, mass, prm, (weights, ct)
    )
    atomic_write_text(names["setup"], setup(rel))  # the record: what reproduces the model
    with atomic_path(names["model"], ".osim") as tmp_model:  # the model appears on success
        run_setup = names["setup"].with_name(f".{tmp_model.name}.setup.xml")
        try:
            atomic_write_text(run_setup, setup({**rel, "model": tmp_model.name}))
            with opensim_log(log_path, "Info"):
                ok = osim.ScaleTool(str(run_setup)).run()
        finally:
            run_setup.unlink(missing_ok=True)
        if not ok or not tmp_model.is_file():
            raise InputError(
                static_path,
                f"OpenSim scaling failed for subject {subject} (see {log_path or DEFAULT_LOG})",
            )
    return {**names, "scale_factors": _read_scale_factors(names["factors"])}


def _static_pose(md, needed: list[str], prm: dict, where: Path) -> np.ndarray:
    """Mean static pose of the markers ``needed`` in OpenSim's frame, (2, M, 3) mm (the same
    pose twice: a two-frame TRC). InputError when a marker is absent, or missing in more than
    ``scale.max_static_missing_fraction`` of the frames."""
    labels = md.require_labels(needed, "static trial is missing markers")
    pts = md.markers(labels)
    frac = np.isnan(pts).any(axis=2).mean(axis=0)
    limit = float(prm["scale"].get("max_static_missing_fraction", 0.5))
    bad = [f"{m} ({100 * f:.0f}%)" for m, f in zip(needed, frac, strict=True) if f > limit]
    if bad:
        raise InputError(
            where,
            f"static trial has markers missing in more than {100 * limit:g}% of frames: {' '.join(bad)}",
        )
    mean = np.nanmean(pts, axis=0)  # (M, 3) mm, lab
    return np.repeat(lab_to_osim(mean)[None], 2, axis=0)


def _read_scale_factors(path: Path) -> dict[str, tuple[float, float, float]]:
    import xml.etree.ElementTree as ET

    out = {}
    for sc in ET.parse(path).getroot().iter("Scale"):
        body = (sc.findtext("segment") or "").strip()
        f = [float(v) for v in (sc.findtext("scales") or "").split()]
        if body and len(f) == 3:
            out[body] = (f[0], f[1], f[2])
    return out
