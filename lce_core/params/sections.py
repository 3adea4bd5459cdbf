"""Every case parameter, declared once: value before any preset, unit, bounds, meaning.

A field's default is its value when neither the preset (`presets.PRESETS`) nor
the case type (`Setup.preset`) sets it: the published scripts' values,
Table 1's from `lce_core.cases.tables`. A default of None means that no value
is shared: only the case types that use the field set it (the mechanical
loads, `geometry.hold_midspan`). The bounds are generous: they refuse absurd
values (a slip of units or digits), not bold studies; `why` says where the
upper one comes from.
"""

from pydantic import ValidationInfo, model_validator
from pydantic_core import PydanticCustomError

from lce_core.cases import tables
from lce_core.params.declare import Choice, Flag, Options, Real, Section, Spec, Whole, param

T1, GEOMETRY, LOADING = tables.TABLE1, tables.ELECTRIC_GEOMETRY, tables.ELECTRIC_LOADING

MODULUS = "elastomers are kPa to MPa, 10 GPa is a glass"
PERMITTIVITY = "relative permittivities of elastomers and liquid crystals are 2-100"
RESIDUAL = "residuals are O(1) in the scaled units: above 0.1 an unconverged step would pass"
STEPS = "no run has more steps (loading.steps <= 100000)"
CELLS = "1000 cells a side is about 1e7 unknowns, hours a step with the direct solver"
GROWING = "a residual that grows is not converging"


class Branch(Section):
    """One Maxwell branch (eqs 59, 75)."""

    # fmt: off
    mu: Real = param(..., "Pa", "branch shear modulus μ_(i)^NEQ", ge=0, le=1e10, why=MODULUS)
    tau: Real = param(
        ..., "s", "relaxation time τ_(i) = η_(i)/μ_(i)", gt=0, le=1e12,
        why="1e12 s is 30 000 years: such a branch is elastic",
    )
    # fmt: on


