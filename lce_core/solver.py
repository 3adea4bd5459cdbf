"""Mixed finite-element solver of the electro-viscoelastic LCE model (Section 6, App. E).

Unknowns (one mixed space): u (degree 2, vector), p, θ, φ (degree 1) and, in plane
stress, F33 (degree 1). Taylor-Hood-type u/p pairing avoids volumetric locking at
K = 1000 μ0. The equilibrium equations E.1-E.4 are the first variation of one
functional (electric enthalpy with φ as unknown, mixed volumetric term); the
Maxwell branches enter through condensed quadrature-point data
(`lce_core.viscous`), inertia (Newmark) and Kelvin-Voigt stress are added to the
u-equation. Newton with a direct solver (MUMPS) solves each step; a step whose
Newton fails is halved and retried.
"""
from __future__ import annotations

import math
import time

import basix
import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from dolfinx.mesh import compute_midpoints
from mpi4py import MPI
from petsc4py import PETSc

from . import energy
from .cases import setup_for
from .kinematics import deformation_gradient, director, gradient3
from .material import MaterialConstants
from .parameters import Case
from .probes import PointProbe
from .viscous import LocalUpdateError, QuadratureData, ViscousBranches

class NewtonFailure(RuntimeError):
    pass


def jit_options(case: Case):
    # -O1: measured to compile ~3x faster than dolfinx's -O2 with the same kernel speed.
    return {"cffi_extra_compile_args": [case.numerics["jit_opt"]], "cffi_libraries": ["m"]}


