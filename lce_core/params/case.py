"""A case: its parameters validated, with units and the nondimensional scales.

A case file (YAML) names a `case` type and a `preset` and overrides any value.
Every value is checked against its declaration (`sections`); a bad one raises
`ParameterError` naming the field and what is allowed, before any compilation
starts.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from lce_core.cases import CASE_TYPES, case_type, setup_for
from lce_core.cases.base import Setup
from lce_core.params.presets import PRESETS, base_values
from lce_core.params.sections import LISTS, SECTIONS, Branch, declaration
from lce_core.params.validate import ParameterError, check_list, check_section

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
    # the imperfections of the reference state: {kind, shape, k, amplitude} each (`sections.Imperfection`)
    imperfection: list = field(default_factory=list)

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
        same digest compute the same history. Imperfections of amplitude 0 are none (they
        change nothing), and a case without any hashes as it did before the section existed."""
        flat = {k: v for k, v in self.flat().items() if not k.startswith("output.checkpoint")}
        active = [e for e in flat.pop("imperfection") if e["amplitude"] > 0.0]
        if active:
            flat["imperfection"] = active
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
        # a list of {kind, shape, k, amplitude} (JSON in the history's attributes), [] for none
        out["imperfection"] = copy.deepcopy(self.imperfection)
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
    allowed = {"case", "preset", "title", *SECTIONS, *LISTS}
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
    for name, item in LISTS.items():
        merged[name] = check_list(name, item, data.get(name))
    out = Case(case=case, preset=preset, title=str(data.get("title", case)), source=source, **merged)
    _check_imperfections(out)
    _check_stop_at(out)
    return out


def _check_stop_at(case: Case):
    """stop_at = visible reads the mid-line deflection, which only some case types record."""
    with_midline = [n for n in CASE_TYPES if hasattr(case_type(n), "midline_x")]
    if case.numerics["stop_at"] == "visible" and case.case not in with_midline:
        raise ParameterError(
            f"numerics.stop_at = visible needs a mid-line deflection, which case type {case.case} does not record "
            f"(it has: {', '.join(with_midline)}); stop_at must be never, critical or pullin here"
        )


def _check_imperfections(case: Case):
    """What an imperfection needs of the rest of the case; refusals name the entry's field."""
    setup_type = case.type
    has_profile = setup_type.mode_profile is not Setup.mode_profile
    with_profile = ", ".join(n for n in CASE_TYPES if case_type(n).mode_profile is not Setup.mode_profile)
    for i, e in enumerate(case.imperfection):
        where = f"imperfection[{i}]"
        if e["shape"] == "eigenvector":
            if e["kind"] != "geometric":
                raise ParameterError(
                    f"{where}.kind must be geometric with shape eigenvector (the eigenvector perturbs the node "
                    f"heights, max |u_y| = ε Ly), got {e['kind']!r}"
                )
            if case.numerics["stability"] == "off":
                raise ParameterError(
                    f"{where}.shape = eigenvector needs the spectrum of the reference state: set "
                    "numerics.stability to inertia or eigen, or shape to mode1, mode2 or mode3"
                )
            if not has_profile:
                raise ParameterError(
                    f"{where}.shape = eigenvector needs a buckling mode profile, which case type {case.case} has "
                    f"not (it has: {with_profile}); shape must be mode1, mode2 or mode3 here"
                )
        if e["kind"] == "director" and any(f.field == "theta" for f in setup_for(case).fixes()):
            # a held director would not follow θ0(x): the reference state would be stressed
            raise ParameterError(
                f"{where}.kind = director needs a free director, and case type {case.case} holds θ = θ0; "
                "kind must be geometric here"
            )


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
        elif sec in LISTS:
            data[sec] = _override_entry(dotted, data.get(sec), value)
        else:
            if sec not in SECTIONS:
                raise ParameterError(f"override {dotted!r}: section must be one of {', '.join([*SECTIONS, *LISTS])}")
            data.setdefault(sec, {})
            data[sec] = dict(data[sec] or {}, **{key: value})
    return build_case(data, source=str(path))


def _override_entry(dotted: str, entries, value) -> list:
    """The list `entries` with `list.i.name: value` set (`imperfection.0.amplitude`, a sweep axis);
    i may be the next index, which appends an entry of the declared defaults and that value."""
    sec, index, name = (dotted.split(".", 2) + ["", ""])[:3]
    entries = copy.deepcopy(entries) if isinstance(entries, list) else []
    if not index.isdigit() or not name:
        raise ParameterError(f"override {dotted!r}: name an entry's field, {sec}.<i>.<name> (e.g. {sec}.0.amplitude)")
    i = int(index)
    if i > len(entries):
        raise ParameterError(
            f"override {dotted!r}: {sec} has {len(entries)} entries; set {sec}.{len(entries)}.<name> to add one"
        )
    if i == len(entries):
        entries.append({})
    if not isinstance(entries[i], dict):
        raise ParameterError(f"override {dotted!r}: {sec}[{i}] is not a mapping")
    entries[i] = dict(entries[i], **{name: value})
    return entries