class Material(Section):
    """The constitutive model (Section 5, Appendix B), Table 1's quantities first."""

    # fmt: off
    mu0: Real = param(T1["mu0"], "Pa", "equilibrium shear modulus μ0^EQ (eq 57)", gt=0, le=1e10, why=MODULUS)
    bulk_ratio: Real = param(
        T1["bulk_ratio"], "1", "K / μ0 for the penalty constraint (E.4)", ge=1, le=1e8,
        why="K = 1000 μ0 is already nearly incompressible; a larger penalty only worsens the conditioning of the "
        "tangent",
    )
    k1: Real = param(T1["k1"], "Pa", "anisotropic stiffness k1 (eq 60)", ge=0, le=1e10, why=MODULUS)
    k2: Real = param(
        T1["k2"], "1", "anisotropic exponent k2 (eq 60)", ge=0, le=10,
        why="ψ_anis grows as exp(k2 (I4 - 1)²): at k2 = 10 it overflows once I4 > 9; the paper uses 0.1",
    )
    r: Real = param(
        T1["r"], "1", "nematic step-length anisotropy r (eq 62)", ge=1e-6, le=100,
        why="step-length anisotropies of nematic elastomers are O(1-10)",
    )
    theta0: Real = param(
        T1["theta0"], "deg", "initial director angle from the x axis", ge=-180, le=180,
        why="n and -n are the same director",
    )
    frank: Real = param(
        T1["frank"], "N", "Frank constant K_F (eq 67)", ge=0, le=1e-4,
        why="Frank constants of nematics are about 1e-11 N",
    )
    a0: Real = param(
        T1["a0"], "1", "semi-soft amplitude a0 (eq 64)", ge=0, le=1,
        why="a fraction (0.075-0.08 in the paper)",
    )
    ap: Real = param(T1["ap"], "1", "permanent semi-soft part a_p (eq 64)", ge=0, le=1, why="a fraction, like a0")
    m: Real = param(
        T1["m"], "1", "semi-soft decay m (eq 64)", ge=0, le=100,
        why="ā decays once tr C̄ - 3 reaches about 1/m; the paper uses 0.3",
    )
    eps_perp: Real = param(
        T1["eps_perp"], "1", "relative permittivity across n, ε_a/ε0 (B.3)", ge=1e-12, le=1e4, why=PERMITTIVITY
    )
    eps_par: Real = param(
        T1["eps_par"], "1", "relative permittivity along n, ε_c/ε0 (B.3)", ge=1e-12, le=1e4, why=PERMITTIVITY
    )
    eta0: Real = param(
        T1["eta0"], "Pa s", "Kelvin-Voigt viscosity η0 (eq 53)", ge=0, le=1e12,
        why="η0/μ0 is a damping time; 1e12 Pa s makes it weeks",
    )
    density: Real = param(
        T1["density"], "kg/m^3", "mass density ρ_R (E.1); its inertia ρ·a enters with numerics.inertia", ge=0, le=1e5,
        why="denser than any solid (osmium: 22 600 kg/m^3)",
    )
    rotational_viscosity: Real = param(
        T1["rotational_viscosity"], "Pa s", "director rotational viscosity γ1 (not in the paper; 0 = none)", ge=0,
        le=1e9, why="nematics have γ1 of about 0.1 Pa s; the buckling cases use 1000",
    )
    mu_a: Real = param(
        tables.MU0 / 7.0, "Pa", "semi-soft coefficient μ_a^EQ (eq 57; not in Table 1: μ0/7, the published scripts')",
        ge=0, le=1e10, why=MODULUS,
    )
    gent_Jm: Real = param(
        0.0, "1", "Gent strain stiffening of the equilibrium branch: locking limit Jm of Ī1 - 3 "
        "(not in the paper; 0 = off, the paper's model)", ge=0, le=1e6,
        why="Jm of elastomers is 10-100 (chains lock at Ī1 - 3 = Jm); beyond 1e6 the stiffening never shows "
        "before the material fails",
    )
    branches: list[Branch] = param(
        tables.PUBLISHED_BRANCHES, "", "Maxwell branches: list of {mu [Pa], tau [s]} (eqs 59, 75); "
        "default: the published scripts' five, preset paper: Table 2's six",
    )
    # fmt: on


class Geometry(Section):
    """The rectangle Lx × Ly and its mesh (Section 7)."""

    # fmt: off
    Lx: Real = param(GEOMETRY["Lx"], "m", "sample length", gt=0, le=10, why="laboratory samples are mm to cm")
    aspect_ratio: Real = param(
        GEOMETRY["aspect_ratio"], "1", "Lx / Ly", ge=1e-6, le=1000,
        why="nx <= 1000 cells could not resolve a thinner layer",
    )
    nx: Whole = param(GEOMETRY["nx"], "1", "cells along x", ge=1, le=1000, why=CELLS)
    ny: Whole = param(GEOMETRY["ny"], "1", "cells along y", ge=1, le=1000, why=CELLS)
    cell: Choice("quadrilateral", "triangle") = param(GEOMETRY["cell"], "", "cell shape of the mesh")
    electrode_height: Real = param(
        GEOMETRY["electrode_height"], "1", "embedded electrode height y_e / Ly (bending, buckling)", gt=0, lt=1,
        why="a fraction of Ly inside the sample",
    )
    grading: Real = param(
        GEOMETRY["grading"], "1", "mesh grading g: cells g times smaller at the electrodes (top, bottom, y_e) and "
        "clamped ends than the uniform ones (lce_core/fem/grading.py); 1 = uniform", ge=1, le=100,
        why="at g = 100 a cell at a clamp is 150 times smaller than mid-segment ones; finer clustering only spoils "
        "the conditioning",
    )
    hold_midspan: Flag = param(None, "", "hold u_y = 0 across x = Lx/2 (compression: selects the antisymmetric mode)")
    # fmt: on


