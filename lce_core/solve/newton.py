"""Newton's method for one load step, on PETSc SNES.

Every residual evaluation first advances the Maxwell branches pointwise to the
iterate (`update_pointwise`, which returns "" or the reason it failed). A
failed pointwise update is a domain error: the line-search pre-check halves
the Newton increment until the update succeeds (up to `MAX_BACKTRACKS`
times), and a residual at a point outside the domain is reported as Inf so
SNES stops. The acceptance rules (`ConvergenceRules`) are a named SNES
convergence test whose thresholds are case parameters (numerics.newton_*).

PETSc options live under the prefix `lce_`; a case file may override any
(numerics.petsc_options, e.g. {snes_linesearch_type: bt}). The linear solve is
a MUMPS LU whose controls are those of `lce_core.solve.mumps`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dolfinx.fem import petsc as fem_petsc
from petsc4py import PETSc

from lce_core.solve import mumps

OPTIONS_PREFIX = "lce_"
MAX_BACKTRACKS = 4
MAX_CHORD_STEPS = 3  # chord iterations expected at most before a Jacobian is kept
Reason = PETSc.SNES.ConvergedReason


class NewtonFailure(RuntimeError):
    pass


@dataclass
class ConvergenceRules:
    """When a Newton solve is done, and when it will not converge (see `lce_core.params.sections.Numerics`).

    - converged: |R| ≤ atol, or |R| ≤ rtol |R_0|;
    - stalled but accepted (recorded with the step): from the third residual
      on, |R| no longer falls by `stall_ratio` per iteration (quadratic
      convergence lost to round-off, or a near-singular tangent at a
      bifurcation) while |R| ≤ roundoff_factor · atol or |R| ≤ stall_tol;
    - stagnated: |R| has not fallen by `stagnation_ratio` over the last
      `stagnation_window` iterations, so a shorter step is cheaper than the
      remaining iterations;
    - failed: `max_it` iterations, or a non-finite residual.
    """

    atol: float
    rtol: float
    stall_tol: float
    max_it: int
    stall_ratio: float
    roundoff_factor: float
    stagnation_ratio: float
    stagnation_window: int
    chord_ratio: float = 0.0

    @classmethod
    def from_numerics(cls, num: dict) -> "ConvergenceRules":
        return cls(
            num["newton_atol"],
            num["newton_rtol"],
            num["newton_stall_tol"],
            num["newton_max_it"],
            num["newton_stall_ratio"],
            num["newton_roundoff_factor"],
            num["newton_stagnation_ratio"],
            num["newton_stagnation_window"],
            num["newton_chord_ratio"],
        )

    def keep_jacobian(self, norms: list) -> bool:
        """Whether the next increment may reuse the factorised Jacobian (a chord step).

        A chord iteration contracts |R| by about the factor the last one did (that
        factor is C|Δw|, C the tangent's Lipschitz constant over its norm), and costs
        a residual and a back-substitution instead of an assembly and a
        factorisation. So the Jacobian is kept when the last iteration cut |R| by
        at least `chord_ratio` and, at that rate, at most MAX_CHORD_STEPS more
        reach the tolerance. Never at the first iteration of a step: each step
        starts from a Jacobian of its own, so a step's iterates depend on its
        starting state only (a resumed run repeats the uninterrupted one). Nor for
        the last increment `max_it` allows: a chord increment is never judged a
        stall, so it must leave room for a fresh one.
        """
        if self.chord_ratio <= 0.0 or len(norms) < 2 or len(norms) >= self.max_it - 1:
            return False
        target = max(self.atol, self.rtol * norms[0])
        if not (norms[-2] > 0.0 and target > 0.0):
            return False
        rate = norms[-1] / norms[-2]
        if not 0.0 < rate <= self.chord_ratio:
            return False
        return math.log(target / norms[-1]) / math.log(rate) <= MAX_CHORD_STEPS

    def __call__(self, it: int, norms: list, fresh: bool = True) -> tuple[int, str]:
        """(SNES reason, message) after residual number `it`; reason 0: iterate on.
        `fresh`: the last increment came from a Jacobian of the current step's last
        iterate (a chord increment converges linearly, which is no stall)."""
        r = norms[-1]
        if not math.isfinite(r):
            return Reason.DIVERGED_FUNCTION_NANORINF, "residual is not finite"
        if r <= self.atol:
            return Reason.CONVERGED_FNORM_ABS, ""
        if it > 0 and r <= self.rtol * norms[0]:
            return Reason.CONVERGED_FNORM_RELATIVE, ""
        if (
            it > 1
            and fresh
            and r >= self.stall_ratio * norms[-2]
            and (r <= self.roundoff_factor * self.atol or r <= self.stall_tol)
        ):
            return Reason.CONVERGED_ITS, ""
        if it >= self.max_it:
            return Reason.DIVERGED_MAX_IT, f"no convergence in {self.max_it} iterations (|R| = {r:.3e})"
        if it > self.stagnation_window and r > self.stagnation_ratio * norms[-1 - self.stagnation_window]:
            return Reason.DIVERGED_DTOL, f"Newton stagnated (|R| = {r:.3e} after {it} iterations)"
        return 0, ""


class NewtonSolver:
    """SNES (newtonls, basic line search, MUMPS LU) on the forms of one problem.

    `update_pointwise()` advances the quadrature-point state to the current
    `w` (returns "" or why it failed); `before_jacobian()` forms the
    condensed branch tangent the Jacobian form reads.
    """

    def __init__(
        self,
        comm,
        residual,
        jacobian,
        w,
        bcs,
        rules: ConvergenceRules,
        update_pointwise,
        before_jacobian,
        petsc_options=None,
    ):
        self.comm, self.residual, self.jacobian, self.w, self.bcs = comm, residual, jacobian, w, bcs
        self.rules = rules
        self.update_pointwise, self.before_jacobian = update_pointwise, before_jacobian
        self.A = fem_petsc.create_matrix(jacobian)
        self.b = fem_petsc.create_vector(residual.function_spaces)
        # SNES iterates on a vector of its own: `w` is loaded from whichever vector a
        # callback is given, so the pre-check can try points without moving the iterate
        self.x = w.x.petsc_vec.duplicate()
        self._trial = w.x.petsc_vec.duplicate()  # the pre-check's candidate point
        self.snes = PETSc.SNES().create(comm)
        self.snes.setOptionsPrefix(OPTIONS_PREFIX)
        self.snes.setType("newtonls")
        self.snes.getLineSearch().setType("basic")
        ksp = self.snes.getKSP()
        mumps.use_lu(ksp)
        self.snes.setFunction(self._residual, self.b)
        self.snes.setJacobian(self._jacobian, self.A)
        self.snes.setConvergenceTest(self._converged)
        self.snes.setLineSearchPreCheck(self._backtrack)
        # stol = 0: no 'converged' verdict from a short (backtracked) increment
        self.snes.setTolerances(max_it=rules.max_it, stol=0.0)
        opts = PETSc.Options()
        # the case file's options, kept in the database until the first solve has
        # built the factorisation (MUMPS reads its own then), and removed after it
        self._case_options = [f"{OPTIONS_PREFIX}{k}" for k in (petsc_options or {})]
        for k, v in (petsc_options or {}).items():
            opts[f"{OPTIONS_PREFIX}{k}"] = v
        self.snes.setFromOptions()
        mumps.set_lu_controls(ksp, self.A)  # after setFromOptions: only where the PC is still MUMPS LU
        self.norms, self.fresh, self.message, self._updated = [], [], "", None

    def _forget_case_options(self):
        """Remove the case file's options from the database: they belong to this solver,
        not to every later one of the process."""
        opts = PETSc.Options()
        for key in self._case_options:
            opts.delValue(key)
        self._case_options = []

    # -- callbacks ---------------------------------------------------------
    def _load(self, x):
        """Make `w` the point x."""
        x.copy(self.w.x.petsc_vec)
        self.w.x.scatter_forward()

    def _update(self) -> bool:
        """Pointwise update at `w` unless it was done there already (by the pre-check)."""
        if self._updated is not None and np.array_equal(self._updated, self.w.x.array):
            return True
        failure = self.update_pointwise()
        self._updated = self.w.x.array.copy() if not failure else None
        self.message = failure
        return not failure

    def _residual(self, snes, x, b):
        self._load(x)
        if not self._update():
            b.set(math.inf)
            return
        self.assemble_residual(b)

    def assemble_residual(self, b=None):
        """R at the current w with the pointwise state as it is (default: into self.b);
        w must carry its Dirichlet values (see below)."""
        b = self.b if b is None else b
        with b.localForm() as bl:
            bl.set(0.0)
        fem_petsc.assemble_vector(b, self.residual)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        # No lifting: `solve` gives w its Dirichlet values before the first iteration, so
        # g - w = 0 on those dofs, the lifting term -J (g - w) vanishes (it would cost a
        # Jacobian kernel on every boundary cell per residual), and the rows set here,
        # g - w, are 0: the increments keep the values.
        # w, not x: SNES work vectors do not carry up-to-date ghost values.
        fem_petsc.set_bc(b, self.bcs, self.w.x.petsc_vec, -1.0)
        return b

    def _jacobian(self, snes, x, A, P):
        if self.rules.keep_jacobian(self.norms):
            # A untouched: its object state is unchanged, so the PC keeps its factors
            self.fresh.append(False)
            return
        self.fresh.append(True)
        # w is x: the last residual was evaluated there (by the line search or first)
        self.before_jacobian()
        A.zeroEntries()
        fem_petsc.assemble_matrix(A, self.jacobian, bcs=self.bcs)
        A.assemble()

    def _backtrack(self, x, y):
        """Halve the increment y until the pointwise update at x - y succeeds."""
        trial = self._trial
        for _ in range(MAX_BACKTRACKS):
            trial.waxpy(-1.0, y, x)
            self._load(trial)
            if self._update():
                break
            y.scale(0.5)

    def _converged(self, snes, it, norms):
        self.norms.append(float(norms[2]))
        reason, message = self.rules(it, self.norms, fresh=not self.fresh or self.fresh[-1])
        if reason < 0 and not self.message:  # a failed pointwise update says more
            self.message = message
        return reason

    # -- solve ------------------------------------------------------------
    def solve(self) -> tuple[int, list]:
        """Solve from the current `w` (boundary values set first); (iterations, residual norms)."""
        self.norms, self.fresh, self.message, self._updated = [], [], "", None
        fem_petsc.set_bc(self.w.x.petsc_vec, self.bcs)
        self.w.x.petsc_vec.copy(self.x)
        try:
            self.snes.solve(None, self.x)
        finally:
            if any(self.fresh):  # the factorisation exists: MUMPS has read its options
                self._forget_case_options()
        self._load(self.x)
        reason = self.snes.getConvergedReason()
        if reason < 0:
            if reason == Reason.DIVERGED_LINEAR_SOLVE:
                self.message = "linear solver failed" + self._factor_error()
            raise NewtonFailure(self.message or f"SNES diverged ({reason})")
        return self.snes.getIterationNumber(), self.norms

    def _factor_error(self) -> str:
        """` (MUMPS INFOG(1) = …)` when the factorisation is what failed, else '' (see
        `mumps.factor_error`)."""
        return mumps.factor_error(self.snes.getKSP().getPC())

    def destroy(self):
        self._forget_case_options()
        self.snes.destroy()
        self.A.destroy()
        self.b.destroy()
        self.x.destroy()
        self._trial.destroy()
