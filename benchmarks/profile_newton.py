"""Profile of one Newton iteration: where the time of a load step goes.

Runs a case for a number of load steps in this process and times, per Newton
iteration, the parts of the solve: the pointwise update of the Maxwell
branches (g at the points, local backward-Euler Newton, tangent kernel),
residual assembly, condensation of the branch tangent, matrix assembly, and
the MUMPS factorisation + solve. The floor it prints is one matrix assembly
plus one factorisation + solve: what a Newton iteration with a new Jacobian on
this mesh costs (a chord step, numerics.newton_chord_ratio, costs a residual, a
branch update and a back-substitution).

    python benchmarks/profile_newton.py config/cases/buckling-published.yaml --steps 20 \
        --set loading.phi_max=3000 loading.steps=100
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import dolfinx_solver  # noqa: F401
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI

from lce_core.cli import _parse_set
from lce_core.params.case import load_case


def _timed(obj, name, bucket, totals):
    fn = getattr(obj, name)

    def wrapper(*a, **k):
        t0 = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            totals[bucket] += time.perf_counter() - t0

    setattr(obj, name, wrapper)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("--steps", type=int, default=20, help="load steps to profile (after one warm-up step)")
    ap.add_argument("--set", nargs="*", default=[], metavar="SECTION.KEY=VALUE")
    ap.add_argument(
        "--assess",
        choices=("inertia", "eigen"),
        help="also time one stability assessment of the last state (quasi-static tangent, factorisation)",
    )
    args = ap.parse_args(argv)
    from lce_core.solve.solver import LCESolver

    sets = _parse_set(args.set)
    sets.setdefault("numerics.stability", "off")
    case = load_case(args.case, sets)
    solver = LCESolver(case, comm=MPI.COMM_WORLD)
    dt = case.duration / case.loading["steps"]
    solver.try_step(dt)  # warm-up: first factorisation, caches
    totals = defaultdict(float)
    vb, nw = solver.viscous, solver.newton
    _timed(nw, "update_pointwise", "pointwise update (all of it)", totals)
    _timed(vb, "set_g", "  g at the points", totals)
    _timed(vb, "update", "  branch update (local Newton per row)", totals)
    _timed(vb, "assemble_tangent", "branch tangent (condensed per row)", totals)
    _timed(nw, "before_jacobian", "before the Jacobian (branch tangent and its copy)", totals)
    _timed(nw, "assemble_residual", "residual assembly", totals)
    ksp = nw.snes.getKSP()
    iters = jacobians = steps = 0
    wall = 0.0
    for _ in range(args.steps):
        t0 = time.perf_counter()
        its = solver.try_step(dt)
        wall += time.perf_counter() - t0
        if its is None:
            print(f"step failed: {solver.last_failure}")
            break
        iters += its
        jacobians += sum(nw.fresh)
        steps += 1
    # matrix assembly and factorisation + solve in isolation, at the last state
    A, n_rep = nw.A, 5
    b = nw.assemble_residual().copy()
    y = b.duplicate()
    t_mat = t_all = 0.0
    for _ in range(n_rep):
        t0 = time.perf_counter()
        A.zeroEntries()
        fem_petsc.assemble_matrix(A, solver.forms.jacobian, bcs=solver.bcs)
        A.assemble()
        t1 = time.perf_counter()
        ksp.solve(b, y)  # new values: numeric factorisation (symbolic reused)
        t2 = time.perf_counter()
        t_mat += (t1 - t0) / n_rep
        t_all += (t2 - t1) / n_rep
    t_fact = t_all
    per_it = wall / max(iters, 1)
    floor = t_mat + t_fact
    print(
        f"{case.case} ({case.preset}) {solver.dofs} dofs, {solver.qd.npoints} points, "
        f"{vb.nb} branches, {MPI.COMM_WORLD.size} rank(s)"
    )
    print(
        f"{steps} steps, {iters} Newton iterations ({jacobians} with a new Jacobian, the rest chord "
        f"steps), {wall:.2f} s: {per_it * 1e3:.1f} ms per iteration, {wall / max(steps, 1) * 1e3:.1f} ms per step"
    )
    print(f"  {'part':44s} {'ms/iteration':>12s}")
    for k, v in sorted(totals.items(), key=lambda kv: -kv[1]):
        print(f"  {k:44s} {v / max(iters, 1) * 1e3:12.1f}")
    print(f"  {'matrix assembly':44s} {t_mat * 1e3:12.1f}")
    print(f"  {'MUMPS factorisation + solve':44s} {t_fact * 1e3:12.1f}")
    print(f"floor (assembly + factorisation): {floor * 1e3:.1f} ms; one iteration = {per_it / floor:.2f} x floor")
    print(
        f"one step = {wall / max(steps, 1) / floor:.2f} x floor "
        f"({iters / max(steps, 1):.2f} iterations, {jacobians / max(steps, 1):.2f} Jacobians per step)"
    )
    if args.assess:
        profile_assessment(solver, args.assess, dt, n_rep)


def profile_assessment(solver, mode, dt, n_rep):
    """Parts of one stability assessment (lce_core.stability) at the solver's state."""
    from lce_core.stability.analysis import StabilityAnalysis

    analysis = StabilityAnalysis(solver, mode, solver.case.numerics["stability_eigenvalues"], dt)
    parts = defaultdict(float)
    _timed(solver.viscous, "update", "branches re-condensed over Δt", parts)
    _timed(solver.viscous, "assemble_tangent", "branch tangent", parts)
    _timed(solver, "assemble_quasi_static_tangent", "quasi-static tangent (all of it)", parts)
    _timed(analysis, "quasi_static_tangent", "tangent + symmetric part", parts)
    _timed(analysis, "assess", "assessment (all of it)", parts)
    _timed(analysis, "_eigen", "eigenpairs (factorisation + SLEPc)", parts)
    _timed(analysis, "_inertia", "inertia (factorisation)", parts)
    analysis.assess()  # first factorisation: symbolic analysis
    parts.clear()
    for _ in range(n_rep):
        a = analysis.assess()
    if a.vectors:  # the monitor labels every recorded eigenvector of a step
        t0 = time.perf_counter()
        for v in a.vectors:
            analysis.classify(v)
        parts[f"classification of the {len(a.vectors)} eigenvectors"] = (time.perf_counter() - t0) * n_rep
    print(f"stability assessment ({mode}), ms per assessment:")
    for k, v in sorted(parts.items(), key=lambda kv: -kv[1]):
        print(f"  {k:44s} {v / n_rep * 1e3:12.1f}")


if __name__ == "__main__":
    main()