class Loading(Section):
    """The load ramp: an electrode potential (electric cases) or a stretch (mechanical ones)."""

    # fmt: off
    rate: Real = param(
        LOADING["rate"], "1/s", "normalized potential ramp rate dφ̃/dt (electric cases)", gt=0, le=1e6,
        why="faster ramps last microseconds, far below every relaxation time",
    )
    phi_max: Real = param(
        LOADING["phi_max"], "V", "final potential of the top electrode (electric cases)", ge=0, le=1e6,
        why="a megavolt is beyond laboratory supplies",
    )
    strain_rate: Real = param(
        None, "1/s", "engineering strain rate of the imposed stretch (uniaxial, compression)", gt=0, le=1e3,
        why="faster is impact loading, outside the quasi-static plane-stress model",
    )
    stretch_max: Real = param(
        None, "1", "final stretch (uniaxial)", ge=1, le=20,
        why="elastomers break well below λ = 20",
    )
    shortening: Real = param(
        None, "1", "final end shortening ΔL/L (compression)", ge=0, le=0.5,
        why="past half its length a clamped strip has long folded onto itself",
    )
    steps: Whole = param(
        LOADING["steps"], "1", "number of nominal load steps (equal ones unless numerics.step_tolerance > 0)", ge=1,
        le=100_000, why="at about a second a step, 1e5 steps is a day of wall time",
    )
    # fmt: on


