"""A case: its parameters validated, with units and the nondimensional scales.

A case file (YAML) names a `case` type and a `preset` and overrides any value.
Every value is checked against its declaration (`sections`); a bad one raises
`ParameterError` naming the field and what is allowed, before any compilation
starts.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from lce_core.cases import CASE_TYPES, case_type
from lce_core.params.presets import PRESETS, base_values
from lce_core.params.sections import SECTIONS, Branch, declaration
from lce_core.params.validate import ParameterError, check_section

EPS0 = 8.85e-12  # F/m, as used in the paper (Appendix B)


@dataclass(frozen=True)
class Scales:
    """Reference values that make the discrete problem O(1) (Newton, conditioning).

    length = Ly, stress = μ0, time = 1 s, potential = Ly sqrt(μ0/ε_a), i.e. one
    unit of the paper's normalized potential φ̃.
    """

    length: float
    stress: float
    potential: float
    time: float = 1.0

    @property
    def permittivity(self):  # ε scale such that ε φ²/L² = stress
        return self.stress * self.length**2 / self.potential**2


@dataclass
class Case:
    """A validated simulation case (SI units throughout)."""

    case: str
    preset: str
    title: str
    material: dict
    geometry: dict
    loading: dict
    numerics: dict
    output: dict
    source: str = ""

    @property
    def Ly(self) -> float:
        return self.geometry["Lx"] / self.geometry["aspect_ratio"]

    @property
    def scales(self) -> Scales:
        mu0 = self.material["mu0"]
        eps_a = self.material["eps_perp"] * EPS0
        return Scales(length=self.Ly, stress=mu0, potential=self.Ly * math.sqrt(mu0 / eps_a))

    @property
    def type(self):
        """The case type (a `lce_core.cases` Setup class)."""
        return case_type(self.case)

    @property
    def duration(self) -> float:
        """Total time T [s] of the load ramp."""
        return self.type.duration(self)

    def digest(self) -> str:
        """Content hash of every parameter but the checkpoint cadence: two runs with the
        same digest compute the same history."""
        flat = {k: v for k, v in self.flat().items() if not k.startswith("output.checkpoint")}
        return hashlib.sha256(json.dumps(flat, sort_keys=True, default=str).encode()).hexdigest()[:16]

    def flat(self) -> dict:
        """Every parameter as `section.name` -> value, for provenance attributes."""
        out = {"case": self.case, "preset": self.preset}
        for sec in SECTIONS:
            for k, v in getattr(self, sec).items():
                if k == "branches":
                    out["material.branch_mu"] = [b["mu"] for b in v]
                    out["material.branch_tau"] = [b["tau"] for b in v]
                else:
                    out[f"{sec}.{k}"] = v
        return out


def units_of(key: str) -> str:
    """Unit of a key of `Case.flat()` ("" where none is declared)."""
    sec, _, name = key.partition(".")
    if sec == "material" and name in ("branch_mu", "branch_tau"):
        return Branch.spec(name.removeprefix("branch_")).unit
    spec = declaration(key)
    return spec.unit if spec else ""


def build_case(data: dict, source: str = "") -> Case:
    """Validate a case mapping (as read from YAML) into a `Case`."""
    if not isinstance(data, dict):
        raise ParameterError("a case file must be a mapping with keys case, preset, material, ...")
    allowed = {"case", "preset", "title", *SECTIONS}
    for key in data:
        if key not in allowed:
            raise ParameterError(f"unknown top-level key {key!r}; allowed: {', '.join(sorted(allowed))}")
    case = data.get("case")
    if case not in CASE_TYPES:
        raise ParameterError(f"case must be one of {', '.join(CASE_TYPES)}, got {case!r}")
    preset = data.get("preset", "published")
    if preset not in PRESETS:
        raise ParameterError(f"preset must be one of {', '.join(PRESETS)}, got {preset!r}")
    base = base_values(preset, case)
    merged = {}
    for name, section in SECTIONS.items():
        override = {} if data.get(name) is None else data[name]
        if not isinstance(override, dict):
            raise ParameterError(f"{name} must be a mapping of {', '.join(section.model_fields)}")
        merged[name] = check_section(name, section, {**base[name], **override})
    return Case(case=case, preset=preset, title=str(data.get("title", case)), source=source, **merged)


def load_case(path: str | Path, overrides: dict | None = None) -> Case:
    """Read and validate a YAML case file; `overrides` maps `section.key` to values."""
    path = Path(path)
    if not path.exists():
        raise ParameterError(f"case file {path} does not exist")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ParameterError(f"case file {path} is not valid YAML: {exc}") from None
    for dotted, value in (overrides or {}).items():
        sec, _, key = dotted.partition(".")
        if not key:
            data[sec] = value
        else:
            if sec not in SECTIONS:
                raise ParameterError(f"override {dotted!r}: section must be one of {', '.join(SECTIONS)}")
            data.setdefault(sec, {})
            data[sec] = dict(data[sec] or {}, **{key: value})
    return build_case(data, source=str(path))
