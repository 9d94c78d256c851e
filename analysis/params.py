"""Parameters files: one JSON-Schema mechanism to validate them all, and their reference page.

Every parameters file of the compendium has a JSON Schema (draft 2020-12) in
``params/schema/<kind>.schema.json`` with a ``description`` for every key:

================  ====================================  =====================================
kind              file(s)                               read by
================  ====================================  =====================================
``subject``       ``params/subjects/<ID>.yaml``         the per-subject notebooks (01-05)
``cohort``        ``params/cohort.yaml``                :mod:`analysis.cohort.generate`
``cohort_world``  ``params/cohort_world.yaml``          :mod:`analysis.cohort.world`
``opensim``       ``params/opensim.yaml``               :mod:`analysis.opensim.runtime`
``factorial``     ``params/factorial.yaml`` (if any)    the factorial stage
``imu_columns``   a plain IMU table's column map        :mod:`analysis.io.imu_table`
================  ====================================  =====================================

The column map's schema lives inside the package (``analysis/io/imu_columns.schema.json``,
:data:`PACKAGE_SCHEMAS`), because the command line reads users' maps outside a clone.

:func:`check` validates a parsed file against its schema and raises the **first** problem in
the file's own key order as a one-line :class:`~analysis.errors.InputError` naming
``file:section.key`` (an unknown key, a missing key, a wrong type, a value out of range);
papermill would otherwise accept any parameter name silently and YAML turns ``001`` into
``1``. :func:`parameters_reference` writes ``docs/parameters.md`` from the same schemas
(``python -m analysis.params docs --out docs/parameters.md``), so the reference and the
validation cannot disagree. Subject files get their defaults from the schema
(:func:`validate_subject_params`); the other files list every key.
"""

from __future__ import annotations

import argparse
import difflib
import functools
import json
import re
import sys
from pathlib import Path
from typing import Any

# jsonschema imports the optional rfc3987_syntax for its "iri" format checks, which builds a Lark
# grammar at import (seconds, in every notebook kernel); no schema here uses a format, so an
# absent module (None in sys.modules: ImportError, which jsonschema handles) keeps it out.
sys.modules.setdefault("rfc3987_syntax", None)  # type: ignore[arg-type]
import jsonschema  # noqa: E402
import yaml  # noqa: E402

from analysis.errors import InputError, exit_status  # noqa: E402
from analysis.layout import PARAMS_DIR  # noqa: E402

__all__ = [
    "SCHEMA_DIR",
    "PACKAGE_SCHEMAS",
    "FILE_KINDS",
    "REFERENCE_PAGE",
    "load_schema",
    "schema_kinds",
    "kind_of",
    "check",
    "read_yaml",
    "load_params_file",
    "subject_schema",
    "validate_subject_params",
    "load_subject_params",
    "natural_key",
    "subject_ids",
    "parameters_reference",
]

#: where the schemas live (``<kind>.schema.json``)
SCHEMA_DIR = PARAMS_DIR / "schema"
#: schemas that ship inside the package (kind -> file), for files users write themselves
PACKAGE_SCHEMAS = {
    "imu_columns": Path(__file__).resolve().parent / "io" / "imu_columns.schema.json"
}
#: read by this module whatever the caller: a dependency of every rule that imports it
#: (:mod:`analysis.deps`)
__data_files__ = ["params/schema/*.schema.json", "analysis/io/imu_columns.schema.json"]
#: file name -> schema kind (any other ``.yaml`` is a subject file)
FILE_KINDS = {
    "cohort.yaml": "cohort",
    "cohort_world.yaml": "cohort_world",
    "opensim.yaml": "opensim",
    "factorial.yaml": "factorial",
}
#: the reference page generated from the schemas
REFERENCE_PAGE = "docs/parameters.md"

_PY_TYPES: dict[str, type | tuple[type, ...]] = {
    "string": str,
    "integer": int,
    "number": (int, float),
    "array": list,
    "object": dict,
    "boolean": bool,
}
_TYPE_WORDS = {
    "string": "a string",
    "integer": "an integer",
    "number": "a number",
    "array": "a list",
    "object": "a mapping",
    "boolean": "true or false",
    "null": "nothing",
}


# ------------------------------------------------------------------------------ schemas
@functools.cache
def load_schema(kind: str) -> dict:
    """The JSON Schema of one kind of parameters file (``params/schema/<kind>.schema.json``,
    or the package's own, :data:`PACKAGE_SCHEMAS`)."""
    path = PACKAGE_SCHEMAS.get(kind, SCHEMA_DIR / f"{kind}.schema.json")
    if not path.is_file():
        raise InputError(path, f"no schema for parameters of kind {kind!r}")
    return json.loads(path.read_text(encoding="utf-8"))