class Numerics(Section):
    """Discretisation, Newton, step control, stability analysis."""

    # fmt: off
    formulation: Choice("two-field", "three-field") = param(
        "two-field", "", "mixed formulation of the near incompressibility. two-field: u and a continuous degree-1 "
        "pressure p (Taylor-Hood); p constrains only the projection of J = det F on the continuous degree-1 space, "
        "and the electric enthalpy -(J/2) e·D e rewards J -> 0 pointwise. three-field: Hu-Washizu (u, p, J̃) with p "
        "and J̃ discontinuous (P1-disc on both cell types), J̃ the cell-wise projection of J, and F̃ with det F̃ = J̃ "
        "in every energy, the Maxwell branches' included (plane strain: (J̃/J)^(1/2) on the in-plane block, "
        "F̃33 = 1; plane stress: (J̃/J)^(1/3) F); the Kelvin-Voigt damping and the inertia stay on F. Published "
        "bilayers: bending collapses at 5.87 kV at the clamp above the electrode (with the unstable plain "
        "P2/P1-disc pair it reached 6 kV), buckling localises at its top surface from about 4.55 kV "
        "(docs/numerics.md); 1.4x (buckling, quadrilaterals) to 2.2x (bending, triangles with the bubble) the dofs",
    )
    u_degree: Whole = param(
        2, "1", "displacement degree (p, θ, φ and J̃: degree 1)", ge=2, le=4,
        why="with p, θ, φ of degree 1, higher degrees buy little accuracy and cost compile time",
    )
    quadrature_degree: Whole = param(
        4, "1", "quadrature degree of all integrals", ge=1, le=12,
        why="degree 4 suits degree-2 displacements; 12 has 49 points a quadrilateral (4: 9), each holding the "
        "Maxwell branch state",
    )
    inertia: Flag = param(True, "", "carry ρ·a (Newmark; with material.density > 0) through instabilities")
    newmark_gamma: Real = param(
        0.5, "1", "Newmark γ", ge=0, le=1,
        why="γ = 1/2 is second order, larger adds numerical damping",
    )
    newmark_beta: Real = param(
        0.25, "1", "Newmark β", ge=1e-12, le=0.5, why="unconditionally stable for γ/2 <= β <= 1/2 with γ >= 1/2"
    )
    newton_rtol: Real = param(
        1e-9, "1", "Newton residual tolerance relative to its first value", ge=0, le=0.1,
        why=RESIDUAL,
    )
    newton_atol: Real = param(1e-11, "1", "Newton residual tolerance, nondimensional", ge=0, le=0.1, why=RESIDUAL)
    newton_stall_tol: Real = param(
        1e-5, "1", "a stalled Newton solve below this residual is accepted (recorded)", ge=0, le=0.1, why=RESIDUAL
    )
    newton_max_it: Whole = param(
        12, "1", "Newton iterations before a step is cut", ge=1, le=100,
        why="Newton converges in a few iterations here; more only delays the step cut",
    )
    newton_stall_ratio: Real = param(
        0.1, "1", "from the third residual on, a fall by less than this factor per iteration is a stall: quadratic "
        "convergence lost to round-off or a near-singular tangent", gt=0, le=1, why=GROWING,
    )
    newton_roundoff_factor: Real = param(
        1e3, "1", "a stall below this multiple of newton_atol is round-off: the step is accepted (its residual is "
        "recorded)", ge=1, le=1e6, why="far above newton_atol a stall is not round-off",
    )
    newton_stagnation_ratio: Real = param(
        0.5, "1", "a residual that has not fallen by this factor over the last newton_stagnation_window iterations "
        "will not converge: the step is cut, cheaper than the remaining iterations", gt=0, le=1, why=GROWING,
    )
    newton_stagnation_window: Whole = param(
        3, "1", "iterations over which stagnation is judged", ge=1, le=100, why="no more than newton_max_it can matter"
    )
    newton_chord_ratio: Real = param(
        0.1, "1", "keep the factorised Jacobian for the next iteration (a chord step) after one that cut the residual "
        "by at least this factor, when at that rate 3 more reach the tolerance; 0: a new Jacobian at every "
        "iteration", ge=0, le=0.5, why="a chord step that contracts by less than 1/2 costs more than a Jacobian",
    )
    petsc_options: Options = param(
        {}, "", "PETSc options of the nonlinear solve, without the prefix lce_ "
        "(e.g. {snes_linesearch_type: bt, snes_monitor: ''})",
    )
    max_cuts: Whole = param(
        8, "1", "smallest step = nominal step / 2^max_cuts; failing there ends the run", ge=0, le=50,
        why="double precision has 52 bits: a step of nominal/2^50 barely moves the time",
    )
    grow_after: Whole = param(
        3, "1", "easy steps (≤ 5 iterations) before the step doubles back", ge=1, le=100_000,
        why=STEPS,
    )
    step_tolerance: Real = param(
        0.0, "1", "local error tolerance of the step controller, max |w - w_predicted| over u [Ly] and θ [rad]; "
        "0: the nominal steps loading.steps (as the published scripts)", ge=0, le=1,
        why="u is in units of Ly and θ in radians: an error of order 1 is no control",
    )
    step_growth_limit: Real = param(
        1.0, "1", "with step_tolerance > 0, the longest step as a multiple of the nominal one", ge=1, le=1000,
        why="a step of 1000 nominal steps would skip most of a ramp",
    )
    collapse_jacobian: Real = param(
        0.1, "1", "the run stops (status `collapsed`) once J = det F falls below this at a quadrature point; "
        "0 disables", ge=0, le=2, why="J stays near 1 (nearly incompressible): above 1 a run stops at its first step",
    )
    localisation_ratio: Real = param(
        0.0, "1", "the run stops (status `unstable`, localisation) once det F at a quadrature point falls below "
        "this fraction of its cell's mean det F: the deformation has localised to the mesh scale (a crease, a "
        "pull-in) and the mesh no longer resolves it; 0 disables", ge=0, le=1,
        why="det F equals its cell's mean when it is uniform: at 1 a run stops at once",
    )
    jit_opt: Choice("-O0", "-O1", "-O2", "-O3") = param(
        "-O2", "", "gcc optimisation of the global forms (with -march=native and fast-math reassociation, NaN kept, "
        "unless -O0; the pointwise kernels of every Newton iteration are always -O2)",
    )
    stability: Choice("off", "inertia", "eigen") = param(
        "inertia", "", "stability of every step from the quasi-static tangent: off, inertia (count of unstable "
        "modes), eigen (and the lowest eigenpairs)",
    )
    stability_eigenvalues: Whole = param(
        4, "1", "lowest eigenvalues computed and recorded per step (eigen)", ge=1, le=50,
        why="the lowest few decide stability; each costs solves",
    )
    critical_rtol: Real = param(
        2e-3, "1", "bisection tolerance of the critical load, relative to its change from the reference state "
        "(electric loads: never coarser than 5 V)", ge=1e-8, le=0.1,
        why="a coarser critical load is no better than the load steps",
    )
    branch_switching: Flag = param(
        False, "", "at the critical point, add the critical eigenvector and follow the branch the spectrum selects"
    )
    branch_switch_amplitude: Real = param(
        1e-3, "1", "size of that perturbation, max |u| / Ly", ge=0, le=0.5,
        why="the mode is added as a small perturbation of the state",
    )
    growth_rates: Flag = param(
        False, "", "growth of unstable modes from the rate operator 𝒦(s) at every assessed step: the relaxed and "
        "instantaneous unstable counts, each unstable mode's growth rate, and the onset and instantaneous critical "
        "points (docs/stability.md); needs numerics.stability other than off",
    )
    growth_rate_tolerance: Real = param(
        0.01, "1", "with growth_rates, the relative tolerance of each growth rate (its log-s bisection ends when "
        "the bracket's geometric mean is this close to both ends); each halving costs one factorisation per mode",
        ge=1e-5, le=0.5, why="below 1e-5 the bracket is under the round-off of the counts' load; past 0.5 a rate is a guess",
    )
    growth_step_fraction: Real = param(
        0.2, "1", "with growth_rates, once a mode grows at a finite rate s_max the step is at most this / s_max "
        "(never below the step floor), so the time integration grows the mode instead of stepping past it; "
        "0: no such limit", ge=0, le=1,
        why="in a step of 1/s_max the mode grows e-fold, which an implicit step can miss by staying on the unstable root",
    )
    stop_at: Choice("never", "critical", "pullin", "visible") = param(
        "never", "", "end the run (status `unstable`) at an instability the stability analysis names: never; "
        "critical (its critical point: buckling or pull-in); pullin (the first localised mode, after any "
        "buckling); both need numerics.stability other than off. visible (status `visible`): once a buckling "
        "mode's mid-line amplitude reaches twice output.visibility_amplitude (case types with a mid-line: buckling)",
    )
    # fmt: on

    @model_validator(mode="after")
    def stop_at_needs_the_analysis(self):
        if self.stop_at in ("critical", "pullin") and self.stability == "off":
            raise PydanticCustomError(
                "conflict",
                "numerics.stop_at = {stop_at} needs the stability analysis: set numerics.stability to inertia or "
                "eigen, or stop_at to never",
                {"stop_at": self.stop_at},
            )
        if self.growth_rates and self.stability == "off":
            raise PydanticCustomError(
                "conflict",
                "numerics.growth_rates needs the stability analysis: set numerics.stability to inertia or eigen",
            )
        return self


