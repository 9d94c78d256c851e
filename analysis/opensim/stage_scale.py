"""Make rule: scale the generic model to a subject's static trial (paper section 3.3).

``python -m analysis.opensim.stage_scale --manifest M --subject S --build-dir BUILD``

The static trial is the subject's ``static_c3d`` row of the manifest; the body mass comes
from the ``subjects`` table when it has ``mass_kg``. Writes the scaled model at
:func:`analysis.layout.scaled_model_path` (and the ScaleTool's working files beside it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from analysis.errors import InputError
from analysis.io.manifest import read_manifest, require_file
from analysis.layout import opensim_dir, scaled_model_path
from analysis.opensim.runtime import load_params
from analysis.opensim.scale import scale_subject
from analysis.opensim.stage import run_rule, subject_mass_kg

__all__ = ["scale", "main"]


def scale(manifest: str | Path, subject: str, build_dir: str | Path) -> Path:
    """Scale the generic model for ``subject``; returns the scaled model's path."""
    man = read_manifest(manifest)
    static = require_file(man, "static_c3d", subject, None)
    # absolute paths: OpenSim's ScaleTool resolves output names against its setup folder
    out = opensim_dir(build_dir, subject).resolve()
    r = scale_subject(
        static, subject, out, mass_kg=subject_mass_kg(man, subject), params=load_params()
    )
    expected = scaled_model_path(build_dir, subject).resolve()
    if Path(r["model"]).resolve() != expected:  # the make target is the layout's name
        raise InputError(str(r["model"]), f"scaled model is not at {expected}")
    return expected


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m analysis.opensim.stage_scale", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--manifest", required=True)
    ap.add_argument("--subject", required=True)
    ap.add_argument(
        "--build-dir", required=True, help="the build folder (layout of analysis.layout)"
    )
    args = ap.parse_args(argv)
    return run_rule(
        "scale", args.subject, lambda: scale(args.manifest, args.subject, args.build_dir)
    )


if __name__ == "__main__":
    sys.exit(main())
