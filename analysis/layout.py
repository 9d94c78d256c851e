"""Where generated files live under ``build/``: the one place in ``analysis/`` that spells
their names (the Makefile spells the same names for its targets; ``tests/test_make.py``
checks that the two agree).

::

    build/
      data/synthetic/            the generated cohort (``make data``)
      ingest/<S>/<S>_TUG<tt>.h5  tidy per-trial files of the ingest stage
      opensim/<S>/               <S>_scaled.osim, <S>_TUG<tt>_ik.mot, ik.csv (IK summary)
      results/<stage>/<S>.csv    per-subject stage results (and <S><suffix>.csv companions)
      results/pooled/<name>.csv  pooled-stage companions of the published tables
      nb/<stage>/<S>.ipynb|html  executed per-subject notebooks; nb/<stage>.ipynb|html pooled
      nb/index.html              the front page linking every rendered notebook, table, figure
      factorial/<design>/        the designed factorial study's Parquet dataset (.complete when done)
      check/expected/            make check's unpacked published outputs (the reference)
      make/                      generated make fragments (trial lists, module dependencies)

Every function of a file under ``build/`` takes the build folder first (those of a generated
cohort take the cohort's folder, :func:`cohort_dir` or the generator's ``--out``) and returns a
:class:`pathlib.Path`; none creates anything. The repository's own fixed inputs are here too (:data:`ROOT`,
:data:`PARAMS_DIR`, :data:`PAPER_DIR`, :func:`params_path`, :data:`MANIFEST_PATH`), the
commands' default build folder (:data:`BUILD_DIR`) and the names of the published outputs
(:data:`PUBLISHED`), so no other module computes paths from ``__file__``.

An installed copy of the package (``pip install .``) has no ``params/``, ``data/`` or
``build/`` beside it: :data:`ROOT` is then the folder that holds the installed ``analysis/``,
and only the commands that read nothing of the repository's (``angle``) work there.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "bids_dir",
    "bids_exported_path",
    "ROOT",
    "PACKAGE_DIR",
    "PARAMS_DIR",
    "PAPER_DIR",
    "BUILD_DIR",
    "MANIFEST_NAME",
    "MANIFEST_PATH",
    "TABLES_NAME",
    "FIGURES_NAME",
    "RENDERED_NAME",
    "PUBLISHED",
    "params_path",
    "repository_path",
    "trial_stem",
    "ingest_path",
    "opensim_dir",
    "scaled_model_path",
    "opensim_ik_path",
    "ik_summary_path",
    "result_path",
    "pooled_path",
    "notebook_path",
    "index_path",
    "factorial_dir",
    "factorial_done_path",
    "cohort_dir",
    "recording_stem",
    "cohort_file",
    "subjects_path",
    "generator_log_path",
    "check_dir",
    "make_dir",
]


#: the ``analysis`` package folder
PACKAGE_DIR = Path(__file__).resolve().parent
#: the repository root (the folder holding ``analysis/``)
ROOT = PACKAGE_DIR.parent
#: parameters files: ``subjects/<S>.yaml``, ``cohort.yaml``, ``cohort_world.yaml``, ``opensim.yaml``,
#: ``factorial.yaml``
PARAMS_DIR = ROOT / "params"
#: the paper's published numbers, transcribed (CC BY 4.0, see its README)
PAPER_DIR = ROOT / "data" / "paper"
#: the build folder of the compendium's own run (make's default ``BUILD``)
BUILD_DIR = ROOT / "build"
#: file name of a data manifest (the compendium's, or a study folder's)
MANIFEST_NAME = "data-manifest.csv"
#: the compendium's data manifest, listing the generated cohort
MANIFEST_PATH = ROOT / MANIFEST_NAME
#: the published outputs' folder names, at the repository root (or in a study folder)
TABLES_NAME, FIGURES_NAME, RENDERED_NAME = "tables", "figures", "rendered"
#: what ``make check`` compares with the committed outputs, relative to the repository root
PUBLISHED = (TABLES_NAME, FIGURES_NAME, MANIFEST_NAME, RENDERED_NAME)


def params_path(name: str) -> Path:
    """A parameters file of the repository, ``params/<name>.yaml`` (``cohort``, ``factorial``)."""
    return PARAMS_DIR / f"{name}.yaml"


def repository_path(path: str | Path) -> Path:
    """A path written in a parameters file: absolute as it is, else relative to :data:`ROOT`
    (``world_params: params/cohort_world.yaml`` in ``params/cohort.yaml``)."""
    p = Path(path)
    return p if p.is_absolute() else ROOT / p


def trial_stem(subject: str, trial: int) -> str:
    """File stem of one trial: ``Y2_TUG06`` (subject as given, trial two-digit)."""
    return f"{subject}_TUG{int(trial):02d}"


def ingest_path(build_dir: str | Path, subject: str, trial: int) -> Path:
    """The ingest stage's tidy per-trial HDF5 file (:mod:`analysis.ingest.store`)."""
    return Path(build_dir) / "ingest" / subject / f"{trial_stem(subject, trial)}.h5"