class Output(Section):
    """What a run writes besides its history."""

    # fmt: off
    fields: Flag = param(True, "", "write fields for ParaView (format: field_format)")
    field_format: Choice("vtk", "vtx", "both") = param(
        "vtk", "", "vtk: fields.pvd, any ParaView; vtx: fields.bp, ParaView with ADIOS2; both: both"
    )
    field_every: Whole = param(10, "1", "write fields every N steps", ge=1, le=100_000, why=STEPS)
    midline_points: Whole = param(
        101, "1", "sample points of the mid-line deflection (bilayers: along y = y_e; compression: y = Ly/2)", ge=2,
        le=10_000, why="more than the nodes along x of the finest mesh (nx <= 1000, degree <= 4)",
    )
    checkpoint_every: Whole = param(
        20, "1", "write a checkpoint (DIR/checkpoint) every N accepted steps; 0: by time only", ge=0, le=100_000,
        why=STEPS,
    )
    checkpoint_seconds: Real = param(
        300.0, "s", "also write one once this much wall time has passed since the last; 0: by steps only", ge=0,
        le=86400, why="a day: a longer interval risks the job's time limit",
    )
    # 0.1, not 0.01: the θ0 = 5° tilt forces a mode-2 deflection of 0.04 Ly before any buckle
    # (buckling-published at 2.5 kV), which a smaller δ would report as the visible mode
    visibility_amplitude: Real = param(
        0.1, "1", "δ: a buckling mode is visible once its mid-line amplitude reaches δ Ly (thresholds "
        "predicted_visible_kV from the growth rates and the seeds, observed_visible_kV from the mid-line)", gt=0,
        le=1, why="a mode as large as the thickness has long been visible",
    )
    # fmt: on


