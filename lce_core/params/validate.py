"""Checking a section against its declaration; a refusal is one line naming the field.

pydantic finds what is wrong; `explain` words its first finding from the
declaration of the field: its name (`numerics.quadrature_degree`), what is
allowed (range and unit, choices), what it is and why the upper bound.
"""

from __future__ import annotations

from pydantic import ValidationError

from lce_core.params.declare import NOT_A_NUMBER, NOT_FINITE, NOT_OPTIONS, NOT_WHOLE, Section, Spec

_OUT_OF_RANGE = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}
_KEYS = {"missing", "extra_forbidden"}  # errors about a mapping's keys, located at the key


class ParameterError(ValueError):
    """An input value is missing, unknown or out of range."""


def check_section(name: str, section: type[Section], values: dict) -> dict:
    """`values` (name → value) of section `name` validated: numbers of their kind, in
    the order given; `ParameterError` with the first thing wrong."""
    try:
        # `where` lets a check across fields name the field as the messages do (imperfection[0].amplitude)
        out = section.model_validate(values, context={"where": name}).model_dump(include=set(values))
    except ValidationError as exc:
        errors = exc.errors()
        # unknown keys first: a misspelt key explains any other complaint
        first = next((e for e in errors if e["type"] == "extra_forbidden" and len(e["loc"]) == 1), errors[0])
        raise ParameterError(explain(name, section, first)) from None
    return {key: out[key] for key in values}


def check_list(name: str, item: type[Section], values) -> list[dict]:
    """A list section `name` (each entry a mapping of `item`'s fields) validated, every field of every
    entry filled from its default; `ParameterError` naming the entry (`imperfection[1].kind`)."""
    keys = ", ".join(item.model_fields)
    if values is None:
        return []
    if not isinstance(values, list):
        raise ParameterError(f"{name} must be a list of {{{keys}}} mappings, got {values!r}")
    out = []
    for i, entry in enumerate(values):
        if not isinstance(entry, dict):
            raise ParameterError(f"{name}[{i}] must be a mapping of {keys}, got {entry!r}")
        out.append(check_section(f"{name}[{i}]", item, {**item.defaults(), **entry}))
    return out


def explain(name: str, section: type[Section], error: dict) -> str:
    """One pydantic error (`ValidationError.errors()` item) of section `name` in words."""
    kind, loc, got = error["type"], error["loc"], error["input"]
    if kind == "conflict":  # a check across fields words itself
        return error["msg"]
    path, key = (loc[:-1], loc[-1]) if kind in _KEYS else (loc, None)
    where, owner, spec = name, section, None
    for part in path:  # down to the field (or the list item) the error is about
        if isinstance(part, int):
            where, owner, spec = f"{where}[{part}]", spec.item, None
        else:
            where, spec = f"{where}.{part}", owner.spec(part)
    if owner is section and spec is None and kind == "extra_forbidden":
        return f"unknown key {where}.{key}; allowed: {', '.join(section.model_fields)}"
    if spec is None:  # a list item: wrong keys, or not a mapping
        keys = ", ".join(f"{s.name} [{s.unit}]" for s in owner.specs().values())
        return f"{where} must have exactly the keys {keys}"
    return f"{where} must {_requirement(spec, kind)}, got {got!r}"


def _requirement(spec: Spec, kind: str) -> str:
    """What the value of `spec` must be, given the type of the error."""
    what = spec.description
    if kind in _OUT_OF_RANGE:
        unit = f" {spec.unit}" if spec.unit not in ("", "1") else ""
        why = f"; {spec.why}" if spec.why else ""
        verb = "lie in" if spec.lower is not None and spec.upper is not None else "be"
        return f"{verb} {spec.bounds}{unit} ({what}{why})"
    if kind == NOT_WHOLE:
        return f"be a whole number ({what})"
    if kind in (NOT_A_NUMBER, NOT_FINITE):
        return f"be a {'finite ' if kind == NOT_FINITE else ''}number [{spec.unit}] ({what})"
    if kind == "bool_type":
        return f"be true or false ({what})"
    if kind == "literal_error":
        return f"be one of {', '.join(spec.choices)} ({what})"
    if kind == NOT_OPTIONS:
        return f"be a mapping of option names to values ({what})"
    if kind == "list_type":
        return f"be a list of {{{', '.join(spec.item.model_fields)}}} mappings"
    return f"be valid: {kind} ({what})"  # not reached by the kinds of `declare`