def opensim_dir(build_dir: str | Path, subject: str) -> Path:
    """Folder of one subject's OpenSim files (scaled model, IK motions, IK summary)."""
    return Path(build_dir) / "opensim" / subject


def scaled_model_path(build_dir: str | Path, subject: str) -> Path:
    """The subject's scaled OpenSim model."""
    return opensim_dir(build_dir, subject) / f"{subject}_scaled.osim"


def opensim_ik_path(build_dir: str | Path, subject: str, trial: int) -> Path:
    """The OpenSim IK motion of one trial (the paper's "OpenSim truth")."""
    return opensim_dir(build_dir, subject) / f"{trial_stem(subject, trial)}_ik.mot"


def ik_summary_path(build_dir: str | Path, subject: str) -> Path:
    """One row per IK trial of the subject: marker RMS / maximum error, markers used."""
    return opensim_dir(build_dir, subject) / "ik.csv"


def result_path(build_dir: str | Path, stage: str, subject: str, suffix: str = "") -> Path:
    """A per-subject stage result, ``results/<stage>/<S><suffix>.csv``."""
    return Path(build_dir) / "results" / stage / f"{subject}{suffix}.csv"


def pooled_path(build_dir: str | Path, name: str) -> Path:
    """A pooled-stage companion table, ``results/pooled/<name>.csv``."""
    return Path(build_dir) / "results" / "pooled" / f"{name}.csv"


def notebook_path(build_dir: str | Path, stage: str, subject: str | None = None) -> Path:
    """Executed notebook of a stage (per subject, or pooled when ``subject`` is None)."""
    nb = Path(build_dir) / "nb"
    return nb / stage / f"{subject}.ipynb" if subject else nb / f"{stage}.ipynb"


def index_path(build_dir: str | Path) -> Path:
    """The front page of the executed notebooks (:mod:`analysis.report.index`)."""
    return Path(build_dir) / "nb" / "index.html"


def factorial_dir(build_dir: str | Path, design: str) -> Path:
    """Output folder of one factorial design (its Parquet dataset of cell summaries)."""
    return Path(build_dir) / "factorial" / design


def factorial_done_path(build_dir: str | Path, design: str) -> Path:
    """Stamp written when every cell of the design is in the dataset (the make target)."""
    return factorial_dir(build_dir, design) / ".complete"


def cohort_dir(build_dir: str | Path) -> Path:
    """Where ``make data`` writes the embedded synthetic cohort."""
    return Path(build_dir) / "data" / "synthetic"


def bids_dir(build_dir: str | Path) -> Path:
    """Where ``make data-bids`` writes the cohort as a BIDS-Motion dataset (docs/bids.md)."""
    return Path(build_dir) / "bids" / "cohort"


def bids_exported_path(build_dir: str | Path) -> Path:
    """Stamp written when the BIDS export of the cohort is complete (the make target)."""
    return Path(build_dir) / "bids" / ".cohort-exported"


def recording_stem(subject: str, trial: int) -> str:
    """File stem of one recording of the cohort: ``Y1_static`` for trial 0, else
    :func:`trial_stem` (``Y1_TUG06``)."""
    return f"{subject}_static" if int(trial) == 0 else trial_stem(subject, trial)


def cohort_file(cohort: str | Path, subject: str, trial: int, suffix: str) -> Path:
    """One file of a generated cohort folder (:func:`cohort_dir`, or the generator's ``--out``):
    ``<S>/<stem><suffix>`` with ``suffix`` ``.c3d``, ``_opal.h5`` or ``_truth.mot``
    (docs/architecture.md, "Data layout"); trial 0 is the static trial."""
    return Path(cohort) / subject / f"{recording_stem(subject, trial)}{suffix}"


def subjects_path(cohort: str | Path) -> Path:
    """The cohort's ``subjects.csv`` (one row per subject, in the manifest)."""
    return Path(cohort) / "subjects.csv"


def generator_log_path(cohort: str | Path) -> Path:
    """The generator's truth about the recordings, ``generator_log.csv`` (not in the manifest)."""
    return Path(cohort) / "generator_log.csv"


def check_dir(build_dir: str | Path) -> Path:
    """Work folder of ``make check`` (``expected/`` holds the unpacked published outputs)."""
    return Path(build_dir) / "check"


def make_dir(build_dir: str | Path) -> Path:
    """Generated make fragments (``trials.mk``, ``deps.mk``)."""
    return Path(build_dir) / "make"