def schema_kinds() -> list[str]:
    """Kinds that have a schema file, in a fixed order (subject first)."""
    have = {p.name.removesuffix(".schema.json") for p in SCHEMA_DIR.glob("*.schema.json")}
    have |= {k for k, p in PACKAGE_SCHEMAS.items() if p.is_file()}
    order = ["subject", *dict.fromkeys(FILE_KINDS.values()), *PACKAGE_SCHEMAS]
    return [k for k in order if k in have] + sorted(have - set(order))


def kind_of(path: str | Path) -> str:
    """Schema kind of a parameters file, from its name: ``cohort.yaml``, ``cohort_world.yaml``,
    ``opensim.yaml``, ``factorial.yaml``; any other file is a subject file (``<ID>.yaml`` in
    ``params/subjects/`` or in a study's own parameters folder)."""
    return FILE_KINDS.get(Path(path).name, "subject")


def _strict_integers(checker, instance) -> bool:
    # JSON Schema counts 6.0 as an integer and Python counts True; a parameters file may not
    return isinstance(instance, int) and not isinstance(instance, bool)


_TYPE_CHECKER = jsonschema.Draft202012Validator.TYPE_CHECKER.redefine("integer", _strict_integers)
_Validator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator, type_checker=_TYPE_CHECKER
)


@functools.cache
def _validator(kind: str):
    schema = load_schema(kind)
    _Validator.check_schema(schema)
    return _Validator(schema)


