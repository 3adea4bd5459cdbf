"""Newton's acceptance rules and the PETSc options a case file passes to SNES."""

import pytest
from petsc4py import PETSc

from lce_core.params.case import build_case
from lce_core.solve.newton import ConvergenceRules, Reason

RULES = ConvergenceRules(
    atol=1e-11,
    rtol=1e-9,
    stall_tol=1e-5,
    max_it=12,
    stall_ratio=0.1,
    roundoff_factor=1e3,
    stagnation_ratio=0.5,
    stagnation_window=3,
)


def verdict(norms):
    return RULES(len(norms) - 1, list(norms))[0]


def test_quadratic_convergence_is_accepted_at_the_absolute_or_relative_tolerance():
    assert verdict([1.0]) == 0
    assert verdict([1.0, 1e-2, 1e-4]) == 0
    assert verdict([1.0, 1e-2, 1e-4, 1e-8, 5e-12]) == Reason.CONVERGED_FNORM_ABS
    assert verdict([1e3, 1e-1, 1e-4, 5e-7]) == Reason.CONVERGED_FNORM_RELATIVE
    assert verdict([1e-12]) == Reason.CONVERGED_FNORM_ABS  # nothing to do


def test_a_stall_is_accepted_near_round_off_or_below_the_stall_tolerance_only():
    assert verdict([1.0, 1e-3, 1e-6, 5e-7]) == Reason.CONVERGED_ITS  # below stall_tol
    assert verdict([1.0, 1e-3, 1e-4, 6e-5]) == 0  # stalled, but far from converged
    assert verdict([1.0, 1e-3, 1e-4]) == 0  # still falling by 10 per iteration
    assert verdict([1e-6, 5e-7]) == 0  # two residuals do not make a stall
    assert verdict([1.0, 1e-2, 1e-6]) == 0  # below stall_tol but converging fast: go on


def test_stagnation_and_too_many_iterations_are_failures_with_a_reason():
    reason, message = RULES(4, [1.0, 0.9, 0.8, 0.7, 0.6])
    assert reason == Reason.DIVERGED_DTOL and "stagnated" in message
    assert verdict([1.0, 0.5, 0.2, 0.1, 0.04]) == 0  # halving: still worth going on
    norms = [1.0] + [0.1 ** (0.3 * k) for k in range(1, 13)]  # slow but steady
    reason, message = RULES(12, norms)
    assert reason == Reason.DIVERGED_MAX_IT and "12 iterations" in message
    assert verdict([1.0, float("nan")]) == Reason.DIVERGED_FUNCTION_NANORINF


@pytest.mark.slow
def test_petsc_options_of_the_case_file_reach_snes():
    from lce_core.solve.solver import LCESolver

    plain = {"case": "freedericksz", "preset": "published", "geometry": {"nx": 4, "ny": 2}}
    case = build_case(plain | {"numerics": {"petsc_options": {"snes_linesearch_type": "bt", "snes_max_it": 7}}})
    solver = LCESolver(case)
    snes = solver.newton.snes
    assert snes.getLineSearch().getType() == "bt"
    assert snes.getTolerances()[3] == 7
    # ... and to that solver only: after its first solve they leave the database
    assert solver.try_step(case.duration / case.loading["steps"]) is not None
    assert not PETSc.Options().hasName("lce_snes_max_it")
    assert LCESolver(build_case(plain)).newton.snes.getTolerances()[3] == 12


def test_petsc_options_must_be_a_mapping_of_values():
    from lce_core.params.case import ParameterError

    with pytest.raises(ParameterError, match="numerics.petsc_options"):
        build_case({"case": "freedericksz", "numerics": {"petsc_options": ["snes_monitor"]}})


def _mumps_lu(diagonal):
    """A preonly KSP with MUMPS LU that has solved diag(diagonal) x = 1 (its reason kept)."""
    A = PETSc.Mat().createAIJ([len(diagonal)] * 2, nnz=1, comm=PETSc.COMM_SELF)
    for i, v in enumerate(diagonal):
        A.setValue(i, i, v)
    A.assemble()
    ksp = PETSc.KSP().create(PETSc.COMM_SELF)
    ksp.setOperators(A)
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps")
    ksp.setErrorIfNotConverged(False)
    b, x = A.createVecs()
    b.set(1.0)
    ksp.solve(b, x)
    return ksp


def test_a_failed_factorisation_is_named_with_the_mumps_code():
    """A linear-solver failure says what MUMPS reported (here a zero pivot: singular)."""
    from types import SimpleNamespace

    from lce_core.solve import mumps
    from lce_core.solve.newton import NewtonSolver

    singular = _mumps_lu([1.0, 0.0, 2.0])
    assert singular.getConvergedReason() < 0
    message = " (MUMPS INFOG(1) = -10: numerically singular matrix)"
    assert mumps.factor_error(singular.getPC()) == message
    fake = SimpleNamespace(snes=SimpleNamespace(getKSP=lambda: singular))
    assert NewtonSolver._factor_error(fake) == message  # what a failed step reports
    regular = _mumps_lu([1.0, 3.0, 2.0])
    assert regular.getConvergedReason() > 0
    assert mumps.factor_error(regular.getPC()) == ""
    assert NewtonSolver._factor_error(SimpleNamespace(snes=SimpleNamespace(getKSP=lambda: regular))) == ""


def test_the_lu_ordering_and_scaling_controls_are_for_one_rank_only():
    """AMD ordering and column scaling on a serial factorisation; on more ranks MUMPS's
    automatic choices (the same controls ran short of workspace there)."""
    from types import SimpleNamespace

    from lce_core.solve import mumps

    assert mumps.lu_options(PETSc.COMM_SELF) == {7: 0, 8: 3}
    assert mumps.lu_options(SimpleNamespace(size=2)) == {}
    ksp = _mumps_lu([1.0, 3.0, 2.0])
    A, _ = ksp.getOperators()
    fresh = PETSc.KSP().create(PETSc.COMM_SELF)
    mumps.use_lu(fresh)
    mumps.set_lu_controls(fresh, A)
    factor = fresh.getPC().getFactorMatrix()
    assert (factor.getMumpsIcntl(7), factor.getMumpsIcntl(8)) == (0, 3)
    assert not PETSc.Options().hasName("mat_mumps_icntl_7")  # on the factor, not in the database
