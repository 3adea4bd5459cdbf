"""How a parameter is declared: the kinds of value and one `param(...)` per field.

A section of a case (`lce_core.params.sections`) is a `Section`, a pydantic
model whose every field reads

    name: Kind = param(default, unit, description, ge=..., le=..., why=reason of the upper bound)

Kinds: `Real` (a finite number, kept as float), `Whole` (an integer; 80.0 is
taken as 80), `Flag` (true or false and nothing else), `Choice(...)` (one of
the named strings), `Options` (a mapping of names to scalars) and `list[S]`
of a smaller `Section` S. `Section.spec(name)` reads a declaration back as a
`Spec`, for the error messages, the reference and the units of the outputs.
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass
from typing import Annotated, Any, Literal, get_args, get_origin

import annotated_types as at
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, StrictBool
from pydantic_core import PydanticCustomError

# The value checks below raise errors of these types; `validate` words them.
NOT_A_NUMBER, NOT_WHOLE, NOT_FINITE, NOT_OPTIONS = "number", "whole", "finite", "options"


def _number(value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PydanticCustomError(NOT_A_NUMBER, "not a number")
    return value


def _real(value) -> float:
    try:
        out = float(_number(value))
    except OverflowError:  # an int beyond any float
        out = math.inf
    if not math.isfinite(out):
        raise PydanticCustomError(NOT_FINITE, "not finite")
    return out


def _whole(value) -> int:
    if isinstance(_number(value), float) and not value.is_integer():
        raise PydanticCustomError(NOT_WHOLE, "not a whole number")
    return int(value)


def _options(value) -> dict:
    scalar = (str, int, float, bool)
    if not isinstance(value, dict) or not all(isinstance(k, str) and isinstance(v, scalar) for k, v in value.items()):
        raise PydanticCustomError(NOT_OPTIONS, "not a mapping of option names to values")
    return dict(value)


Real = Annotated[float, BeforeValidator(_real)]
Whole = Annotated[int, BeforeValidator(_whole)]
Flag = StrictBool
Options = Annotated[dict[str, str | int | float | bool], BeforeValidator(_options)]


def Choice(*names: str):  # noqa: N802 (a type)
    """One of `names`. YAML 1.1 reads a bare off/on as a boolean: where off or on is
    one of the names, false or true means it."""

    def yaml11(value):
        word = "on" if value is True else "off" if value is False else None
        return word if word in names else value

    return Annotated[Literal[names], BeforeValidator(yaml11)]


def param(default, unit: str, description: str, *, why: str = "", **bounds):
    """The declaration of one field: its value before any preset (None: no shared value,
    only the case types that use the field set it), its unit ("1": dimensionless, "":
    not a quantity), what it is, its bounds (ge, gt, le, lt) and why the upper one."""
    extra = {"unit": unit, "why": why} if why else {"unit": unit}
    if isinstance(default, (list, dict)):
        return Field(
            default_factory=lambda: copy.deepcopy(default), description=description, json_schema_extra=extra, **bounds
        )
    return Field(default, description=description, json_schema_extra=extra, **bounds)


_KINDS = {float: "real", int: "whole", bool: "flag", Literal: "choice", dict: "options", list: "list"}


@dataclass(frozen=True)
class Spec:
    """A declaration read back. lower/upper: None where unbounded, *_open: strict."""

    name: str
    kind: str  # real, whole, flag, choice, options, list
    unit: str
    description: str
    why: str
    default: Any = None  # None: required, or set by the case types only
    lower: float | None = None
    lower_open: bool = False
    upper: float | None = None
    upper_open: bool = False
    choices: tuple = ()
    item: type[Section] | None = None  # the items of a list

    @property
    def bounds(self) -> str:
        """The allowed range as text: `(0, 1e+10]`, `>= 1`; "" where unbounded."""
        lo = None if self.lower is None else f"{'(' if self.lower_open else '['}{self.lower:g}"
        hi = None if self.upper is None else f"{self.upper:g}{')' if self.upper_open else ']'}"
        if lo and hi:
            return f"{lo}, {hi}"
        if lo:
            return f"{'>' if self.lower_open else '>='} {self.lower:g}"
        if hi:
            return f"{'<' if self.upper_open else '<='} {self.upper:g}"
        return ""


# annotated_types bound → (Spec side, strict, its attribute)
_BOUNDS = {
    at.Ge: ("lower", False, "ge"),
    at.Gt: ("lower", True, "gt"),
    at.Le: ("upper", False, "le"),
    at.Lt: ("upper", True, "lt"),
}


@functools.cache
def _specs(section: type[Section]) -> dict[str, Spec]:
    out = {}
    for name, info in section.model_fields.items():
        kind = _KINDS[get_origin(info.annotation) or info.annotation]
        extra = info.json_schema_extra or {}
        spec = dict(kind=kind, unit=extra["unit"], why=extra.get("why", ""), description=info.description)
        if not info.is_required():
            spec["default"] = info.default_factory() if info.default_factory else info.default
        for m in info.metadata:
            if type(m) in _BOUNDS:
                side, strict, attr = _BOUNDS[type(m)]
                spec[side], spec[f"{side}_open"] = getattr(m, attr), strict
        if kind == "choice":
            spec["choices"] = get_args(info.annotation)
        if kind == "list":
            spec["item"] = get_args(info.annotation)[0]
        out[name] = Spec(name=name, **spec)
    return out


class Section(BaseModel):
    """One section of a case: unknown keys are refused."""

    model_config = ConfigDict(extra="forbid")

    @classmethod
    def specs(cls) -> dict[str, Spec]:
        """Every declaration of the section, in declaration order."""
        return _specs(cls)

    @classmethod
    def spec(cls, name: str) -> Spec:
        return cls.specs()[name]

    @classmethod
    def defaults(cls) -> dict:
        """name → value before any preset, of the fields that have one."""
        return {name: copy.deepcopy(s.default) for name, s in cls.specs().items() if s.default is not None}
