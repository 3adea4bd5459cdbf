"""Case parameters: presets, validation, units and the nondimensional scales.

A case file (YAML) names a `case` type and a `preset` and overrides any value.
Every value is checked here; a bad one raises `ParameterError` naming the field
and what is allowed, before any compilation starts.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from lce_core.cases import CASE_TYPES, case_type, tables

EPS0 = 8.85e-12  # F/m, as used in the paper (Appendix B)

PRESETS = ("published", "paper")


class ParameterError(ValueError):
    """An input value is missing, unknown or out of range."""


# name: (unit, description, kind, lower bound (inclusive) or None)
MATERIAL_FIELDS = {
    "mu0": ("Pa", "equilibrium shear modulus μ0^EQ (eq 57)", float, 1e-300),
    "mu_a": ("Pa", "semi-soft coefficient μ_a^EQ (eq 57)", float, 0.0),
    "bulk_ratio": ("1", "K / μ0 for the penalty constraint (E.4)", float, 1.0),
    "k1": ("Pa", "anisotropic stiffness k1 (eq 60)", float, 0.0),
    "k2": ("1", "anisotropic exponent k2 (eq 60)", float, 0.0),
    "r": ("1", "nematic step-length anisotropy r (eq 62)", float, 1e-6),
    "theta0": ("deg", "initial director angle from the x axis", float, -180.0),
    "frank": ("N", "Frank constant K_F (eq 67)", float, 0.0),
    "a0": ("1", "semi-soft amplitude a0 (eq 64)", float, 0.0),
    "ap": ("1", "permanent semi-soft part a_p (eq 64)", float, 0.0),
    "m": ("1", "semi-soft decay m (eq 64)", float, 0.0),
    "eps_perp": ("1", "relative permittivity across n, ε_a/ε0 (B.3)", float, 1e-12),
    "eps_par": ("1", "relative permittivity along n, ε_c/ε0 (B.3)", float, 1e-12),
    "eta0": ("Pa s", "Kelvin-Voigt viscosity η0 (eq 53)", float, 0.0),
    "density": ("kg/m^3", "mass density ρ_R (E.1)", float, 0.0),
    "rotational_viscosity": ("Pa s", "director rotational viscosity γ1 (not in the paper; 0 = none)", float, 0.0),
    "gent_Jm": (
        "1",
        "Gent strain stiffening of the equilibrium branch: locking limit Jm of Ī1 - 3 "
        "(not in the paper; 0 = off, the paper's model)",
        float,
        0.0,
    ),
    "branches": ("", "Maxwell branches: list of {mu [Pa], tau [s]} (eqs 59, 75)", list, None),
}
BRANCH_FIELDS = {
    "mu": ("Pa", "branch shear modulus μ_(i)^NEQ", float, 0.0),
    "tau": ("s", "relaxation time τ_(i) = η_(i)/μ_(i)", float, 1e-300),
}
GEOMETRY_FIELDS = {
    "Lx": ("m", "sample length", float, 1e-300),
    "aspect_ratio": ("1", "Lx / Ly", float, 1e-6),
    "nx": ("1", "cells along x", int, 1),
    "ny": ("1", "cells along y", int, 1),
    "cell": ("", "quadrilateral or triangle", str, ("quadrilateral", "triangle")),
    "electrode_height": ("1", "embedded electrode height y_e / Ly", float, 0.0),
    "grading": (
        "1",
        "mesh grading g: cells g times smaller at the electrodes (top, bottom, y_e) and "
        "clamped ends than the uniform ones (lce_core/grading.py); 1 = uniform",
        float,
        1.0,
    ),
    "hold_midspan": ("", "hold u_y = 0 across x = Lx/2 (compression: selects the antisymmetric mode)", bool, None),
}
LOADING_FIELDS = {
    "rate": ("1/s", "normalized potential ramp rate dφ̃/dt", float, 1e-300),
    "phi_max": ("V", "final potential of the top electrode", float, 0.0),
    "strain_rate": ("1/s", "engineering strain rate (uniaxial)", float, 1e-300),
    "stretch_max": ("1", "final stretch (uniaxial)", float, 1.0),
    "shortening": ("1", "final end shortening ΔL/L (compression)", float, 0.0),
    "steps": ("1", "number of equal load steps", int, 1),
}
NUMERICS_FIELDS = {
    "formulation": (
        "",
        "mixed formulation of the near incompressibility. two-field: u and a continuous "
        "degree-1 pressure p (Taylor-Hood); p constrains only the projection of J = det F on the "
        "continuous degree-1 space, and the electric enthalpy -(J/2) e·D e rewards J -> 0 pointwise. "
        "three-field: Hu-Washizu (u, p, J̃) with p and J̃ discontinuous (P1-disc on both cell types), "
        "J̃ the cell-wise projection of J, and F̃ with det F̃ = J̃ in every equilibrium term (plane strain: "
        "(J̃/J)^(1/2) on the in-plane block, F̃33 = 1; plane stress: (J̃/J)^(1/3) F); the Maxwell branches "
        "stay on F. Published bilayers: bending reaches 6 kV, buckling localises at its top surface from "
        "4.65 kV (README, Numerics); 1.4x (buckling) to 1.9x (bending) the dofs",
        str,
        ("two-field", "three-field"),
    ),
    "u_degree": ("1", "displacement degree (two-field pressure, θ, φ: degree 1)", int, 2),
    "quadrature_degree": ("1", "quadrature degree of all integrals", int, 1),
    "inertia": ("", "carry ρ·a (Newmark) through instabilities", bool, None),
    "newmark_gamma": ("1", "Newmark γ", float, 0.0),
    "newmark_beta": ("1", "Newmark β", float, 1e-12),
    "newton_rtol": ("1", "Newton residual tolerance relative to its first value", float, 0.0),
    "newton_atol": ("1", "Newton residual tolerance, nondimensional", float, 0.0),
    "newton_stall_tol": ("1", "a stalled Newton solve below this residual is accepted (recorded)", float, 0.0),
    "newton_max_it": ("1", "Newton iterations before a step is cut", int, 1),
    "newton_stall_ratio": (
        "1",
        "from the third residual on, a fall by less than this factor per iteration "
        "is a stall: quadratic convergence lost to round-off or a near-singular tangent",
        float,
        1e-300,
    ),
    "newton_roundoff_factor": (
        "1",
        "a stall below this multiple of newton_atol is round-off: the step is accepted (its residual is recorded)",
        float,
        1.0,
    ),
    "newton_stagnation_ratio": (
        "1",
        "a residual that has not fallen by this factor over the last "
        "newton_stagnation_window iterations will not converge: the step is cut, "
        "cheaper than the remaining iterations",
        float,
        1e-300,
    ),
    "newton_stagnation_window": ("1", "iterations over which stagnation is judged", int, 1),
    "newton_chord_ratio": (
        "1",
        "keep the factorised Jacobian for the next iteration (a chord step) after one that "
        "cut the residual by at least this factor, when at that rate 3 more reach the "
        "tolerance; 0: a new Jacobian at every iteration",
        float,
        0.0,
    ),
    "petsc_options": (
        "",
        "PETSc options of the nonlinear solve, without the prefix lce_ "
        "(e.g. {snes_linesearch_type: bt, snes_monitor: ''})",
        dict,
        None,
    ),
    "max_cuts": ("1", "smallest step = nominal step / 2^max_cuts; failing there ends the run", int, 0),
    "grow_after": ("1", "easy steps (≤ 5 iterations) before the step doubles back", int, 1),
    "step_tolerance": (
        "1",
        "local error tolerance of the step controller, max |w - w_predicted| over u [Ly] "
        "and θ [rad]; 0: the nominal steps loading.steps (as the published scripts)",
        float,
        0.0,
    ),
    "step_growth_limit": (
        "1",
        "with step_tolerance > 0, the longest step as a multiple of the nominal one",
        float,
        1.0,
    ),
    "collapse_jacobian": (
        "1",
        "the run stops (status `collapsed`) once J = det F falls below this at a quadrature point; 0 disables",
        float,
        0.0,
    ),
    "localisation_ratio": (
        "1",
        "the run stops (status `unstable`, localisation) once det F at a quadrature point falls "
        "below this fraction of its cell's mean det F: the deformation has localised to the mesh "
        "scale (a crease, a pull-in) and the mesh no longer resolves it; 0 disables",
        float,
        0.0,
    ),
    "jit_opt": (
        "",
        "gcc optimisation of the JIT-compiled forms (with -march=native and fast-math reassociation, NaN kept, "
        "unless -O0)",
        str,
        ("-O0", "-O1", "-O2", "-O3"),
    ),
    "stability": (
        "",
        "stability of every step from the quasi-static tangent: off, inertia (count of "
        "unstable modes), eigen (and the lowest eigenpairs)",
        str,
        ("off", "inertia", "eigen"),
    ),
    "stability_eigenvalues": ("1", "lowest eigenvalues computed and recorded per step (eigen)", int, 1),
    "critical_rtol": (
        "1",
        "bisection tolerance of the critical load, relative to its change from the "
        "reference state (electric loads: never coarser than 5 V)",
        float,
        1e-8,
    ),
    "branch_switching": (
        "",
        "at the critical point, add the critical eigenvector and follow the branch the spectrum selects",
        bool,
        None,
    ),
    "branch_switch_amplitude": ("1", "size of that perturbation, max |u| / Ly", float, 0.0),
    "stop_at": (
        "",
        "end the run (status `unstable`) at an instability the stability analysis names: never; "
        "critical (its critical point: buckling or pull-in); pullin (the first localised mode, "
        "after any buckling); needs numerics.stability other than off",
        str,
        ("never", "critical", "pullin"),
    ),
}
OUTPUT_FIELDS = {
    "fields": ("", "write fields for ParaView (format: field_format)", bool, None),
    "field_format": (
        "",
        "vtk: fields.pvd, any ParaView; vtx: fields.bp, ParaView with ADIOS2",
        str,
        ("vtk", "vtx", "both"),
    ),
    "field_every": ("1", "write fields every N steps", int, 1),
    "midline_points": ("1", "sample points of the mid-line deflection", int, 2),
    "checkpoint_every": ("1", "write a checkpoint (DIR/checkpoint) every N accepted steps; 0: by time only", int, 0),
    "checkpoint_seconds": (
        "s",
        "also write one once this much wall time has passed since the last; 0: by steps only",
        float,
        0.0,
    ),
}
SECTIONS = {
    "material": MATERIAL_FIELDS,
    "geometry": GEOMETRY_FIELDS,
    "loading": LOADING_FIELDS,
    "numerics": NUMERICS_FIELDS,
    "output": OUTPUT_FIELDS,
}

_NUMERICS = {
    "formulation": "two-field",
    "u_degree": 2,
    "quadrature_degree": 4,
    "inertia": True,
    "newmark_gamma": 0.5,
    "newmark_beta": 0.25,
    "newton_rtol": 1e-9,
    "newton_atol": 1e-11,
    "newton_stall_tol": 1e-5,
    "newton_max_it": 12,
    "newton_stall_ratio": 0.1,
    "newton_roundoff_factor": 1e3,
    "newton_stagnation_ratio": 0.5,
    "newton_stagnation_window": 3,
    "newton_chord_ratio": 0.1,
    "petsc_options": {},
    "max_cuts": 8,
    "grow_after": 3,
    "step_tolerance": 0.0,
    "step_growth_limit": 1.0,
    "collapse_jacobian": 0.1,
    "localisation_ratio": 0.0,
    "jit_opt": "-O2",
    "stability": "inertia",
    "stability_eigenvalues": 4,
    "critical_rtol": 2e-3,
    "branch_switching": False,
    "branch_switch_amplitude": 1e-3,
    "stop_at": "never",
}
_OUTPUT = {
    "fields": True,
    "field_format": "vtk",
    "field_every": 10,
    "midline_points": 101,
    "checkpoint_every": 20,
    "checkpoint_seconds": 300.0,
}


def _preset(preset: str, case: str) -> dict:
    """Base values of a case type under a preset.

    `paper` is Tables 1-2 (six branches). Quantities the tables do not state
    (μ_a, η0, inertia) take the published scripts' values and are flagged in
    the provenance of every output. `published` is the published scripts.
    Each case type then adjusts these (`Setup.preset` in its own file).
    """
    mat = dict(tables.TABLE1)
    mat["mu_a"] = tables.MU0 / 7.0
    mat["gent_Jm"] = 0.0  # Gent stiffening, beyond the paper: off
    mat["branches"] = copy.deepcopy(tables.PAPER_BRANCHES if preset == "paper" else tables.PUBLISHED_BRANCHES)
    values = {
        "material": mat,
        "geometry": dict(tables.ELECTRIC_GEOMETRY),
        "loading": dict(tables.ELECTRIC_LOADING),
        "numerics": copy.deepcopy(_NUMERICS),
        "output": dict(_OUTPUT),
    }
    return case_type(case).preset(preset, values)


_MODULUS = (1e10, "elastomers are kPa to MPa, 10 GPa is a glass")
_RESIDUAL = (0.1, "residuals are O(1) in the scaled units: above 0.1 an unconverged step would pass")
_STEPS = (100_000, "no run has more steps (loading.steps <= 100000)")
# Upper bound (inclusive) of every numeric field by `section.name`, with the
# reason; the lower bound is the last entry of the tables above. The bounds are
# generous: they refuse absurd values (a slip of units or digits), not bold studies.
UPPER_BOUNDS = {
    "material.mu0": _MODULUS,
    "material.mu_a": _MODULUS,
    "material.bulk_ratio": (
        1e8,
        "K = 1000 μ0 is already nearly incompressible; a larger penalty only worsens the conditioning of the tangent",
    ),
    "material.k1": _MODULUS,
    "material.k2": (10.0, "ψ_anis grows as exp(k2 (I4 - 1)²): at k2 = 10 it overflows once I4 > 9; the paper uses 0.1"),
    "material.r": (100.0, "step-length anisotropies of nematic elastomers are O(1-10)"),
    "material.theta0": (180.0, "n and -n are the same director"),
    "material.frank": (1e-4, "Frank constants of nematics are about 1e-11 N"),
    "material.a0": (1.0, "a fraction (0.075-0.08 in the paper)"),
    "material.ap": (1.0, "a fraction, like a0"),
    "material.m": (100.0, "ā decays once tr C̄ - 3 reaches about 1/m; the paper uses 0.3"),
    "material.eps_perp": (1e4, "relative permittivities of elastomers and liquid crystals are 2-100"),
    "material.eps_par": (1e4, "relative permittivities of elastomers and liquid crystals are 2-100"),
    "material.eta0": (1e12, "η0/μ0 is a damping time; 1e12 Pa s makes it weeks"),
    "material.density": (1e5, "denser than any solid (osmium: 22 600 kg/m^3)"),
    "material.rotational_viscosity": (1e9, "nematics have γ1 of about 0.1 Pa s; the buckling cases use 1000"),
    "material.gent_Jm": (
        1e6,
        "Jm of elastomers is 10-100 (chains lock at Ī1 - 3 = Jm); beyond 1e6 the "
        "stiffening never shows before the material fails",
    ),
    "material.branches.mu": _MODULUS,
    "material.branches.tau": (1e12, "1e12 s is 30 000 years: such a branch is elastic"),
    "geometry.Lx": (10.0, "laboratory samples are mm to cm"),
    "geometry.aspect_ratio": (1000.0, "nx <= 1000 cells could not resolve a thinner layer"),
    "geometry.nx": (1000, "1000 cells a side is about 1e7 unknowns, hours a step with the direct solver"),
    "geometry.ny": (1000, "1000 cells a side is about 1e7 unknowns, hours a step with the direct solver"),
    "geometry.electrode_height": (1.0, "a fraction of Ly inside the sample"),
    "geometry.grading": (
        100.0,
        "at g = 100 a cell at a clamp is 150 times smaller than mid-segment ones; "
        "finer clustering only spoils the conditioning",
    ),
    "loading.rate": (1e6, "faster ramps last microseconds, far below every relaxation time"),
    "loading.phi_max": (1e6, "a megavolt is beyond laboratory supplies"),
    "loading.strain_rate": (1e3, "faster is impact loading, outside the quasi-static plane-stress model"),
    "loading.stretch_max": (20.0, "elastomers break well below λ = 20"),
    "loading.shortening": (0.5, "past half its length a clamped strip has long folded onto itself"),
    "loading.steps": (100_000, "at about a second a step, 1e5 steps is a day of wall time"),
    "numerics.u_degree": (4, "with p, θ, φ of degree 1, higher degrees buy little accuracy and cost compile time"),
    "numerics.quadrature_degree": (
        12,
        "degree 4 suits degree-2 displacements; 12 has 49 points a "
        "quadrilateral (4: 9), each holding the Maxwell branch state",
    ),
    "numerics.newmark_gamma": (1.0, "γ = 1/2 is second order, larger adds numerical damping"),
    "numerics.newmark_beta": (0.5, "unconditionally stable for γ/2 <= β <= 1/2 with γ >= 1/2"),
    "numerics.newton_rtol": _RESIDUAL,
    "numerics.newton_atol": _RESIDUAL,
    "numerics.newton_stall_tol": _RESIDUAL,
    "numerics.newton_stall_ratio": (1.0, "a residual that grows is not converging"),
    "numerics.newton_roundoff_factor": (1e6, "far above newton_atol a stall is not round-off"),
    "numerics.newton_stagnation_ratio": (1.0, "a residual that grows is not converging"),
    "numerics.newton_stagnation_window": (100, "no more than newton_max_it can matter"),
    "numerics.newton_chord_ratio": (0.5, "a chord step that contracts by less than 1/2 costs more than a Jacobian"),
    "numerics.newton_max_it": (100, "Newton converges in a few iterations here; more only delays the step cut"),
    "numerics.max_cuts": (50, "double precision has 52 bits: a step of nominal/2^50 barely moves the time"),
    "numerics.grow_after": _STEPS,
    "numerics.step_tolerance": (1.0, "u is in units of Ly and θ in radians: an error of order 1 is no control"),
    "numerics.step_growth_limit": (1000.0, "a step of 1000 nominal steps would skip most of a ramp"),
    "numerics.collapse_jacobian": (
        2.0,
        "J stays near 1 (nearly incompressible): above 1 a run stops at its first step",
    ),
    "numerics.localisation_ratio": (1.0, "det F equals its cell's mean when it is uniform: at 1 a run stops at once"),
    "numerics.stability_eigenvalues": (50, "the lowest few decide stability; each costs solves"),
    "numerics.critical_rtol": (0.1, "a coarser critical load is no better than the load steps"),
    "numerics.branch_switch_amplitude": (0.5, "the mode is added as a small perturbation of the state"),
    "output.field_every": _STEPS,
    "output.checkpoint_every": _STEPS,
    "output.checkpoint_seconds": (86400.0, "a day: a longer interval risks the job's time limit"),
    "output.midline_points": (10_000, "more than the nodes along x of the finest mesh (nx <= 1000, degree <= 4)"),
}


def _allowed(lower, upper) -> str:
    if upper == math.inf:
        return f"be >= {lower:g}"
    if lower is None:
        return f"be <= {upper:g}"
    # The tables write "positive" as a lower bound of 1e-300.
    return f"lie in {'(0' if 0.0 < lower <= 1e-300 else f'[{lower:g}'}, {upper:g}]"


def _check_value(section: str, name: str, value, spec):
    unit, desc, kind, bound = spec
    where = f"{section}.{name}"
    if kind is bool:
        if not isinstance(value, bool):
            raise ParameterError(f"{where} must be true or false ({desc}), got {value!r}")
        return value
    if kind is str:
        if isinstance(value, bool) and ("off" if not value else "on") in bound:
            value = "off" if not value else "on"  # YAML 1.1 reads a bare off/on as a boolean
        if value not in bound:
            raise ParameterError(f"{where} must be one of {', '.join(bound)} ({desc}), got {value!r}")
        return value
    if kind is list:
        return value
    if kind is dict:
        if not isinstance(value, dict) or not all(
            isinstance(k, str) and isinstance(v, (str, int, float, bool)) for k, v in value.items()
        ):
            raise ParameterError(f"{where} must be a mapping of option names to values ({desc}), got {value!r}")
        return dict(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{where} must be a number [{unit}] ({desc}), got {value!r}")
    if kind is int:
        if int(value) != value:
            raise ParameterError(f"{where} must be a whole number ({desc}), got {value!r}")
        value = int(value)
    else:
        value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f"{where} must be finite, got {value!r}")
    # material.branches[i].mu -> material.branches.mu
    upper, why = UPPER_BOUNDS.get(f"{section.partition('[')[0]}.{name}", (math.inf, ""))
    if (bound is not None and value < bound) or value > upper:
        units = f" {unit}" if unit not in ("", "1") else ""
        reason = f"; {why}" if why else ""
        raise ParameterError(f"{where} must {_allowed(bound, upper)}{units} ({desc}{reason}), got {value!r}")
    return value


def _merge_section(section: str, base: dict, override, fields: dict) -> dict:
    if override is None:
        override = {}
    if not isinstance(override, dict):
        raise ParameterError(f"{section} must be a mapping of {', '.join(fields)}")
    out = dict(base)
    for key, value in override.items():
        if key not in fields:
            raise ParameterError(f"unknown key {section}.{key}; allowed: {', '.join(fields)}")
        out[key] = value
    for key in list(out):
        out[key] = _check_value(section, key, out[key], fields[key])
    return out


def _check_branches(branches) -> list[dict]:
    if not isinstance(branches, list):
        raise ParameterError("material.branches must be a list of {mu, tau} mappings")
    out = []
    for i, b in enumerate(branches):
        if not isinstance(b, dict) or set(b) != set(BRANCH_FIELDS):
            raise ParameterError(f"material.branches[{i}] must have exactly the keys mu [Pa], tau [s]")
        out.append({k: _check_value(f"material.branches[{i}]", k, b[k], BRANCH_FIELDS[k]) for k in b})
    return out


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
        import hashlib
        import json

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
    sec, _, name = key.partition(".")
    if name in ("branch_mu", "branch_tau"):
        return BRANCH_FIELDS[name.split("_")[1]][0]
    spec = SECTIONS.get(sec, {}).get(name)
    return spec[0] if spec else ""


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
    base = _preset(preset, case)
    merged = {sec: _merge_section(sec, base[sec], data.get(sec), fields) for sec, fields in SECTIONS.items()}
    merged["material"]["branches"] = _check_branches(merged["material"]["branches"])
    g = merged["geometry"]
    if not 0.0 < g["electrode_height"] < 1.0:
        raise ParameterError(
            f"geometry.electrode_height must lie in (0, 1) (fraction of Ly), got {g['electrode_height']}"
        )
    n = merged["numerics"]
    if n["stop_at"] != "never" and n["stability"] == "off":
        raise ParameterError(
            f"numerics.stop_at = {n['stop_at']} needs the stability analysis: set numerics.stability "
            "to inertia or eigen, or stop_at to never"
        )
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
