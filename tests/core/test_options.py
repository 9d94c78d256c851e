"""The method's options (analysis.core.options.MethodOptions): one object, checked once."""

from __future__ import annotations

from pathlib import Path

import pytest

from analysis.cli import flag_words
from analysis.core.options import AXES, DATUMS, FRAMES, ORIENTATIONS, MethodOptions, StaticRecording
from analysis.errors import InputError


def test_defaults_are_the_paper_method_with_the_auto_datum():
    o = MethodOptions()
    assert (o.frame, o.axis, o.orientation, o.datum, o.static) == (
        "B",
        "pca",
        "onboard",
        "auto",
        None,
    )
    assert set(AXES) == {"pca", "seel", "olsson"} and FRAMES == ("B", "A")
    assert "vqf-offline" in ORIENTATIONS and set(DATUMS) == {"auto", "static", "paper"}


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [
        ("frame", "C", "unknown PCA reference frame 'C'; expected one of B, A"),
        ("axis", "svd", "unknown axis estimator 'svd'; expected one of pca, seel, olsson"),
        ("orientation", "kalman", "unknown orientation source 'kalman'"),
        ("datum", "zero", "unknown datum 'zero'; expected one of auto, static, paper"),
    ],
)
def test_unknown_values_name_the_option(field, value, needle):
    with pytest.raises(InputError, match=needle) as exc:
        MethodOptions(**{field: value})
    assert exc.value.where == f"MethodOptions.{field}"
    # the command line names its flag instead (analysis/cli.py maps the field names)
    assert flag_words(exc.value.where) == f"--{field}"


def test_static_datum_needs_a_standing_reference():
    with pytest.raises(InputError, match="needs MethodOptions.static .a standing recording") as exc:
        MethodOptions(datum="static")
    assert exc.value.where == "MethodOptions.datum"
    assert "--" not in str(exc.value)  # core names fields, not command-line flags
    rec = StaticRecording(None, None, where="s.trc")
    assert MethodOptions(datum="static", static=rec).static_recording is rec
    # a static reference without the static datum is kept: the stages report it beside auto
    assert MethodOptions(static=rec).static_recording is rec


@pytest.mark.parametrize("bad", [("1", "x"), (2.0, 1.0), (0.0, float("nan")), (1.0,), "abc"])
def test_static_interval_is_checked(bad):
    with pytest.raises(InputError, match="T0 < T1") as exc:
        MethodOptions(datum="static", static=bad if not isinstance(bad, str) else tuple(bad))
    assert exc.value.where == "MethodOptions.static"


def test_static_interval_and_path_forms():
    o = MethodOptions(datum="static", static=("0.5", "2"))
    assert o.static == (0.5, 2.0) and o.static_interval_s == (0.5, 2.0)
    assert o.static_recording is None and o.static_path is None
    p = MethodOptions(datum="static", static="stand.c3d")
    assert p.static_path == Path("stand.c3d") and p.static_interval_s is None
    with pytest.raises(ValueError, match="not read"):
        _ = p.static_recording


def test_triads_take_no_orientation_source():
    MethodOptions().check_triads()
    with pytest.raises(InputError, match="only with measured IMUs") as exc:
        MethodOptions(orientation="vqf-offline").check_triads()
    assert exc.value.where == "MethodOptions.orientation"


def test_options_are_frozen_and_compare_by_value():
    a, b = MethodOptions(axis="seel"), MethodOptions(axis="seel")
    assert a == b and a != MethodOptions()
    with pytest.raises(AttributeError):
        a.axis = "pca"  # type: ignore[misc]