class LCESolver:
    """One simulation: spaces, forms, Newton, time stepping."""

    def __init__(self, case: Case, comm=MPI.COMM_WORLD, log=None):
        self.case = case
        self.comm = comm
        self.log = log or (lambda msg: None)
        self.setup = setup_for(case)
        self.scales = case.scales
        num = case.numerics
        self.jit = jit_options(case)
        t0 = time.perf_counter()
        self.msh = self.setup.mesh(comm)
        msh = self.msh
        cell = msh.basix_cell()
        self.plane_stress = self.setup.plane_stress
        Pu = basix.ufl.element("Lagrange", cell, num["u_degree"], shape=(2,))
        P1 = basix.ufl.element("Lagrange", cell, 1)
        elements = [Pu, P1, P1, P1] + ([P1] if self.plane_stress else [])
        self.W = fem.functionspace(msh, basix.ufl.mixed_element(elements))
        self.w = fem.Function(self.W, name="state")
        self.w_n = fem.Function(self.W)
        self.c = MaterialConstants(msh, case)
        self.dt = fem.Constant(msh, 1.0)
        self.load = fem.Constant(msh, 0.0)
        self.Vu, self.u_map = self._collapse(0)
        self.V1, self.theta_map = self._collapse(2)
        self.phi_map = self._collapse(3)[1]
        self.u_n = fem.Function(self.Vu)
        self.v_n = fem.Function(self.Vu)
        self.a_n = fem.Function(self.Vu)
        self._set_initial_state()
        qdeg = num["quadrature_degree"]
        self.qd = QuadratureData(msh, qdeg)
        self.dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": qdeg})
        self.viscous = ViscousBranches(self.qd, self.c, self.c.branches, self.jit)
        self.bcs = self.setup.boundary_conditions(self.W, msh, self.load)
        self._build_forms()
        self._build_linear_solver()
        pts = self.setup.probe_points()
        self.probe_names = list(pts)
        self.probe = PointProbe(msh, [pts[k] for k in self.probe_names])
        self.setup_time = time.perf_counter() - t0
        self.t = 0.0
        self._rate = None
        self.last_residual = 0.0
        self._jacobian_min = (1.0, np.full(2, np.nan))   # reference state: J = 1

    # ------------------------------------------------------------------ state
    def _collapse(self, i):
        V, dofs = self.W.sub(i).collapse()
        return V, np.asarray(dofs, dtype=np.int64).ravel()

    def _set_initial_state(self):
        th0 = math.radians(self.case.material["theta0"])
        self.w.x.array[self.theta_map] = th0
        if self.plane_stress:
            self.w.x.array[self._collapse(4)[1]] = 1.0
        self.w.x.scatter_forward()
        self.w_n.x.array[:] = self.w.x.array

    def split(self, w=None):
        parts = ufl.split(self.w if w is None else w)
        u, p, theta, phi = parts[:4]
        F33 = parts[4] if self.plane_stress else None
        return u, p, theta, phi, F33

    def kinematics(self, w=None):
        u, p, theta, phi, F33 = self.split(w)
        F = deformation_gradient(ufl.grad(u), F33)
        return u, p, theta, phi, F

    # ------------------------------------------------------------------ forms
    def _equilibrium_density(self, w):
        """Π density without the Maxwell branches (App. E as one variation)."""
        c = self.c
        u, p, theta, phi, F = self.kinematics(w)
        n, n0 = director(theta), director(c.theta0)
        e_R = -gradient3(ufl.grad(phi))
        terms = {
            "psi_eq": energy.psi_semisoft(F, n, n0, 1.0, c.mua_ratio, c.r, c.a0, c.ap, c.m),
            "psi_anis": energy.psi_anisotropic(F, n0, c.k1, c.k2),
            "psi_frank": energy.psi_frank(F, gradient3(ufl.grad(theta)), c.KF),
            "omega_elec": energy.omega_electric(F, n, e_R, c.eps_perp, c.eps_par),
        }
        return terms, energy.psi_volumetric_mixed(F, p, c.K)

    def g_vector(self, w=None):
        """g = (F11, F12, F21, F22, F33, θ), the arguments of the branch energies."""
        u, p, theta, phi, F = self.kinematics(w)
        return ufl.as_vector([F[0, 0], F[0, 1], F[1, 0], F[1, 1], F[2, 2], theta])

    def acceleration(self, u):
        """Newmark acceleration of the trial displacement (β, γ scheme)."""
        b = self.case.numerics["newmark_beta"]
        dt = self.dt
        return (u - self.u_n - dt * self.v_n) / (b * dt**2) - (1.0 - 2.0 * b) / (2.0 * b) * self.a_n

    def kelvin_voigt_stress(self, F):
        """P_kv = η0 J D F^{-T}, D = sym(Ḟ F^{-1}), Ḟ by backward difference (eq 53)."""
        u_old = self.u_n
        F_old = deformation_gradient(ufl.grad(u_old), None if not self.plane_stress else self.split(self.w_n)[4])
        L = (F - F_old) / self.dt * ufl.inv(F)
        D = ufl.sym(L)
        return self.c.eta0 * ufl.det(F) * D * ufl.inv(F).T, D

    def _build_forms(self):
        w, dx = self.w, self.dx
        v = ufl.TestFunction(self.W)
        dw = ufl.TrialFunction(self.W)
        terms, vol = self._equilibrium_density(w)
        Pi = sum(terms.values()) + vol
        R = ufl.derivative(Pi * dx, w, v)
        u, p, theta, phi, F = self.kinematics(w)
        dF = ufl.derivative(F, w, v)
        if self.case.numerics["inertia"] and self.case.material["density"] > 0:
            R += self.c.rho * ufl.inner(self.acceleration(u), ufl.split(v)[0]) * dx
        if self.case.material["eta0"] > 0:
            Pkv, _ = self.kelvin_voigt_stress(F)
            R += ufl.inner(Pkv, dF) * dx
        if self.case.material["rotational_viscosity"] > 0:
            # γ1 θ̇ δθ: director rotational viscosity, a regularisation beyond the paper
            # that lets θ pass folds of the pointwise balance h(θ) = 0 in finite time.
            theta_n = self.split(self.w_n)[2]
            R += self.c.gamma_rot * (theta - theta_n) / self.dt * ufl.split(v)[2] * dx
        g = self.g_vector(w)
        dg_v = ufl.derivative(g, w, v)
        dg_w = ufl.derivative(g, w, dw)
        J = ufl.derivative(R, w, dw)
        R += ufl.inner(self.viscous.stress, dg_v) * dx
        J += ufl.inner(self.viscous.tangent * dg_w, dg_v) * dx
        opts = {"jit_options": self.jit}
        t0 = time.perf_counter()
        self.F_form = fem.form(R, **opts)
        self.J_form = fem.form(J, **opts)
        self.g_expr = self.qd.expression(g, self.jit)
        self.energy_expr = self._energy_expression(terms, F)
        self.compile_time = time.perf_counter() - t0

    def _energy_expression(self, terms, F):
        """Pointwise energy densities and the quadrature weight (one kernel)."""
        c = self.c
        vals = [terms[k] for k in ("psi_eq", "psi_anis", "psi_frank", "omega_elec")]
        vals.append(energy.psi_volumetric(F, c.K))
        vals.append(0.5 * c.rho * ufl.dot(self.v_n, self.v_n))
        _, D = self.kelvin_voigt_stress(F)
        vals.append(c.eta0 * ufl.det(F) * ufl.inner(D, D))
        vals.append(abs(ufl.JacobianDeterminant(self.msh)))
        self.energy_names = ["psi_eq", "psi_anis", "psi_frank", "omega_elec", "psi_vol",
                             "kinetic", "dissipation_kv"]
        _, wts = basix.make_quadrature(self.msh.basix_cell(), self.qd.degree)
        self._qweights = np.tile(wts, len(self.qd.cells))
        return self.qd.expression(ufl.as_vector(vals), self.jit)

    def _build_linear_solver(self):
        self.A = fem_petsc.create_matrix(self.J_form)
        self.b = fem_petsc.create_vector(self.F_form.function_spaces)
        self.ksp = PETSc.KSP().create(self.comm)
        self.ksp.setOperators(self.A)
        self.ksp.setType("preonly")
        pc = self.ksp.getPC()
        pc.setType("lu")
        pc.setFactorSolverType("mumps")
        self.dw = self.A.createVecRight()

    # ------------------------------------------------------------------ Newton
    def update_constitutive(self):
        """Evaluate g at the points and advance the Maxwell branches to it."""
        self.viscous.set_g(self.qd.evaluate(self.g_expr))
        self.viscous.update(float(self.dt.value))

    def assemble_residual(self):
        b = self.b
        with b.localForm() as bl:
            bl.set(0.0)
        fem_petsc.assemble_vector(b, self.F_form)
        fem_petsc.apply_lifting(b, [self.J_form], [self.bcs], x0=[self.w.x.petsc_vec], alpha=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(b, self.bcs, self.w.x.petsc_vec, -1.0)
        return b

    def _constitutive_ok(self):
        """Update the branches at the current iterate; False (on every rank) if any point failed."""
        message = ""
        try:
            self.update_constitutive()
        except LocalUpdateError as exc:
            message = str(exc)
        messages = [m for m in self.comm.allgather(message) if m]   # all ranks decide together
        self.last_local_failure = messages[0] if messages else ""
        return not messages

    def newton(self, max_backtracks=4):
        """Solve the current step; returns (iterations, residual norms).

        An iterate at which the pointwise branch update fails or the residual is
        not finite is pulled back toward the previous one (halving the
        increment, up to `max_backtracks` times) before the step is given up.
        """
        num = self.case.numerics
        x = self.w.x.petsc_vec
        fem_petsc.set_bc(x, self.bcs)
        self.w.x.scatter_forward()
        if not self._constitutive_ok():
            raise NewtonFailure(self.last_local_failure)
        norms = []
        for it in range(num["newton_max_it"] + 1):
            rnorm = self.assemble_residual().norm()
            norms.append(rnorm)
            if not math.isfinite(rnorm):
                raise NewtonFailure("residual is not finite")
            if rnorm <= num["newton_atol"] or (it > 0 and rnorm <= num["newton_rtol"] * norms[0]):
                return it, norms
            # quadratic convergence that stalls near round-off, or at a near-singular
            # tangent (bifurcation) below the stall tolerance: accept, the final
            # residual is recorded with the step
            if it > 1 and rnorm >= 0.1 * norms[-2] and (
                    rnorm <= 1e3 * num["newton_atol"] or rnorm <= num["newton_stall_tol"]):
                return it, norms
            if it == num["newton_max_it"]:
                break
            # no halving of |R| over three iterations: this step will not converge,
            # a shorter one is cheaper than the remaining iterations
            if it >= 4 and rnorm > 0.5 * norms[-4]:
                raise NewtonFailure(f"Newton stagnated (|R| = {rnorm:.3e} after {it} iterations)")
            self.viscous.assemble_tangent()
            self.A.zeroEntries()
            fem_petsc.assemble_matrix(self.A, self.J_form, bcs=self.bcs)
            self.A.assemble()
            self.ksp.solve(self.b, self.dw)
            if self.ksp.getConvergedReason() < 0:
                raise NewtonFailure("linear solver failed")
            alpha = 1.0
            x.axpy(-alpha, self.dw)
            self.w.x.scatter_forward()
            for _ in range(max_backtracks):
                if self._constitutive_ok():
                    break
                alpha *= 0.5
                x.axpy(alpha, self.dw)        # back to x_old - alpha dw
                self.w.x.scatter_forward()
            else:
                if not self._constitutive_ok():
                    raise NewtonFailure(self.last_local_failure)
        raise NewtonFailure(f"no convergence in {num['newton_max_it']} iterations (|R| = {norms[-1]:.3e})")

    # ------------------------------------------------------------------ steps
    def _commit(self, dt):
        num = self.case.numerics
        u_new = self.w.x.array[self.u_map]
        if num["inertia"]:
            b, g = num["newmark_beta"], num["newmark_gamma"]
            a_new = ((u_new - self.u_n.x.array - dt * self.v_n.x.array) / (b * dt**2)
                     - (1.0 - 2.0 * b) / (2.0 * b) * self.a_n.x.array)
            self.v_n.x.array[:] += dt * ((1.0 - g) * self.a_n.x.array + g * a_new)
            self.a_n.x.array[:] = a_new
        else:
            self.v_n.x.array[:] = (u_new - self.u_n.x.array) / dt
        self.u_n.x.array[:] = u_new
        self._rate = (self.w.x.array - self.w_n.x.array) / dt
        self.w_n.x.array[:] = self.w.x.array
        self.viscous.commit()
        self._jacobian_min = self._locate_min_jacobian()

    def save_state(self) -> dict:
        """A copy of everything a step changes (fields, Newmark vectors, branches, load)."""
        return {"t": self.t, "dt": float(self.dt.value), "w": self.w.x.array.copy(),
                "w_n": self.w_n.x.array.copy(), "u_n": self.u_n.x.array.copy(),
                "v_n": self.v_n.x.array.copy(), "a_n": self.a_n.x.array.copy(),
                "rate": None if self._rate is None else self._rate.copy(),
                "residual": self.last_residual, "jacobian_min": self._jacobian_min,
                "viscous": self.viscous.save_state()}

    def restore_state(self, state: dict):
        """Return to a state from `save_state` (boundary data follow its load)."""
        self.t = state["t"]
        self.dt.value = state["dt"]
        for name in ("w", "w_n", "u_n", "v_n", "a_n"):
            f = getattr(self, name)
            f.x.array[:] = state[name]
        self.w.x.scatter_forward()
        self._rate = None if state["rate"] is None else state["rate"].copy()
        self.last_residual = state["residual"]
        self._jacobian_min = state["jacobian_min"]
        self.viscous.restore_state(state["viscous"])
        self.load.value = self.setup.load_value(self.t)
        self.setup.on_load(self, self.t)

    def _rollback(self):
        self.w.x.array[:] = self.w_n.x.array
        self.viscous.rollback()

    def _predict(self, dt):
        """Linear extrapolation of the last step: Newton starts O(Δt²) off."""
        if self._rate is not None:
            self.w.x.array[:] = self.w_n.x.array + dt * self._rate
            self.w.x.scatter_forward()

    def try_step(self, dt):
        """One load step of size dt [s]; on failure the state is restored and None returned."""
        self.dt.value = dt
        self.load.value = self.setup.load_value(self.t + dt)
        self.setup.on_load(self, self.t + dt)
        self._predict(dt)
        try:
            its, norms = self.newton()
        except NewtonFailure as exc:
            self._rollback()
            self.last_failure = str(exc)
            return None
        self.last_residual = norms[-1]
        self._commit(dt)
        self.t += dt
        return its

    # ------------------------------------------------------------------ output
    def integrals(self):
        """Energies [J/m] and dissipation powers [W/m] per unit thickness."""
        vals = self.qd.evaluate(self.energy_expr)
        wq = self._qweights * vals[:, -1]
        out = {k: float(np.dot(wq, vals[:, i])) for i, k in enumerate(self.energy_names)}
        out["psi_neq"] = float(np.dot(wq, self.qd.read(self.viscous.psi, ())))
        out["dissipation_neq"] = float(np.dot(wq, self.qd.read(self.viscous.dissipation, ())))
        out = {k: self.comm.allreduce(v, op=MPI.SUM) for k, v in out.items()}
        s = self.scales
        e_scale = s.stress * s.length**2
        return {k: v * (e_scale / s.time if k.startswith("dissipation") else e_scale)
                for k, v in out.items()}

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
        return self._jacobian_min

    def _locate_min_jacobian(self):
        """Global (min J, cell centre) from the branch arguments g of the converged iterate."""
        g = self.viscous.g
        J = (g[:, 0] * g[:, 3] - g[:, 1] * g[:, 2]) * g[:, 4]
        local = (math.inf, np.full(2, np.nan))
        if J.size:
            i = int(np.argmin(J))
            cell = self.qd.cells[i // len(self.qd.points)]
            local = (float(J[i]), compute_midpoints(self.msh, self.msh.topology.dim,
                                                    np.array([cell], dtype=np.int32))[0, :2])
        return min(self.comm.allgather(local), key=lambda item: item[0])

    def displacement(self, w=None):
        """u of the state (or of another Function `w` on the mixed space) on its own space."""
        u = fem.Function(self.Vu)
        u.x.array[:] = (self.w if w is None else w).x.array[self.u_map]
        return u

    def director_angle(self):
        th = fem.Function(self.V1)
        th.x.array[:] = self.w.x.array[self.theta_map]
        return th

    def probes(self):
        """λ1 = F11 at (Lx/2, Ly/2), θ [deg] at (Lx/2, 3Ly/4)."""
        th = self.director_angle()
        theta = self.probe.values(th)[self.probe_names.index("theta"), 0]
        return {"lambda1": float(self.probe_gradient("lambda1")[0, 0]), "theta": math.degrees(float(theta))}

    def probe_gradient(self, name):
        """In-plane F = I + Grad u (2x2) at a named probe point (central differences)."""
        u = self.displacement()
        i = self.probe_names.index(name)
        gx, gy = self.probe.gradient(u, 0, i), self.probe.gradient(u, 1, i)
        return np.eye(2) + np.stack([gx, gy], axis=1)

    def probe_displacements(self, names):
        """Nondimensional u (len(names), 2) at named probe points."""
        vals = self.probe.values(self.displacement())
        return np.array([vals[self.probe_names.index(n)] for n in names])

    def displacement_at(self, points, w=None):
        """Nondimensional u at arbitrary points (N, 2), of the state or of `w`."""
        key = np.asarray(points, dtype=float).tobytes()
        if getattr(self, "_extra_probe_key", None) != key:
            self._extra_probe = PointProbe(self.msh, points)
            self._extra_probe_key = key
        return self._extra_probe.values(self.displacement(w))
