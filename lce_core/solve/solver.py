"""One simulation of the electro-viscoelastic LCE model (Section 6, App. E).

`LCESolver` assembles the parts and is the API cases, the runner, the
stability analysis and the tests use:

- `MixedState` (`lce_core.fem.state`): the unknowns, the committed step, Newmark;
- `Forms` (`lce_core.fem.forms`): the residual and tangent from `MaterialModel`;
- `ViscousBranches` (`lce_core.fem.branches`): the Maxwell branches at the points;
- `NewtonSolver` (`lce_core.solve.newton`): SNES with the pointwise update inside;
- `Observables` (`lce_core.fem.observables`): probes, energies, min J, reactions;

and owns the step transaction: `try_step` (predict, solve, commit or undo),
`save_state` / `restore_state`.
"""

from __future__ import annotations

import time

import numpy as np
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI

from lce_core.cases import setup_for
from lce_core.fem.boundary import Boundary, rectangle_mesh
from lce_core.fem.branches import NG, LocalUpdateError, ViscousBranches
from lce_core.fem.forms import Forms
from lce_core.fem.jit import form_options
from lce_core.fem.observables import Observables
from lce_core.fem.quadrature import QuadratureData
from lce_core.fem.state import MixedState
from lce_core.model.constants import MaterialConstants
from lce_core.model.material_model import MaterialModel
from lce_core.params.case import Case
from lce_core.solve.newton import ConvergenceRules, NewtonFailure, NewtonSolver
from lce_core.solve.rate_operator import RateOperator

__all__ = ["LCESolver", "NewtonFailure"]

# Constants of the rate terms: zero in the quasi-static tangent (stability analysis).
RATE_CONSTANTS = ("rho", "eta0", "gamma_rot")