# ------------------------------------------------------------------------------ errors
def _dotted(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _position(raw: Any, path: list, order: list) -> tuple[int, ...]:
    """Position of ``path`` in the file's own order (for reporting the first problem first).

    A missing key sorts after everything the file has, in the schema's ``order`` of keys.
    """
    pos, node = [], raw
    for p in path:
        if isinstance(node, dict) and p in node:
            pos.append(list(node).index(p))
            node = node[p]
        elif isinstance(node, list) and isinstance(p, int) and p < len(node):
            pos.append(p)
            node = node[p]
        else:
            pos.append(10**6 + (order.index(p) if p in order else len(order)))
            break
    return tuple(pos)


def _describe(err) -> tuple[list, str]:
    """(path of the offending key, one-line message) of one jsonschema error."""
    path, value, schema = list(err.absolute_path), err.instance, err.schema
    v = err.validator
    if v == "additionalProperties":
        known = list(schema.get("properties", {}))
        extra = [k for k in value if k not in known]
        hint = difflib.get_close_matches(str(extra[0]), known, n=1, cutoff=0.75)
        return path + [extra[0]], "unknown key" + (f" (did you mean {hint[0]}?)" if hint else "")
    if v == "required":
        missing = [k for k in err.validator_value if k not in value]
        return path + [missing[0]], "missing key"
    if v == "dependentRequired":
        have = next(
            k for k, need in err.validator_value.items() if k in value and set(need) - set(value)
        )
        missing = [k for k in err.validator_value[have] if k not in value]
        return path + [missing[0]], f"missing key (needed with {have})"
    if v == "type":
        want = err.validator_value
        want = [want] if isinstance(want, str) else list(want)
        words = " or ".join(_TYPE_WORDS.get(w, w) for w in want)
        return path, f"expected {words}, got {type(value).__name__} {value!r}"
    if "x-error" in schema:
        return path, f"{schema['x-error']}, got {value!r}"
    bounds = {"minimum": ">=", "maximum": "<=", "exclusiveMinimum": ">", "exclusiveMaximum": "<"}
    if v in bounds:
        return path, f"must be {bounds[v]} {err.validator_value}, got {value!r}"
    if v == "enum":
        choices = ", ".join(map(str, err.validator_value))
        return path, f"must be one of {choices}, got {value!r}"
    generic = {
        "minItems": f"needs at least {err.validator_value} item(s)",
        "maxItems": f"takes at most {err.validator_value} item(s)",
        "uniqueItems": "has a duplicated item",
        "multipleOf": f"must be a multiple of {err.validator_value}",
        "minLength": "must not be empty",
        "minProperties": "must not be empty",
        "pattern": f"must match {err.validator_value}",
    }
    return path, f"{generic.get(v, err.message)}, got {value!r}"


def check(raw: Any, kind: str, where: str | Path) -> Any:
    """Validate a parsed parameters file against the schema of ``kind``; return it unchanged.

    Raises :class:`InputError` ``("<where>:<section.key>", what)`` for the first problem in
    the file's own key order: unknown key (with a close match suggested), missing key, wrong
    type (booleans are never numbers; ``6.0`` is not an integer), value out of range or not
    one of its choices.
    """
    if not isinstance(raw, dict):
        raise InputError(where, "parameters file must be a mapping of key: value")
    errors = []
    for err in _validator(kind).iter_errors(raw):
        path, what = _describe(err)
        order = list(err.schema.get("properties", {}))
        errors.append((_position(raw, path, order), _dotted(path), what))
    if errors:
        _, key, what = min(errors)
        raise InputError(f"{where}:{key}" if key else str(where), what)
    return raw


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file; one-line :class:`InputError` when it is missing or not valid YAML."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "parameters file not found")
    try:
        # YAML 1.1 reads Y1 as a string but 001 as 1: the schemas check ID types
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        raise InputError(path, f"not valid YAML ({first})") from None


def load_params_file(path: str | Path, kind: str | None = None) -> dict:
    """Read and validate any parameters file (kind from its name unless given)."""
    return check(read_yaml(path), kind or kind_of(path), str(path))


# ------------------------------------------------------------------------------ subjects
@functools.cache
def subject_schema() -> dict[str, tuple[type | tuple[type, ...], Any]]:
    """key -> (Python type(s), default) of a subject file, from ``subject.schema.json``;
    default ``None`` means "required in the file". Read when first asked for (not at import,
    so that a module importing this one, e.g. the IMU column-map reader of an installed
    ``angle`` command, needs no ``params/`` folder)."""
    props = load_schema("subject")["properties"]
    return {k: (_PY_TYPES[p["type"]], p.get("default")) for k, p in props.items()}


def validate_subject_params(raw: Any, where: str) -> dict:
    """Validate one subject's parameters (``subject.schema.json``); return them with defaults.

    Raises :class:`InputError` naming ``where:key`` (see :func:`check`).
    """
    check(raw, "subject", where)
    table = subject_schema()
    out = {k: default for k, (_, default) in table.items()}
    out.update(raw)
    return {k: out[k] for k in table}


def load_subject_params(path: str | Path) -> dict:
    """Read and validate ``params/subjects/<S>.yaml``; the file name must match ``subject``."""
    path = Path(path)
    params = validate_subject_params(read_yaml(path), str(path))
    if params["subject"] != path.stem:
        raise InputError(
            f"{path}:subject", f"is {params['subject']!r} but the file is named {path.stem!r}"
        )
    return params


def natural_key(subject: str) -> tuple:
    """Sort key of subject IDs in natural order (Y2 before Y10, P-3 before P-12)."""
    return tuple(
        (0, int(tok), "") if tok.isdigit() else (1, 0, tok)
        for tok in re.findall(r"\d+|\D+", subject)
    )


def subject_ids(params_dir: str | Path = "params/subjects") -> list[str]:
    """Subject IDs that have a parameters file, in natural order (Y2 before Y10)."""
    return sorted((p.stem for p in Path(params_dir).glob("*.yaml")), key=natural_key)


# ------------------------------------------------------------------------------ reference
def _type_text(p: dict) -> str:
    t = p.get("type", "")
    if t == "array":
        item = p.get("items", {}).get("type", "")
        n = (p.get("minItems"), p.get("maxItems"))
        size = f"{n[0]} " if n[0] is not None and n[0] == n[1] else ""
        return f"list of {size}{item}s" if item else "list"
    if t == "object":
        return "mapping"
    return {"number": "number", "integer": "integer", "string": "string", "boolean": "bool"}.get(
        t, str(t)
    )


def _limits(p: dict) -> str:
    parts = []
    if "enum" in p:
        parts.append(" or ".join(f"`{x}`" for x in p["enum"]))
    for key, sym in (
        ("minimum", ">="),
        ("exclusiveMinimum", ">"),
        ("maximum", "<="),
        ("exclusiveMaximum", "<"),
    ):
        if key in p:
            parts.append(f"{sym} {p[key]}")
    if p.get("multipleOf") == 2:
        parts.append("even")
    items = p.get("items", {})
    if isinstance(items, dict) and "minimum" in items:
        parts.append(f"items {items['minimum']}..{items.get('maximum', '')}".rstrip("."))
    return ", ".join(parts)


def _rows(p: dict, prefix: str = "") -> list[tuple[str, dict]]:
    """(dotted key, schema) for every documented key, depth first in the schema's order."""
    rows = []
    for key, sub in p.get("properties", {}).items():
        name = f"{prefix}{key}"
        rows.append((name, sub))
        if sub.get("type") == "object":
            rows += _rows(sub, name + ".")
            extra = sub.get("additionalProperties")
            if isinstance(extra, dict):
                rows.append((f"{name}.<name>", extra))
                if extra.get("type") == "object":
                    rows += _rows(extra, f"{name}.<name>.")
        if sub.get("type") == "array" and sub.get("items", {}).get("type") == "object":
            rows += _rows(sub["items"], f"{name}[].")
    return rows


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def parameters_reference() -> str:
    """``docs/parameters.md``: every key of every parameters file, from the schemas."""
    out = [
        "# Parameters reference",
        "",
        "Generated from `params/schema/*.schema.json` by `python -m analysis.params docs "
        "--out docs/parameters.md` (`make docs`); do not edit by hand. The same schemas "
        "validate the files: an unknown key, a missing key, a wrong type or a value out of "
        "range stops the run with one line naming the file and the key, e.g. "
        "`error: params/subjects/Y2.yaml:lowpass_hz: expected a number, got str '30'`.",
        "",
        "Swapping a parameter: edit the file and rerun the target that reads it; make "
        "reruns exactly what depends on the file (a subject file: that subject's chain, then "
        "the pooled stages). The make variables (`make help`) choose files and subsets; "
        "they do not change the values documented here.",
        "",
    ]
    files = {
        "subject": "`params/subjects/<ID>.yaml` (one per subject)",
        "cohort": "`params/cohort.yaml`",
        "cohort_world": "`params/cohort_world.yaml`",
        "opensim": "`params/opensim.yaml`",
        "factorial": "`params/factorial.yaml`",
        "imu_columns": "a plain IMU table's column map (`--columns map.yaml`)",
    }
    for kind in schema_kinds():
        s = load_schema(kind)
        out += [f"## {files.get(kind, kind)}", "", s.get("description", ""), ""]
        where = (
            PACKAGE_SCHEMAS[kind].relative_to(Path(__file__).resolve().parent.parent).as_posix()
            if kind in PACKAGE_SCHEMAS
            else f"params/schema/{kind}.schema.json"
        )
        out += [f"Schema: `{where}`.", ""]
        with_default = kind == "subject"
        head = "| key | type | allowed | " + ("default | " if with_default else "") + "meaning |"
        out += [head, "|" + " --- |" * (5 if with_default else 4)]
        for name, p in _rows(s):
            cells = [f"`{name}`", _type_text(p), _limits(p)]
            if with_default:
                d = p.get("default")
                cells.append("required" if d is None else f"`{json.dumps(d)}`")
            cells.append(p.get("description", ""))
            out.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


# ------------------------------------------------------------------------------ command line
def _command(args) -> None:
    """The body of :func:`_main` (``docs``, ``check`` or ``makefile``)."""
    if args.command == "docs":
        text = parameters_reference()
        if args.check:
            have = Path(args.out or REFERENCE_PAGE)
            if not have.is_file() or have.read_text(encoding="utf-8") != text:
                raise InputError(have, "stale: run python -m analysis.params docs --out it")
        elif args.out:
            Path(args.out).write_text(text, encoding="utf-8")
        else:
            sys.stdout.write(text)
        return
    if args.command == "check":
        for f in args.files:
            if kind_of(f) == "subject":
                load_subject_params(f)
            else:
                load_params_file(f)
        return
    lines, ids = [], []
    for f in args.files:
        p = load_subject_params(f)
        ids.append(p["subject"])
        lines.append(f"TRIALS_{p['subject']} := " + " ".join(f"{t:02d}" for t in p["trials"]))
    print("# generated by python -m analysis.params makefile: do not edit")
    print("SUBJECTS_NATURAL := " + " ".join(sorted(ids, key=natural_key)))
    print("\n".join(lines))


def _main(argv: list[str]) -> int:
    """``python -m analysis.params check FILE... | makefile FILE... | docs [--out F] [--check]``.

    ``check`` validates any parameters files (kind from the name); ``makefile`` prints
    ``SUBJECTS_NATURAL`` and ``TRIALS_<S> := 06 07 ...`` for subject files (the per-trial make
    rules); ``docs`` writes the reference page, or with ``--check`` fails when it is stale.
    """
    ap = argparse.ArgumentParser(prog="python -m analysis.params", description=_main.__doc__)
    ap.add_argument("command", choices=["check", "makefile", "docs"])
    ap.add_argument("files", nargs="*")
    ap.add_argument("--out", default=None)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    return exit_status(lambda: _command(args))


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