# the largest geometric amplitude ε (y += ε Ly φ): past a tenth of the thickness a seed is a shape, not a flaw
GEOMETRIC_MAX = 0.1


class Imperfection(Section):
    """One imperfection ε φ(x) of the reference state, of the node heights or the cross-linking director; entries add."""

    # fmt: off
    kind: Choice("geometric", "director") = param(
        "geometric", "", "what is perturbed. geometric: the node heights, y += ε Ly φ(x), before the spaces are "
        "built (the boundary conditions are found on the unperturbed rectangle); director: the cross-linking "
        "director n0 = n(θ0(x)) of every energy and the initial director, θ0(x) = θ0 + ε φ(x), a texture that "
        "leaves the network unstressed (its Frank torque, eq 67, remains)",
    )
    shape: Choice("mode1", "mode2", "mode3", "eigenvector") = param(
        "mode1", "", "φ(x). mode1, mode2, mode3: mode n of a clamped-clamped Euler-Bernoulli beam on [0, Lx], "
        "max |φ| = 1 (lce_core/cases/thresholds.py clamped_modes); eigenvector: the k-th eigenvector of the "
        "reference state's stability tangent, scaled to max |u_y| = ε Ly (geometric only; needs "
        "numerics.stability other than off and a case type with a buckling mode profile: buckling, compression)",
    )
    k: Whole = param(
        1, "1", "which eigenvector (shape eigenvector), 1 the lowest eigenvalue; unused by the mode shapes", ge=1,
        le=50, why="as numerics.stability_eigenvalues: the lowest few decide stability; each costs solves",
    )
    amplitude: Real = param(
        0.0, "1 or deg", "amplitude ε; geometric: a fraction of Ly, at most 0.1; director: degrees; 0: off",
        ge=0, le=45, why="a director tilted by 45° or more is a different sample, not an imperfect one",
    )
    # fmt: on

    @model_validator(mode="after")
    def geometric_amplitude_is_a_fraction_of_the_thickness(self, info: ValidationInfo):
        if self.kind == "geometric" and self.amplitude > GEOMETRIC_MAX:
            raise PydanticCustomError(
                "conflict",
                "{where}.amplitude must lie in [0, {most}] for kind geometric (amplitude ε, a fraction of Ly; "
                "past a tenth of the thickness a seed is a shape, not a flaw; director amplitudes are degrees, up "
                "to 45), got {got}",
                {"where": (info.context or {}).get("where", "imperfection"), "most": GEOMETRIC_MAX,
                 "got": self.amplitude},
            )  # fmt: skip
        return self


SECTIONS: dict[str, type[Section]] = {
    "material": Material,
    "geometry": Geometry,
    "loading": Loading,
    "numerics": Numerics,
    "output": Output,
}

# sections that are lists of entries (a case file's `imperfection:`), empty unless a case file fills them
LISTS: dict[str, type[Section]] = {"imperfection": Imperfection}


def declaration(key: str) -> Spec | None:
    """The declaration of `section.name`, or of `list.i.name` for an entry of a list section (None: no such
    parameter)."""
    sec, _, name = key.partition(".")
    if sec in LISTS:
        index, _, name = name.rpartition(".")
        return LISTS[sec].specs().get(name) if index.isdigit() else None
    section = SECTIONS.get(sec)
    return section.specs().get(name) if section else None