class LCESolver:
    def __init__(self, case: Case, comm=MPI.COMM_WORLD, log=None, eigen_offset=None):
        t0 = time.perf_counter()
        self.case, self.comm = case, comm
        self.log = log or (lambda msg: None)
        self.setup = setup_for(case)
        self.scales = case.scales
        num = case.numerics
        self.jit = form_options(num["jit_opt"])
        # eigen_offset: the node-height shift d(x) of eigenvector imperfections (lce_core.stability.seeds)
        self.msh = rectangle_mesh(self.setup, comm, eigen_offset)
        self.state = MixedState(self.msh, case, self.setup.plane_stress)
        # the spaces and dof maps, for vectors and functions on them (fixed for the run)
        st = self.state
        self.W, self.Vu, self.V1, self.u_map, self.theta_map = st.W, st.Vu, st.V1, st.u_map, st.theta_map
        self.dofs = st.global_size
        self.constants = MaterialConstants(self.msh, case)
        self.dt = fem.Constant(self.msh, 1.0)
        self.load = fem.Constant(self.msh, 0.0)
        self.qd = QuadratureData(self.msh, num["quadrature_degree"])
        self.viscous = ViscousBranches(self.qd, self.constants, self.constants.branches)
        self.boundary = Boundary(self.setup.fixes(), self.W, self.msh, self.load)
        self.bcs = self.boundary.bcs
        self.forms = Forms(self.state, MaterialModel(self.constants), self.viscous, self.qd, self.dt, case, self.jit)
        self.compile_time = self.forms.compile_time
        self.newton = NewtonSolver(
            comm,
            self.forms.residual,
            self.forms.jacobian,
            self.state.w,
            self.bcs,
            ConvergenceRules.from_numerics(num),
            self._pointwise_update,
            self.viscous.assemble_tangent,
            num["petsc_options"],
        )
        self.observe = Observables(
            self.state, self.forms, self.viscous, self.qd, self.setup.probe_points(), self.scales, comm, self.jit
        )
        self.setup_time = time.perf_counter() - t0
        self.t = 0.0
        self.last_residual = 0.0
        self.last_failure = ""
        self.prediction_error = float("nan")
        self._rate_operator = None  # 𝒦(s) by parts, made when first asked for
        self.tangent_fallbacks = 0  # step tangents whose branch relaxation failed (linearised at Fv_n)

    # -- pointwise state --------------------------------------------------
    def update_constitutive(self, dt: float | None = None):
        """Evaluate g at the points and advance the Maxwell branches to it over Δt."""
        if dt is not None:
            self.dt.value = dt
        self.viscous.set_g(self.qd.evaluate(self.forms.g_expr))
        self.viscous.update(float(self.dt.value))

    def _pointwise_update(self) -> str:
        """The branch update at the iterate, decided on all ranks together: "" or why it failed."""
        message = ""
        try:
            self.update_constitutive()
        except LocalUpdateError as exc:
            message = str(exc)
        return next((m for m in self.comm.allgather(message) if m), "")

    def residual_norm(self) -> float:
        """|R| at the current iterate, with the pointwise state as last updated."""
        return self.newton.assemble_residual().norm()

    # -- tangent ----------------------------------------------------------
    def create_tangent_matrix(self):
        return fem_petsc.create_matrix(self.forms.jacobian)

    def assemble_quasi_static_tangent(self, A, branch_dt: float | None = None):
        """The consistent tangent without inertia and the rate terms (η0, γ1) into A.

        With `branch_dt` the branches are condensed over one step of that size
        from the committed state (the tangent of the next load increment);
        the pointwise state is left as it was.
        """
        saved_branches = None
        if branch_dt is not None and self.viscous.nb:
            saved_branches = self.viscous.save_state()
            # g from w: after a branch switch w has moved since the last update
            self.viscous.set_g(self.qd.evaluate(self.forms.g_expr))
            failed = ""
            try:
                self.viscous.update(branch_dt)  # from Fv_n, the same F
            except LocalUpdateError as exc:
                failed = str(exc)
            if any(self.comm.allgather(failed)):
                # Near a collapsing cell the relaxation over Δt at fixed F can fail although the
                # step converged: the branches are then linearised at Fv_n for the same Δt
                # (the branch term of 𝒦(1/Δt), docs/stability.md) instead of after relaxing.
                self.viscous.restore_state(saved_branches)
                self.viscous.set_g(self.qd.evaluate(self.forms.g_expr))
                self.viscous.linearise_committed(branch_dt)
                self.tangent_fallbacks += 1
            else:
                self.viscous.assemble_tangent()
        else:
            self.viscous.assemble_tangent()
        try:
            self._assemble_jacobian(A, {k: 0.0 for k in RATE_CONSTANTS})
        finally:
            if saved_branches is not None:
                self.viscous.restore_state(saved_branches)

    def _assemble_jacobian(self, A, constants: dict):
        """The Newton tangent into A with the Constants named in `constants` set to those
        values for the assembly only (then restored)."""
        c = self.constants
        saved = {k: float(getattr(c, k).value) for k in constants}
        try:
            for k, v in constants.items():
                getattr(c, k).value = v
            A.zeroEntries()
            fem_petsc.assemble_matrix(A, self.forms.jacobian, bcs=self.bcs)
            A.assemble()
        finally:
            for k, v in saved.items():
                getattr(c, k).value = v

    def assemble_rate_operator(self, A, s: float):
        """The rate operator 𝒦(s) at the committed state into A (docs/stability.md):

            𝒦(s) = K_eq + Σ_i A_i(Δt = 1/s, Fv = Fv_n) + s (γ1 M_θ + η0 K_KV) + s² ρ M_u,

        the linearisation of the evolution equations about the state for a
        perturbation growing like e^{st}. It is the Newton tangent of a step of
        Δt = 1/s taken at w = w_n (where Ḟ and θ̇ vanish, so the dashpots give
        exactly s η0 K_KV and s γ1 M_θ), with the branches linearised at their
        committed Fv and the Newmark mass ρ/(β Δt²) scaled by β to s² ρ.

        s = inf: the instantaneous operator, branches glassy (Δt = 0) and no rate
        terms. s = 0: the relaxed operator K_eq, the branches with neither stiffness
        nor stress. Why not the limit s → 0 of the expression above: it keeps each
        branch's committed stress frozen while the perturbation grows on a time far
        longer than τ_i, over which that stress itself relaxes away; a prestressed
        branch then leaves a geometric stiffness of either sign, and 𝒦(s) is not
        monotone in s below the prestressed branches' rates (the published
        Fréedericksz case halfway up its ramp: tens of spurious unstable modes at
        s ≪ 1/τ_1 that K_eq does not have). Where the branches carry no stress
        (Hoff's strip, a slow ramp) both limits agree.

        Assembled from parts that do not depend on s, once per state
        (`lce_core.solve.rate_operator`); the pointwise state is left as it was.
        """
        if self._rate_operator is None:
            self._rate_operator = RateOperator(self, RATE_CONSTANTS)
        self._rate_operator.assemble(A, s)

    # -- step transaction -------------------------------------------------
    def try_step(self, dt):
        """One load step of size dt [s]; Newton iterations, or None with the state restored."""
        self.dt.value = dt
        self.load.value = self.setup.load_value(self.t + dt)
        self.boundary.at_time(self.t + dt)
        self.state.predict(dt)
        predicted = self.state.w.x.array.copy() if self.state.rate is not None else None
        try:
            its, norms = self._solve(dt)
        except NewtonFailure as exc:
            self.state.rollback()
            self.viscous.rollback()
            self.last_failure = str(exc)
            return None
        self.last_residual, self.last_norms = norms[-1], list(norms)
        self.prediction_error = self._distance(predicted)
        self.state.commit(dt)
        self.viscous.commit()
        self.t += dt
        return its

    def _solve(self, dt):
        """Newton from the predictor; where a solve with chord steps fails, once more
        with a new Jacobian at every iteration. Near a singular point (a bisection
        closing in on a critical load) a chord increment can lead the iterate
        astray where full Newton converges; the retry makes chord steps never
        cost a step that full Newton would take."""
        try:
            return self.newton.solve()
        except NewtonFailure:
            if all(self.newton.fresh):
                raise
        self.state.rollback()
        self.viscous.rollback()
        self.state.predict(dt)
        rules = self.newton.rules
        ratio, rules.chord_ratio = rules.chord_ratio, 0.0
        try:
            return self.newton.solve()
        finally:
            rules.chord_ratio = ratio

    def _distance(self, predicted) -> float:
        """max |w - w_predicted| over the u [Ly] and θ [rad] dofs: the local error
        estimate of a step (NaN without a predictor, at the first step)."""
        if predicted is None:
            return float("nan")
        own = self.state.owned_size
        d = 0.0
        for dofs in (self.state.u_map, self.state.theta_map):
            dofs = dofs[dofs < own]
            if dofs.size:
                d = max(d, float(abs(self.state.w.x.array[dofs] - predicted[dofs]).max()))
        return self.comm.allreduce(d, op=MPI.MAX)

    def save_state(self) -> dict:
        """A copy of everything a step changes (fields, Newmark vectors, branches, load)."""
        return {
            "t": self.t,
            "dt": float(self.dt.value),
            **self.state.save(),
            "residual": self.last_residual,
            "viscous": self.viscous.save_state(),
        }

    def restore_state(self, saved: dict):
        """Return to a state from `save_state` (boundary data follow its load)."""
        self.t = saved["t"]
        self.dt.value = saved["dt"]
        self.state.restore(saved)
        self.last_residual = saved["residual"]
        self.viscous.restore_state(saved["viscous"])
        self.load.value = self.setup.load_value(self.t)
        self.boundary.at_time(self.t)

    # -- observables ------------------------------------------------------
    def integrals(self):
        return self.observe.integrals()

    def min_jacobian(self):
        """min J = det F over the quadrature points at the last accepted step, and the
        (nondimensional) centre of its cell.

        The mixed form constrains J only through its projection on the degree-1
        pressure space, so J can vary inside a cell at no volumetric cost;
        where the field is strong the electric enthalpy -ε/2 J C⁻¹:(∇φ⊗∇φ) of
        a thinning cell drives such a pattern until points lose most of their
        volume, and the discrete solution no longer describes a nearly
        incompressible material.
        """
        return self.observe.min_jacobian()

    def localisation(self):
        """(min ρ, cell centre, boundary cell?), ρ = det F at a point / its cell's mean det F
        (see Observables.localisation)."""
        return self.observe.localisation()

    def min_volume_ratio(self) -> float:
        """min J̃ over the quadrature points (three-field): the volume ratio the energies see
        (NaN in the two-field formulation)."""
        return self.observe.min_volume_ratio()

    def probes(self):
        return self.observe.probes()

    def probe_gradient(self, name):
        return self.observe.probe_gradient(name)

    def probe_displacements(self, names):
        return self.observe.probe_displacements(names)

    def displacement_at(self, points, w=None):
        return self.observe.displacement_at(points, w)

    def reaction(self, name: str) -> float:
        """The reaction force on the dofs of the case type's fix `name` (nondimensional)."""
        return self.observe.reaction(self.boundary.dofs[name])

    def displacement(self, w=None):
        return self.state.displacement(w)

    def director_angle(self):
        return self.state.director_angle()

    def potential(self):
        return self.state.potential()

    def perturb(self, dw, branch_dt: float | None = None):
        """Add δw (an array on the mixed space) to the accepted state as if the last step
        had reached it: the next step starts from the perturbed, motionless state.

        Every piece of the state that a step reads moves with it: the iterate w and the
        committed w_n (whose θ is the θ_n of the director viscosity and the rates) and
        the Newmark displacement u_n by δw, v_n and a_n not at all (no velocity or
        acceleration is added), and the branches' Fv and committed Fv_n by

            δFv = (dFv/dg) δg,

        the branch update over one step of `branch_dt` (None: the run's nominal step)
        from the committed state, linearised. Why this δFv: the step tangent whose
        eigenvector δw is condenses the branches with exactly this dFv/dg over the same
        Δt, so (w + δw, Fv + δFv) solves that step to first order, which is what
        committing it claims. Keeping Fe = F Fv⁻¹ (δFv = Fv F⁻¹ δF) would say the
        branches had relaxed fully to the seed (the relaxed operator's answer, and
        det Fv = 1 only for an isochoric δF); δFv = 0 is the glassy answer, which
        leaves the straight path a solution of the next step: with no director
        viscosity, dashpot or inertia nothing else remembers the seed, and Newton
        returns to the unstable path.
        """
        v = self.viscous
        g0 = self.qd.evaluate(self.forms.g_expr).reshape(-1, NG) if v.nb else None
        self.state.shift(dw)
        if not v.nb:
            return
        g = self.qd.evaluate(self.forms.g_expr).reshape(-1, NG)
        dt = self.case.duration / self.case.loading["steps"] if branch_dt is None else branch_dt
        saved = v.save_state()
        try:
            v.set_g(g0)
            v.update(dt)  # as the step tangent condenses the branches: from Fv_n, over Δt
            v.assemble_tangent()
            dFv = np.einsum("bpij,pj->bpi", v.save_state()["arrays"]["_dFv_dg"], g - g0)
        finally:
            v.restore_state(saved)
        arrays = saved["arrays"]
        arrays["Fv"] = arrays["Fv"] + dFv
        arrays["Fv_n"] = arrays["Fv_n"] + dFv
        # the next update's predictor starts from here: δg is in Fv already
        arrays["g"], arrays["_g_last"] = g, g.copy()
        v.restore_state(saved)

    def owned_size(self) -> int:
        """Dofs of the mixed space this rank owns: the PETSc layout of a vector on W."""
        return self.state.owned_size
