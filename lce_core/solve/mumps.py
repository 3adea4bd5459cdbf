"""MUMPS, the direct solver of every factorisation in lce_core: one policy for its controls.

Two factorisations are made, each through a `preonly` KSP:

- LU of the consistent (non-symmetric) tangent at every Newton iteration that
  forms a Jacobian (`lce_core.solve.newton`);
- LDLᵀ of the symmetric part of the quasi-static tangent (PETSc's "cholesky"
  PC on a symmetric indefinite matrix), once per stability assessment: its
  inertia is the unstable count, and it is the shift-invert operator of the
  eigen solve (`lce_core.stability.analysis`).

Their ICNTL controls are defined here, each with the reason it is set, and
reach MUMPS differently: Newton's are set on its factor matrix (so that they
stay out of the PETSc options database, where they would reach every later
solver of the process, and a case file's mat_mumps_icntl_* still overrides
them); the stability analysis' go to the database under the KSP's own prefix.
`factor_error` turns a failed factorisation into MUMPS's INFOG(1) and its
remedy.
"""

from __future__ import annotations

from petsc4py import PETSc

# Newton's LU (controls of a serial factorisation only, see `lu_options`).
LU_ICNTL = {
    7: 0,  # AMD ordering: the automatic choice factorises the bilayer tangents (mixed P2/P1 pattern) slower
    8: 3,  # column scaling: no scaling is as fast, but fails on a three-field patch, K = 1e4 μ0, triangles
}

# The stability analysis' LDLᵀ of the saddle-point tangent (on every rank).
LDLT_ICNTL = {
    13: 1,  # no ScaLAPACK root: MUMPS reports the inertia of the whole factor, not of its non-root part
    24: 1,  # null-pivot detection: a critical state is singular
    7: 0,  # AMD ordering: faster than the automatic choice on the bilayers (as for the LU)
    8: 1,  # diagonal scaling: likewise, with AMD
    14: 100,  # twice the estimated workspace: delayed pivots of the saddle point (INFOG(1) = -9 at the default 20 %)
}

# INFOG(1) codes of a factorisation that ran short of workspace: the remedy is a larger ICNTL(14)
WORKSPACE_ERRORS = (-8, -9, -11, -12, -13, -14)


def lu_options(comm) -> dict:
    """ICNTL of Newton's LU on `comm` (an mpi4py or PETSc communicator).

    None on more than one rank: there the same ordering and scaling left
    three-field bending-published short of factor workspace (INFOG(1) = -9,
    even at ICNTL(14) = 100), so a distributed factorisation keeps MUMPS's
    automatic choices.
    """
    return dict(LU_ICNTL) if comm.size == 1 else {}


def ldlt_options(comm) -> dict:
    """ICNTL of the stability analysis' LDLᵀ on `comm`: the same on any number of ranks.

    The workspace relaxation ICNTL(14) = 100 is what three-field
    bending-published needs: its first assessment failed with INFOG(1) = -9
    at MUMPS's default of 20 %, the saddle point's delayed pivots exceeding
    the estimate."""
    return dict(LDLT_ICNTL)


def use_lu(ksp):
    """Make `ksp` one MUMPS LU solve (preonly)."""
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps")


def set_lu_controls(ksp, A):
    """`lu_options` on the factor of `ksp` with operator A, when its PC is (still, after
    setFromOptions) MUMPS LU. They are set on the factor itself, not in the options
    database; options given as mat_mumps_icntl_* still override them, being read at
    the factorisation."""
    pc = ksp.getPC()
    if pc.getType() != "lu" or pc.getFactorSolverType() != "mumps":
        return
    icntl = lu_options(ksp.getComm())
    if not icntl:
        return
    ksp.setOperators(A)
    pc.setFactorSetUpSolverType()
    factor = pc.getFactorMatrix()
    for key, value in icntl.items():
        factor.setMumpsIcntl(key, value)


def use_ldlt(ksp, prefix: str):
    """Make `ksp` one MUMPS LDLᵀ solve (preonly, "cholesky" PC) with `ldlt_options`, which
    go to the options database under `prefix` (the KSP's own, so no other solver reads them)."""
    ksp.setOptionsPrefix(prefix)
    ksp.setType("preonly")
    pc = ksp.getPC()
    pc.setType("cholesky")
    pc.setFactorSolverType("mumps")
    opts = PETSc.Options()
    for key, value in ldlt_options(ksp.getComm()).items():
        opts[f"{prefix}mat_mumps_icntl_{key}"] = value
    ksp.setFromOptions()


def factor_error(pc) -> str:
    """` (MUMPS INFOG(1) = …: remedy)` when `pc` is a MUMPS factorisation that failed, else ''.

    -8, -9, -11, -12, -13 and -14 are MUMPS running short of workspace, for
    which the remedy is a larger relaxation ICNTL(14); -10 a singular matrix."""
    if pc.getType() not in ("lu", "cholesky") or pc.getFactorSolverType() != "mumps":
        return ""
    try:
        info = int(pc.getFactorMatrix().getMumpsInfog(1))
    except PETSc.Error:
        return ""
    if info >= 0:
        return ""
    if info in WORKSPACE_ERRORS:
        hint = "factor workspace too small: raise its relaxation, e.g. numerics.petsc_options {mat_mumps_icntl_14: 400}"
    elif info == -10:
        hint = "numerically singular matrix"
    else:
        hint = "see the MUMPS manual"
    return f" (MUMPS INFOG(1) = {info}: {hint})"
