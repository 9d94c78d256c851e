"""What a new user meets first: make help (every variable with its default) and a wrong Python."""

from __future__ import annotations

import os
import re
import subprocess

from analysis.layout import ROOT

ENV = {**os.environ, "MAKEFLAGS": ""}


def test_help_lists_every_user_variable_with_its_default():
    r = subprocess.run(
        ["make", "--no-print-directory", "help"],
        cwd=ROOT,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    documented = re.findall(r"^#: (\w+) ", (ROOT / "Makefile").read_text(), flags=re.M)
    for var in ("STUDY", "MANIFEST", "PARAMS", "SUBJECT", "TRIALS", "TRUTH", "JOBS", "V"):
        assert var in documented, var
    lines = {line.split()[0]: line for line in r.stdout.splitlines()[1:] if line.startswith("  ")}
    for var in documented:
        assert var in lines, f"make help does not list {var}"
        assert re.search(r"\[.*\]$", lines[var]), lines[var]  # the default, in brackets
    assert lines["MANIFEST"].endswith("[data-manifest.csv]")
    assert lines["TRUTH"].endswith("[opensim]") and lines["JOBS"].endswith("[2]")


def test_a_wrong_python_is_one_sentence_before_any_venv(tmp_path):
    fake = tmp_path / "python3.12"
    fake.write_text("#!/bin/sh\necho 3.12\n")
    fake.chmod(0o755)
    venv = tmp_path / "venv"
    r = subprocess.run(
        ["make", "--no-print-directory", "venv", f"VENV={venv}", f"PYTHON={fake}"],
        cwd=ROOT,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode != 0 and not venv.exists()
    errors = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, r.stderr
    assert "Python 3.12" in errors[0] and "needs CPython 3.11" in errors[0]
    assert "PYTHON=python3.11" in errors[0]


def _exported_coretype(*args: str, env: dict[str, str] = ENV) -> str | None:
    """``OPENBLAS_CORETYPE`` in make's database (``make -p -q help``: nothing is built), or None."""
    r = subprocess.run(
        ["make", "-p", "-q", "--no-print-directory", "help", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode in (0, 1), r.stderr
    found = re.findall(r"^OPENBLAS_CORETYPE :?= ?(.*)$", r.stdout, flags=re.M)
    return found[-1] if found else None


def test_every_job_gets_the_kernel_opensim_is_pinned_to_whatever_the_caller_set():
    """NumPy's OpenBLAS in the stages runs the kernel OpenSim's runs (README, Checking the
    published outputs): the CPU's own FMA kernel moved an edge of figures/methods.png."""
    import platform

    from analysis.opensim.runtime import BLAS_PINNED_MACHINES, OPENSIM_BLAS_CORETYPE

    if platform.machine().lower() not in BLAS_PINNED_MACHINES:
        assert (
            _exported_coretype(env={k: v for k, v in ENV.items() if k != "OPENBLAS_CORETYPE"})
            is None
        )
        return
    assert _exported_coretype() == OPENSIM_BLAS_CORETYPE
    assert _exported_coretype(env={**ENV, "OPENBLAS_CORETYPE": "Haswell"}) == OPENSIM_BLAS_CORETYPE
    assert _exported_coretype("BLAS_CORETYPE=Sandybridge") == "Sandybridge"
    # empty: the caller's own kernel (or the CPU's), as make found it in the environment
    assert (
        _exported_coretype("BLAS_CORETYPE=", env={**ENV, "OPENBLAS_CORETYPE": "Haswell"})
        == "Haswell"
    )
