"""Checks of the Snakemake workflow's config and of the environment its jobs run in.

`config_error` validates a config against the JSON schema (draft 2020-12,
workflow/schemas/config.schema.yaml) and describes the first problem in one
line (field, what is allowed, what was given), as case files do;
`mpi_launcher` finds the MPI launcher that belongs to an interpreter.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import jsonschema


def _dotted(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _range(schema: dict) -> str:
    lo, hi = schema.get("minimum"), schema.get("maximum")
    if lo is not None and hi is not None:
        return f"lie in [{lo}, {hi}]"
    return f"be >= {lo}" if lo is not None else f"be <= {hi}"


_TYPES = {
    "integer": "an integer",
    "number": "a number",
    "string": "a string",
    "object": "a mapping",
    "array": "a list",
    "boolean": "true or false",
}


def _describe(err: jsonschema.ValidationError) -> str:
    where = _dotted(err.absolute_path)
    schema = err.schema if isinstance(err.schema, dict) else {}
    desc = f" ({schema['description']})" if "description" in schema else ""
    got = f", got {err.instance!r}"
    kind = err.validator
    if kind == "additionalProperties":
        allowed = list(schema.get("properties", {}))
        unknown = [k for k in err.instance if k not in allowed]
        key = _dotted([*err.absolute_path, unknown[0]])
        return f"unknown key {key}; allowed: {', '.join(allowed)}"
    if kind == "required":
        missing = [k for k in err.validator_value if k not in err.instance]
        return f"{where or 'the top level'} lacks the required key {missing[0]} (required: {', '.join(err.validator_value)})"
    if kind == "type":
        return f"{where} must be {_TYPES.get(err.validator_value, err.validator_value)}{desc}{got}"
    if kind in ("minimum", "maximum"):
        return f"{where} must {_range(schema)}{desc}{got}"
    if kind == "exclusiveMinimum":
        return f"{where} must be > {err.validator_value}{desc}{got}"
    if kind == "enum":
        return f"{where} must be one of {', '.join(map(str, err.validator_value))}{desc}{got}"
    if kind == "pattern":
        return f"{where} must match {err.validator_value}{desc}{got}"
    if kind in ("minItems", "minProperties"):
        what = "item" if kind == "minItems" else "entry"
        return f"{where} must have at least {err.validator_value} {what}(s){desc}"
    if kind == "anyOf" and all(set(option) == {"required"} for option in err.validator_value):
        keys = [k for option in err.validator_value for k in option["required"]]
        return f"{where or 'the top level'} needs at least one of the keys {', '.join(keys)}"
    return f"{where or 'the top level'}: {err.message}"


SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


def config_error(config: dict, schema: dict) -> str | None:
    """One line describing the first way `config` breaks `schema`, or None if it is valid.

    The schema must be a valid draft 2020-12 schema that says so (`$schema`);
    otherwise jsonschema.SchemaError is raised: that is a fault of the
    workflow, not of the config.
    """
    if schema.get("$schema") != SCHEMA_DIALECT:
        raise jsonschema.SchemaError(
            f"the config schema must declare $schema: {SCHEMA_DIALECT}, it has {schema.get('$schema')!r}"
        )
    jsonschema.Draft202012Validator.check_schema(schema)
    errors = list(jsonschema.Draft202012Validator(schema).iter_errors(config))
    if not errors:
        return None
    # A misspelt key also leaves a required key missing: name the misspelling.
    unknown = [e for e in errors if e.validator == "additionalProperties"]
    err = unknown[0] if unknown else jsonschema.exceptions.best_match(errors)
    return f"config: {_describe(err)}"


def mpi_launcher(python: str, path: str | None = None) -> str | None:
    """The MPI launcher installed with `python` (a venv or conda `bin/`), else mpiexec/mpirun on `path`.

    The dolfinx wheels ship MPICH, whose `mpiexec` sits next to the interpreter;
    it is the launcher that matches the mpi4py the jobs import, and it is found
    even when that `bin/` is not on PATH (venv not activated).
    """
    for name in ("mpiexec", "mpirun"):
        exe = Path(python).parent / name
        if exe.is_file() and os.access(exe, os.X_OK):
            return str(exe)
    for name in ("mpiexec", "mpirun"):
        found = shutil.which(name, path=path)
        if found:
            return found
    return None
