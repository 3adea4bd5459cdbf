"""Stability of the quasi-static incremental problem of a step.

One backward-Euler step with the Maxwell branches condensed at the quadrature
points is a stationary point of an incremental functional Π_Δt(u, p, θ, φ);
the Newton tangent is its Hessian plus terms that always stabilise: the
Newmark mass ρ/(βΔt²), the director viscosity γ1/Δt and the Kelvin-Voigt
term η0/Δt. Those grow without bound as Δt → 0 and come from no energy, so
the state is assessed without them (their Constants are zeroed while the
tangent is assembled); the branches stay in at the step's actual Δt, which is
how the ramp rate enters the spectrum (relaxed branches at slow ramps give a
softer tangent).

The tangent is a saddle-point matrix: the p block is -M_p/K (three-field:
-M_p/K once the cell-local J̃ is eliminated, see `_saddle_negatives`) and the φ block
-∫∇δφ·(J F⁻¹ D_n F⁻ᵀ)∇Δφ, both negative definite, and p and φ do not couple.
By Sylvester's law of inertia on the Schur complement, the full tangent has
n_p + n_φ,free negative eigenvalues plus those of the Hessian reduced on
(u, θ) (p and φ eliminated, i.e. at fixed electrode potentials). So

    unstable count = negatives of LDLᵀ(tangent) - n_p - n_φ,free,

and the reduced Hessian's lowest eigenpairs are those of the pencil
(tangent, B) with B the L² mass on the u and θ dofs and zero on p, φ and
Dirichlet dofs (their eigenvalues are infinite and drop out of a
shift-invert solve).

Symmetry: the equilibrium terms are the Hessian of one functional and are
symmetric, but the condensed branch tangent is not (backward Euler on eq 75
is not an incremental potential), so the assembled tangent is slightly
non-symmetric. Stability in the energy sense asks whether the second
variation δwᵀ A δw can be negative, and that quadratic form sees only the
symmetric part (A + Aᵀ)/2; it is what is factorised and solved here, and the
relative size of the skew part is recorded with every assessment.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI
from petsc4py import PETSc
from slepc4py import SLEPc

from lce_core.cases.thresholds import buckling_mode

MODES = ("off", "inertia", "eigen")
INSTABILITIES = ("none", "buckling", "pullin", "director-fold")

# Classification of an eigenvector (see `classify`).
DIRECTOR_SHARE = 0.5  # θ part of its B-norm above this: a director fold
LOCAL_NODES = 0.02  # "a few cells": the top 2 % of the nodes ...
LOCAL_SHARE = 0.5  # ... carrying more than half of |u|²: localised
MAX_NEGATIVE_PAIRS = 8  # negative eigenpairs sought at most beyond the n_eigs nearest zero (`_eigen`)


def owned_size(solver) -> int:
    """Dofs of the mixed space this rank owns: the PETSc layout of a vector on it."""
    return solver.state.owned_size


def as_function(solver, vec):
    """A PETSc vector on the mixed space as a Function (ghost values filled in)."""
    f = fem.Function(solver.W)
    f.x.array[: owned_size(solver)] = vec.getArray(readonly=True)
    f.x.scatter_forward()
    return f


def max_abs(comm, a) -> float:
    return comm.allreduce(float(np.max(np.abs(a))) if a.size else 0.0, op=MPI.MAX)


@dataclass
class Assessment:
    """Stability of one state: unstable count, lowest eigenvalues, skew part."""

    unstable_count: int
    eigenvalues: np.ndarray  # lowest reduced-Hessian eigenvalues (NaN: not computed)
    asymmetry: float  # ‖A - Aᵀ‖_F / ‖A + Aᵀ‖_F
    vectors: list = field(default_factory=list, repr=False)  # eigenvectors (PETSc Vec in W)
    values: list = field(default_factory=list)  # their eigenvalues (all computed)

    def negative(self):
        """(eigenvalue, eigenvector) of every computed negative eigenvalue."""
        return [(lam, v) for lam, v in zip(self.values, self.vectors) if lam < 0]


@dataclass
class CriticalPoint:
    """The first loss of stability of a run, located by bisection in load."""

    load: float  # load of the first unstable state (nondimensional)
    bracket: tuple  # (stable, unstable) loads
    eigenvalue: float
    instability: str  # one of INSTABILITIES
    mode: int  # clamped-clamped mode number of a global mode, else 0
    parity: float  # +1 symmetric, -1 antisymmetric about mid-span (global modes)
    location: tuple  # (x, y) [nondimensional] of the largest amplitude
    director_share: float
    local_share: float
    mode_coefficients: np.ndarray
    vector: object = field(repr=False, default=None)


class StabilityAnalysis:
    """Inertia count and lowest eigenpairs of the quasi-static tangent of a solver's state."""

    def __init__(self, solver, mode: str, n_eigs: int = 4, dt: float | None = None):
        if mode not in MODES[1:]:
            raise ValueError(f"stability mode must be one of {', '.join(MODES[1:])}, got {mode!r}")
        self.solver = solver
        self.mode = mode
        self.n_eigs = n_eigs
        self.dt = dt  # step over which the branches are condensed (None: the last step's)
        self.comm = solver.comm
        self.A = solver.create_tangent_matrix()
        self.B = self._mass_matrix()
        self.expected_negatives = self._saddle_negatives()
        self._ksp = None
        self._eps = None
        self._S = self._T = None
        self._dof_xy = {}
        # the negative eigenvectors of the last assessment with all_negative, and its count
        self.negative_modes, self.negative_count = None, -1

    # ------------------------------------------------------------ set-up
    def _mass_matrix(self):
        """B = ∫ (δu·Δu + δθ Δθ) dx; zero rows and columns on p, φ and Dirichlet dofs."""
        s = self.solver
        v, dw = ufl.TestFunction(s.W), ufl.TrialFunction(s.W)
        vs, ws = ufl.split(v), ufl.split(dw)
        m = (ufl.inner(ws[0], vs[0]) + ws[2] * vs[2]) * ufl.dx(domain=s.msh)
        full = fem_petsc.assemble_matrix(fem.form(m, jit_options=s.jit), bcs=s.bcs, diag=0.0)
        full.assemble()
        # The mixed cell tensor gives B the whole tangent's pattern, nearly five times its
        # nonzeros (u-p, u-φ, θ-φ and cross-component entries are stored zeros). Every
        # shift-invert application and every B-inner product multiplies by B, so it is
        # rebuilt from its nonzero entries only.
        indptr, cols, vals = full.getValuesCSR()
        keep = vals != 0.0
        kept_before = np.concatenate([[0], np.cumsum(keep)]).astype(indptr.dtype)
        B = PETSc.Mat().createAIJ(full.getSizes(), csr=(kept_before[indptr], cols[keep], vals[keep]), comm=self.comm)
        B.assemble()
        full.destroy()
        return B

    def _saddle_negatives(self):
        """n_p + n_φ,free over all ranks: the negatives a stable state's tangent has.

        Three-field: p and J̃ share one discontinuous space, and their block is
        [[0, M], [M, K M + ...]] (M the mass matrix of that space; the dots are
        the J̃-curvature of the elastic energies of F̃, of order μ0 and of either
        sign, and their coupling to u; in plane strain Ω and ψ_Frank do not
        depend on J̃). While K ≫ μ0 (K = 1000 μ0) the J̃ block stays positive
        definite, and eliminating J̃ first (no negatives) leaves the
        two-field structure with the p block -M (K M + ...)⁻¹ M, negative
        definite: each (p, J̃) pair owes exactly one negative, so the count is
        again the p dofs of sub-space 1 plus the free φ dofs, and J̃ owes none.
        """
        s = self.solver
        nown = owned_size(s)
        constrained = np.zeros(nown, dtype=bool)
        for bc in s.bcs:
            dofs, first_ghost = bc.dof_indices()
            constrained[dofs[:first_ghost]] = True
        count = 0
        for i in (1, 3):  # p, φ
            dofs = s.W.sub(i).collapse()[1]
            dofs = np.asarray(dofs)[np.asarray(dofs) < nown]
            count += int(np.count_nonzero(~constrained[dofs]))
        return self.comm.allreduce(count)

    def _factor_options(self, prefix):
        opts = PETSc.Options()
        # ICNTL(13) = 1: no ScaLAPACK root, so MUMPS reports the inertia of the whole
        # factor; ICNTL(24) = 1: detect null pivots at a singular (critical) state;
        # AMD ordering and diagonal scaling (ICNTL(7) = 0, ICNTL(8) = 1): 1.3-1.6x
        # faster than the automatic choices on the bilayers (as for Newton's LU);
        # ICNTL(14) = 100: twice the estimated workspace, since the LDLᵀ of a
        # saddle-point tangent delays pivots beyond MUMPS's estimate (INFOG(1) = -9
        # on three-field bending-published with the default 20 %).
        for icntl, value in ((13, 1), (24, 1), (7, 0), (8, 1), (14, 100)):
            opts[f"{prefix}mat_mumps_icntl_{icntl}"] = value

    def _cholesky(self, ksp, prefix):
        ksp.setOptionsPrefix(prefix)
        ksp.setType("preonly")
        pc = ksp.getPC()
        pc.setType("cholesky")
        pc.setFactorSolverType("mumps")
        self._factor_options(prefix)
        ksp.setFromOptions()

    # ------------------------------------------------------------ tangent
    def quasi_static_tangent(self):
        """Symmetric part of the consistent tangent without inertia and viscous regularisation.

        The branches are condensed over one step of `dt` from the current
        (committed) state: the tangent of the next load increment. A fixed
        `dt` (the run's nominal step) makes every assessment of a run, the
        bisection's short sub-steps included, ask the same question; the
        branches' relaxation over Δt is what softens the tangent at slow ramps.
        """
        self.solver.assemble_quasi_static_tangent(self.A, self.dt)
        # One matrix object for every state, with the (structurally symmetric) pattern
        # of the form: the factorisations reuse their symbolic analysis.
        if self._S is None:
            self._T = self.A.transpose(PETSc.Mat())
            self._S = self.A.copy()
        else:
            self.A.transpose(self._T)
            self.A.copy(self._S, PETSc.Mat.Structure.SAME_NONZERO_PATTERN)
        S, T = self._S, self._T
        S.axpy(1.0, T, PETSc.Mat.Structure.SAME_NONZERO_PATTERN)  # A + Aᵀ
        total = S.norm(PETSc.NormType.FROBENIUS)
        T.axpy(-1.0, self.A, PETSc.Mat.Structure.SAME_NONZERO_PATTERN)  # Aᵀ - A
        asym = T.norm(PETSc.NormType.FROBENIUS) / total if total > 0 else 0.0
        S.scale(0.5)
        S.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        return S, asym

    # ------------------------------------------------------------ assess
    def assess(self, eigen: bool | None = None, all_negative: bool = False) -> Assessment:
        """Unstable count of the current (converged) state; eigenpairs in `eigen` mode
        (the few nearest zero; with `all_negative`, every negative one as well)."""
        eigen = (self.mode == "eigen") if eigen is None else eigen
        S, asym = self.quasi_static_tangent()
        vals = np.full(self.n_eigs, np.nan)
        pairs = []
        if eigen or all_negative:
            nneg, vals, pairs = self._eigen(S, all_negative)
            if all_negative:
                self.negative_modes = [v for lam, v in pairs if lam < 0]
                self.negative_count = nneg - self.expected_negatives
        else:
            nneg = self._inertia(S)
        return Assessment(nneg - self.expected_negatives, vals, asym, [v for _, v in pairs], [lam for lam, _ in pairs])

    def _inertia(self, S):
        if self._ksp is None:
            self._ksp = PETSc.KSP().create(self.comm)
            self._cholesky(self._ksp, "lce_inertia_")
        self._ksp.setOperators(S)
        self._ksp.setUp()
        nneg, _, _ = self._ksp.getPC().getFactorMatrix().getInertia()
        return int(nneg)

    def _eigen(self, S, all_negative=False):
        """Eigenpairs of the pencil (S, B) nearest zero, by shift-invert.

        The factorisation of S - σB that the spectral transform makes also gives
        the inertia: at σ = 0 the unstable count, so eigen mode factorises once
        per state. A shift-invert solve finds the eigenvalues nearest σ; with
        `all_negative` (at a critical point), when the count says there are
        negative eigenvalues that the solve at σ = 0 did not reach (a mode that
        lost its stiffness abruptly), σ moves down (-0.01, -0.1, ... in units of
        μ0/Ly²) until all of them are found, or MAX_NEGATIVE_PAIRS of them.

        That cap matters where director folds pile up: at slow ramps the nearly
        pointwise θ balance folds node after node, and the count reaches tens
        of negative eigenvalues clustered far below zero; asking Krylov-Schur
        for all of them took over ten minutes per assessment on the mode case
        (140 × 10). The mode that has just crossed is among those nearest zero,
        which the solve at σ = 0 finds first.
        """
        if self._eps is None:
            eps = SLEPc.EPS().create(self.comm)
            eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)  # B is only semi-definite: purified
            eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_REAL)
            # The pencil is symmetric, so an eigenvalue's error is of the order of the square
            # of its residual: 1e-6 gives eigenvalues to ~1e-11 relative (measured on
            # buckling-published against 1e-8) in 2 restarts instead of 3, 135 ms instead of 219.
            eps.setTolerances(1e-6, 500)
            eps.getST().setType(SLEPc.ST.Type.SINVERT)
            # S - σB at σ < 0: B's pattern is a subset of S's
            eps.getST().setMatStructure(PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
            self._cholesky(eps.getST().getKSP(), "lce_eigen_")
            self._eps = eps
        eps = self._eps
        eps.setOperators(S, self.B)
        nneg, unstable, pairs = None, 0, []
        for sigma in (0.0, -1e-2, -1e-1, -1.0, -10.0, -100.0)[: None if all_negative else 1]:
            eps.setTarget(sigma)
            eps.getST().setShift(sigma)
            wanted = min(unstable, MAX_NEGATIVE_PAIRS) if all_negative else 0
            eps.setDimensions(self.n_eigs + wanted, PETSc.DECIDE)
            eps.solve()
            if nneg is None:
                nneg, _, _ = eps.getST().getKSP().getPC().getFactorMatrix().getInertia()
                unstable = int(nneg) - self.expected_negatives
            pairs = []
            for i in range(eps.getConverged()):
                v = S.createVecRight()
                pairs.append((eps.getEigenpair(i, v).real, v))
            pairs.sort(key=lambda p: p[0])
            if sum(1 for lam, _ in pairs if lam < 0) >= min(unstable, MAX_NEGATIVE_PAIRS):
                break
        # beyond the cap, the negative pairs farthest below zero are dropped (ascending order)
        negative = sum(1 for lam, _ in pairs if lam < 0)
        pairs = pairs[max(negative - MAX_NEGATIVE_PAIRS, 0) :]
        pairs = pairs[: max(self.n_eigs, min(unstable, MAX_NEGATIVE_PAIRS))]
        vals = np.full(self.n_eigs, np.nan)
        k = min(len(pairs), self.n_eigs)
        vals[:k] = [p[0] for p in pairs[:k]]
        return int(nneg), vals, pairs

    def overlap(self, v, w) -> float:
        """|v·Bw| / (‖v‖_B ‖w‖_B): 1 for the same mode shape, 0 for B-orthogonal ones."""
        Bw, Bv = self.B.createVecLeft(), self.B.createVecLeft()
        self.B.mult(w, Bw)
        self.B.mult(v, Bv)
        num, nv, nw = abs(v.dot(Bw)), v.dot(Bv), w.dot(Bw)
        Bw.destroy()
        Bv.destroy()
        return num / math.sqrt(max(nv * nw, 1e-300))

    # ------------------------------------------------------------ classify
    def classify(self, vec) -> dict:
        """Kind of instability an eigenvector describes.

        - director fold: most of its B-norm in θ (the nearly pointwise θ balance
          h(θ) = 0 losing its stiffness at a node), not a deformation mode;
        - localised (pull-in, creasing, electrode corner): more than half of |u|²
          on the top 2 % of the nodes;
        - otherwise global buckling, with the case's mode number (mid-line u_y
          projected on clamped-clamped modes; 0 where the case has none).
        """
        s = self.solver
        comm = self.comm
        nown = owned_size(s)
        Bx = self.B.createVecLeft()
        self.B.mult(vec, Bx)
        x, bx = vec.getArray(readonly=True), Bx.getArray(readonly=True)
        # vec is in PETSc (owned) layout, which is the owned part of the local layout
        u_map, th_map = s.u_map, s.theta_map
        u_own, th_own = u_map[u_map < nown], th_map[th_map < nown]
        norm_u = comm.allreduce(float(np.dot(x[u_own], bx[u_own])))
        norm_th = comm.allreduce(float(np.dot(x[th_own], bx[th_own])))
        Bx.destroy()
        director_share = norm_th / max(norm_u + norm_th, 1e-300)
        # nodal |u|² and |θ| with their coordinates, gathered (a few 10^4 nodes at most)
        w = as_function(s, vec)
        u_nodes = w.x.array[u_map].reshape(-1, 2)
        X = self._coordinates(s.Vu)
        n_owned_nodes = s.Vu.dofmap.index_map.size_local
        amp = np.sum(u_nodes[:n_owned_nodes] ** 2, axis=1)
        amp_all = np.concatenate(comm.allgather(amp))
        X_all = np.concatenate(comm.allgather(X[:n_owned_nodes]))
        top = max(4, int(math.ceil(LOCAL_NODES * amp_all.size)))
        order = np.argsort(amp_all)[::-1]
        local_share = float(amp_all[order[:top]].sum() / max(amp_all.sum(), 1e-300))
        if director_share > DIRECTOR_SHARE:
            th = w.x.array[th_map]
            Xt = self._coordinates(s.V1)
            nt = s.V1.dofmap.index_map.size_local
            th_all = np.concatenate(comm.allgather(np.abs(th[:nt])))
            Xt_all = np.concatenate(comm.allgather(Xt[:nt]))
            where = tuple(Xt_all[int(np.argmax(th_all))]) if th_all.size else (math.nan, math.nan)
            kind = "director-fold"
        else:
            where = tuple(X_all[order[0]]) if amp_all.size else (math.nan, math.nan)
            kind = "pullin" if local_share > LOCAL_SHARE else "buckling"
        mode, parity, coef = 0, math.nan, np.zeros(4)
        profile = s.setup.mode_profile(s, w)
        if profile is not None and kind == "buckling":
            xs, uy = profile
            mode, coef = buckling_mode(xs, uy)
            parity = float(np.dot(uy, uy[::-1]) / max(np.dot(uy, uy), 1e-300))
        return {
            "instability": kind,
            "mode": int(mode),
            "parity": parity,
            "location": where,
            "director_share": director_share,
            "local_share": local_share,
            "mode_coefficients": np.asarray(coef),
        }

    def _coordinates(self, V):
        """(x, y) of a space's dofs, tabulated once (the mesh does not move in the reference frame)."""
        key = id(V)
        if key not in self._dof_xy:
            self._dof_xy[key] = V.tabulate_dof_coordinates()[:, :2]
        return self._dof_xy[key]

    def destroy(self):
        for obj in (self._ksp, self._eps, self.A, self.B, self._S, self._T):
            if obj is not None:
                obj.destroy()


def load_tolerance(setup, load, rtol):
    """Bisection tolerance on the load: `rtol` of its change from the reference
    state, and never coarser than 5 V for an electric load (nondimensional units)."""
    if setup.electric:
        return min(rtol * abs(load), 5.0 / setup.case.scales.potential)
    return rtol * abs(load - 1.0)


def _step_to_mid_load(solver, start, span, max_parts=4) -> bool:
    """From the saved state `start`, reach its load + span in one step, else in 2 or 4
    (near a critical load Newton converges or stagnates on differences of round-off;
    a shorter step from a closer predictor is the cheap second chance)."""
    parts = 1
    while parts <= max_parts:
        solver.restore_state(start)
        if all(solver.try_step(span / parts) is not None for _ in range(parts)):
            return True
        parts *= 2
    return False


def locate_critical(
    solver, stability, stable, unstable, count_stable, rtol=2e-3, log=lambda m: None, max_bisections=30
):
    """Bisect in load between a stable and an unstable saved state, re-solving
    from the stable side each time (not interpolating).

    Returns (critical point, state of the first unstable point found). The
    solver is left in that unstable state.
    """
    setup = solver.setup
    lo, hi = stable, unstable
    for _ in range(max_bisections):
        l_lo, l_hi = setup.load_value(lo["t"]), setup.load_value(hi["t"])
        if abs(l_hi - l_lo) <= load_tolerance(setup, l_hi, rtol):
            break
        if not _step_to_mid_load(solver, lo, 0.5 * (hi["t"] - lo["t"])):  # keep the bracket
            log(f"  stability: bisection step failed ({solver.last_failure}); bracket kept")
            break
        a = stability.assess(eigen=False)
        if a.unstable_count > count_stable:
            hi = solver.save_state()
        else:
            lo = solver.save_state()
    # modes already unstable on the stable side: the new one is the negative mode
    # of the unstable side least like any of them
    old = []
    if count_stable > 0:
        solver.restore_state(lo)
        old = [v for _, v in stability.assess(all_negative=True).negative()]
    solver.restore_state(hi)
    negative = stability.assess(all_negative=True).negative()
    if not negative:
        raise RuntimeError("stability: no negative eigenpair converged at the critical point")
    overlap = [max((stability.overlap(v, w) for w in old), default=0.0) for _, v in negative]
    i = int(np.argmin(overlap)) if old else int(np.argmin([lam for lam, _ in negative]))
    lam, vec = negative[i]
    info = stability.classify(vec)
    cp = CriticalPoint(
        load=setup.load_value(hi["t"]),
        bracket=(setup.load_value(lo["t"]), setup.load_value(hi["t"])),
        eigenvalue=float(lam),
        vector=vec,
        **info,
    )
    return cp, hi


class StabilityMonitor:
    """Stability of every accepted step of a run: the record, the critical points
    (each rise of the unstable count, bisected in load) and, optionally, branch
    switching onto the first buckling mode.

    The critical point of the run is its first instability that deforms the
    body (buckling or a localised mode); director folds are recorded as events
    of their own and never taken for it.
    """

    MAX_EVENTS = 8  # bisections per run; later rises are recorded in the count only
    MAX_FOLDS = 1  # director folds bisected (eigen mode); later ones are listed at their step

    def __init__(self, solver, numerics, dt, log=lambda m: None):
        self.solver = solver
        # the reference state's branches at the first step's Δt (the point data are
        # otherwise only filled by the first Newton iteration)
        solver.update_constitutive(dt)
        self.log = log
        self.analysis = StabilityAnalysis(solver, numerics["stability"], numerics["stability_eigenvalues"], dt)
        self.switch = numerics["branch_switching"]
        self.stop_at = numerics["stop_at"]
        self.amplitude = numerics["branch_switch_amplitude"]
        self.rtol = numerics["critical_rtol"]
        self.events: list[CriticalPoint] = []
        self.margin = (math.inf, math.nan, -2)  # lowest eigenvalue of a stable state, its load, its label
        self.switched = False
        self.time = 0.0  # assessments of the accepted steps [s]
        self.bisection_time = 0.0  # locating critical points: re-solves and assessments [s]
        self._before = None
        self._last = self._assess()
        self.log(
            f"stability ({self.analysis.mode}): {self._describe(self._last)} at the start "
            f"({self.analysis.expected_negatives} negatives owed to p and free φ)"
        )

    @property
    def critical(self) -> CriticalPoint | None:
        """The first instability that is not a director fold."""
        return next((e for e in self.events if e.instability != "director-fold"), None)

    @property
    def stop_event(self) -> CriticalPoint | None:
        """The event at which `numerics.stop_at` ends the run, once it has been located.

        `critical`: the critical point (the path beyond it is an unstable
        equilibrium unless the branch is switched). `pullin`: the first localised
        mode; past it the smooth solution continues only as a mesh-scale
        pattern (a crease, a collapsing cell), so its load is the end of what
        the discretisation can represent.
        """
        if self.stop_at == "critical":
            return self.critical
        if self.stop_at == "pullin":
            return next((e for e in self.events if e.instability == "pullin"), None)
        return None

    def _assess(self, eigen=None):
        t0 = time.perf_counter()
        a = self.analysis.assess(eigen)
        self.time += time.perf_counter() - t0
        return a

    @staticmethod
    def _describe(a):
        eig = (
            ""
            if np.all(np.isnan(a.eigenvalues))
            else ", lowest eigenvalues " + " ".join(f"{v:.3e}" for v in a.eigenvalues)
        )
        return f"{a.unstable_count} unstable mode(s){eig}"

    def before_step(self):
        """Keep the last accepted state (a bisection starts there); past MAX_EVENTS only
        while the event `numerics.stop_at` asks for has not been located."""
        awaiting = self.stop_at != "never" and self.stop_event is None
        if len(self.events) < self.MAX_EVENTS or awaiting:
            self._before = self.solver.save_state()

    def after_step(self):
        """Assess the new state; where the unstable count rises, locate the critical point."""
        a = self._assess()
        if self._before is not None and a.unstable_count > self._last.unstable_count:
            if self._repeated_fold(a):
                self._last, self._before = a, None
                return
            t0 = time.perf_counter()
            after = self.solver.save_state()
            cp, _ = locate_critical(
                self.solver, self.analysis, self._before, after, self._last.unstable_count, self.rtol, self.log
            )
            self.events.append(cp)
            self.log(
                f"  stability: critical load {self._load_label(cp.load)} "
                f"(bracket {self._load_label(cp.bracket[0])} - {self._load_label(cp.bracket[1])}): "
                f"{cp.instability}, mode {cp.mode}, eigenvalue {cp.eigenvalue:.3e}, "
                f"θ share {cp.director_share:.2f}, top-node share {cp.local_share:.2f}"
            )
            # a run that ends at this event is left at the step's end, not switched
            ending = self.stop_event is not None
            if self.switch and not self.switched and cp.instability == "buckling" and not ending:
                self._perturb(cp.vector)  # continue from the critical state
                self.switched = True
                a = self._assess()
            else:
                self.solver.restore_state(after)
            self.bisection_time += time.perf_counter() - t0
        self._last = a
        self._before = None

    def _repeated_fold(self, a: Assessment) -> bool:
        """A rise of the count after the first director fold is listed at its step without
        bisection when every negative mode that is new (B-overlap below 1/2 with each
        mode negative before the step and each event's mode) is a director fold: the
        director balance folds node after node as the transition sweeps through a
        layer, and bisecting each would cost a run's worth of re-solves without telling
        more."""
        folds = sum(e.instability == "director-fold" for e in self.events)
        if folds < self.MAX_FOLDS:
            return False
        # Known: the modes negative before the step, and the events' modes. Without the
        # former, a mode that went negative at an earlier listed fold (or one of the
        # stable side's non-fold negatives) looked new at every later rise: each rise
        # was bisected, and the bisection, which compares with the stable side, then
        # found a fold (fig13_r, r = 2.3: 7 bisections, 40 s). The negatives of the last
        # full assessment (the last rise's, a bisection's unstable end) stand for those
        # before the step while the count has not changed since; else they are computed.
        an = self.analysis
        if an.negative_modes is None or an.negative_count != self._last.unstable_count:
            after = self.solver.save_state()
            self.solver.restore_state(self._before)
            an.assess(all_negative=True)
            self.solver.restore_state(after)
        known = an.negative_modes + [e.vector for e in self.events if e.vector is not None]
        unknown = [
            (lam, v)
            for lam, v in an.assess(all_negative=True).negative()
            if max((an.overlap(v, w) for w in known), default=0.0) < 0.5
        ]
        infos = [(lam, an.classify(v)) for lam, v in unknown]
        if any(info["instability"] != "director-fold" for _, info in infos):
            return False
        if infos:
            lam, info = min(infos, key=lambda p: p[0])
            load = self.solver.setup.load_value(self.solver.t)
            before = self.solver.setup.load_value(self._before["t"])
            self.events.append(
                CriticalPoint(load=load, bracket=(before, load), eigenvalue=float(lam), vector=None, **info)
            )
            self.log(
                f"  stability: director fold between {self._load_label(before)} and "
                f"{self._load_label(load)} (not bisected)"
            )
        return True

    def _perturb(self, vec):
        """w ← w + a v on the unstable state (and on its committed copies, so that no
        velocity is created): the next step follows the branch of that mode."""
        s = self.solver
        du = as_function(s, vec).x.array
        u = du[s.u_map]
        umax = max_abs(s.comm, u)
        i = int(np.argmax(np.abs(u))) if u.size else 0
        sign = 1.0 if (u.size == 0 or u[i] >= 0) else -1.0
        sign = s.comm.bcast(sign, root=0)
        scale = sign * self.amplitude / max(umax, 1e-300)
        s.perturb(scale * du)
        self.analysis.negative_modes = None  # the state has left the one they belong to
        self.log(f"  stability: branch switching, critical mode added with max |u| = {self.amplitude:g} Ly")

    def _load_label(self, load):
        s = self.solver
        if s.setup.electric:
            return f"{load * s.scales.potential:.1f} V"
        return f"λ = {load:.6f}"

    # ------------------------------------------------------------ output
    def record(self) -> dict:
        a = self._last
        labels = self._mode_labels(a)
        lowest = a.eigenvalues[0]
        # the smallest margin of a stable state: where an imperfect bifurcation (the
        # eigenvalue dips toward zero and recovers, no crossing) comes closest
        if a.unstable_count == 0 and np.isfinite(lowest) and lowest < self.margin[0]:
            self.margin = (float(lowest), self.solver.setup.load_value(self.solver.t), int(labels[0]))
        return {
            "unstable_count": a.unstable_count,
            "stability_eigenvalues": a.eigenvalues.copy(),
            "stability_eigenmodes": labels,
            "tangent_asymmetry": a.asymmetry,
        }

    def _mode_labels(self, a: Assessment) -> np.ndarray:
        """Per recorded eigenpair: its clamped-clamped mode number (global modes), 0 for a
        localised mode, -1 for a director mode; -2 where not computed."""
        labels = np.full(self.analysis.n_eigs, -2, dtype=np.int64)
        for i, v in enumerate(a.vectors[: self.analysis.n_eigs]):
            info = self.analysis.classify(v)
            labels[i] = {"director-fold": -1, "pullin": 0}.get(info["instability"], info["mode"])
        return labels

    def history_variables(self) -> dict:
        return {
            "unstable_count": ("1", "negative eigenvalues of the quasi-static Hessian reduced on (u, θ)"),
            "tangent_asymmetry": ("1", "‖A - Aᵀ‖/‖A + Aᵀ‖ of the quasi-static tangent"),
        }

    def history_profiles(self) -> dict:
        n = self.analysis.n_eigs
        return {
            "stability_eigenmodes": (
                "eig",
                np.arange(n),
                "1",
                "kind of each recorded eigenpair: clamped-clamped mode number of a global mode "
                "(0 where the case has no mode numbering), 0 localised, -1 director, -2 not computed",
                "1",
            ),
            "stability_eigenvalues": (
                "eig",
                np.arange(n),
                "1",
                "lowest eigenvalues of the quasi-static Hessian reduced on (u, θ), per unit "
                "L2-norm of (u/Ly, θ), in units of μ0/Ly² (NaN: not computed)",
                "1",
            ),
        }

    def _si(self, load):
        s = self.solver
        return load * s.scales.potential if s.setup.electric else load

    def _event(self, e: CriticalPoint) -> dict:
        return {
            "load": self._si(e.load),
            "instability": e.instability,
            "mode": e.mode,
            "eigenvalue": e.eigenvalue,
            "parity": None if math.isnan(e.parity) else e.parity,
            "location_m": [float(v) * self.solver.scales.length for v in e.location],
        }

    def attributes(self) -> dict:
        """critical_load [V or 1], critical_mode, instability, critical_location [m] (+ details).

        `instability` is "none" when the run stayed stable or only its director
        folded; the folds are in `director_fold_load` and the events list.
        """
        unit = "V" if self.solver.setup.electric else "1"
        folds = [e for e in self.events if e.instability == "director-fold"]
        out = {
            "stability_mode": self.analysis.mode,
            "stability_time_s": self.time,
            "stability_bisection_time_s": self.bisection_time,
            "stability_saddle_negatives": self.analysis.expected_negatives,
            "stability_events_json": json.dumps([self._event(e) for e in self.events]),
            "director_fold_load": self._si(folds[0].load) if folds else np.nan,
            "director_fold_load_units": unit,
            "critical_load_units": unit,
            "critical_location_units": "m",
            "stability_margin_min": self.margin[0] if math.isfinite(self.margin[0]) else np.nan,
            "stability_margin_load": self._si(self.margin[1]),
            "stability_margin_load_units": unit,
            "stability_margin_mode": self.margin[2],
        }
        cp = self.critical
        if cp is None:
            out.update(critical_load=np.nan, critical_mode=0, instability="none", critical_location=[np.nan, np.nan])
            return out
        out.update(
            critical_load=self._si(cp.load),
            critical_bracket=[self._si(b) for b in cp.bracket],
            critical_mode=cp.mode if cp.instability == "buckling" else 0,
            instability=cp.instability,
            critical_location=[float(v) * self.solver.scales.length for v in cp.location],
            critical_eigenvalue=cp.eigenvalue,
            critical_parity=cp.parity,
            critical_director_share=cp.director_share,
            critical_local_share=cp.local_share,
            critical_mode_coefficients=[float(c) for c in cp.mode_coefficients],
        )
        return out

    # ------------------------------------------------------------ checkpoint
    def checkpoint_state(self) -> dict:
        """Picklable state (this rank's part of the eigenvectors as arrays)."""

        def arr(v):
            return None if v is None else v.getArray(readonly=True).copy()

        events = [
            {f: getattr(e, f) for f in CriticalPoint.__dataclass_fields__} | {"vector": arr(e.vector)}
            for e in self.events
        ]
        last = self._last
        modes = self.analysis.negative_modes
        return {
            "events": events,
            "margin": self.margin,
            "switched": self.switched,
            "time": self.time,
            "bisection_time": self.bisection_time,
            "last": (last.unstable_count, last.eigenvalues.copy(), last.asymmetry),
            "negative_modes": None if modes is None else [arr(v) for v in modes],
            "negative_count": self.analysis.negative_count,
        }

    def restore_checkpoint(self, state: dict):
        def vec(a):
            if a is None:
                return None
            v = self.analysis.A.createVecRight()
            v.getArray()[:] = a
            return v

        self.events = [CriticalPoint(**(e | {"vector": vec(e["vector"])})) for e in state["events"]]
        self.margin, self.switched = state["margin"], state["switched"]
        self.time, self.bisection_time = state["time"], state["bisection_time"]
        count, values, asym = state["last"]
        self._last = Assessment(count, values, asym)
        modes = state.get("negative_modes")
        self.analysis.negative_modes = None if modes is None else [vec(a) for a in modes]
        self.analysis.negative_count = state.get("negative_count", -1)

    def destroy(self):
        self.analysis.destroy()


def mode_functions(solver) -> dict:
    """Functions holding the critical eigenvector for field output (zero until it is known)."""
    return {
        "critical_mode_u": fem.Function(solver.Vu, name="critical_mode_u"),
        "critical_mode_theta": fem.Function(solver.V1, name="critical_mode_theta"),
    }


def fill_mode_functions(solver, vec, functions: dict):
    """Split an eigenvector into its u and θ parts, scaled to max |u| = 1 (a shape, no unit)."""
    w = as_function(solver, vec).x.array
    u = w[solver.u_map]
    scale = max_abs(solver.comm, u)
    scale = 1.0 / scale if scale > 0 else 1.0
    functions["critical_mode_u"].x.array[:] = scale * u
    functions["critical_mode_theta"].x.array[:] = scale * w[solver.theta_map]
