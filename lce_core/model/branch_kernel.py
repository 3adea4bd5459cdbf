"""The compiled kernel of the Maxwell branches (branches.c), bound through cffi.

The C interface is written once, in branches.h: branches.c includes it, so
the compiler rejects a definition that departs from it, and this module hands
the same text to cffi's cdef (ABI mode: the library is the one `native.build`
compiles and caches, loaded with `ffi.dlopen`), so every call is checked
against the C prototypes (argument count and types) instead of a hand-kept
list. Arrays pass as `double[]` views of their buffers (`_doubles`), which
first checks what C cannot: dtype, layout and size.

Rows are (branch, point) pairs, branch-major: row b·npts + p. The branch
energy ψ̂(Fe, θ) (eq 59 per unit modulus, `MaterialModel.branch_energy`) is
written in branches.c in closed form with its gradient and Hessian in
x = (Fe entries, θ); everything else is the chain rule through Fe = F Fv^{-1}
on the five block entries:

    δFe = δF Fv^{-1}        (δF along g)
    δFe = -Fe δFv Fv^{-1}   (δFv),   δ(Fv^{-1}) = -Fv^{-1} δFv Fv^{-1}
    M̂ = Feᵀ P̂e,  δM̂ = δFeᵀ P̂e + Feᵀ δP̂e,  δP̂e = ∂²ψ̂/∂Fe² : δFe (+ ∂²ψ̂/∂Fe∂θ δθ)

One C call advances every row by its own Newton iteration and sums the
branches' stress, energy and dissipation per point; a second one condenses
the tangent. The cross-linking director n0 = n(θ0) takes θ0 from the
constants, plus, with a director imperfection, the texture δθ0 at each point
(`dtheta0`, the values the equilibrium branch sees there); None passes NULL,
θ0 uniform. The scheme is stated in `lce_core.fem.branches`, which keeps the
branch state at the quadrature points and calls this kernel.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import cffi
import numpy as np

from lce_core.model import native

NG = 6  # g = (F11, F12, F21, F22, F33, θ)
NV = 5  # block entries of F, Fe, Fv: (1,1), (1,2), (2,1), (2,2), (3,3)
NE = 1 + NG + NG * NG  # a row of `energy`: ψ̂, ∇ψ̂, ∇²ψ̂
LOCAL_TOL, LOCAL_MAX_IT = 1e-12, 40  # per row: max |R| of the backward-Euler problem

SOURCE = Path(__file__).with_name("branches.c")
HEADER = SOURCE.with_suffix(".h")

# attribute of the material constants -> its index in k[] (the enum of branches.h)
CONSTANTS = {"theta0": "K_THETA0", "mua_ratio": "K_MUA", "r": "K_R", "a0": "K_A0", "ap": "K_AP", "m": "K_M"}


@functools.cache
def binding():
    """(ffi, lib): the declarations of branches.h and the library built from branches.c."""
    ffi = cffi.FFI()
    ffi.cdef(HEADER.read_text())
    lib = ffi.dlopen(str(native.build(SOURCE)))
    if sorted(getattr(lib, e) for e in CONSTANTS.values()) != list(range(lib.NK)):
        raise RuntimeError(f"{HEADER.name}: k[] has {lib.NK} slots, the binding fills {sorted(CONSTANTS.values())}")
    return ffi, lib


def _doubles(ffi, name: str, a, size: int, writable: bool = False):
    """`a` as the double* of a C argument: a C-contiguous, aligned float64 array of `size` values.

    C reads and writes the buffer in place, so nothing is converted here: a
    copy would hide an output from the caller.
    """
    if not isinstance(a, np.ndarray):
        raise TypeError(f"branch kernel argument {name}: a numpy array is needed, not {type(a).__name__}")
    if a.dtype != np.float64 or not (a.flags.c_contiguous and a.flags.aligned):
        raise TypeError(
            f"branch kernel argument {name}: a C-contiguous, aligned float64 array is needed, "
            f"got dtype {a.dtype} (C-contiguous: {a.flags.c_contiguous}, aligned: {a.flags.aligned})"
        )
    if a.size != size:
        raise ValueError(f"branch kernel argument {name}: {size} values expected, got {a.size} (shape {a.shape})")
    if writable and not a.flags.writeable:
        raise ValueError(f"branch kernel argument {name}: the kernel writes into it, but it is read-only")
    return ffi.from_buffer("double[]", a, require_writable=writable)


@dataclass(frozen=True)
class Update:
    """What `BranchKernel.update` returns. Unless `failed` is 0 only the counts are meaningful."""

    Fv: np.ndarray  # (nb, npts, NV): the solution of every row
    S: np.ndarray  # (npts, NG): Σ over branches of μ_b ∂ψ̂/∂g
    psi: np.ndarray  # (npts,): Σ μ_b ψ̂
    D: np.ndarray  # (npts,): Σ μ_b M̂:Lv, the dissipation
    failed: int  # rows that did not converge
    evaluations: int  # residual evaluations over all rows
    iterations: int  # the most Newton iterations of any row
    residual: float  # max |R| over the failed rows


class BranchKernel:
    """The update and condensed tangent of all Maxwell branches at a batch of points.

    `consts` holds the material constants (attributes named as the keys of
    `CONSTANTS`, each with a `.value`); they are read at every call, so a
    changed constant takes effect without a new kernel. Per branch b the calls
    take μ_b/μ0 (`mu`) and c_b = Δt/τ_b (`c`).
    """

    def __init__(self, consts):
        self.source = consts
        self.ffi, self.lib = binding()

    def constants(self) -> np.ndarray:
        k = np.empty(self.lib.NK)
        for name, index in CONSTANTS.items():
            k[getattr(self.lib, index)] = float(getattr(self.source, name).value)
        return k

    def _texture(self, dtheta0, size: int):
        """δθ0 per point as the kernel's dth0: NULL for None (θ0 uniform)."""
        return self.ffi.NULL if dtheta0 is None else _doubles(self.ffi, "dtheta0", dtheta0, size)

    def energy(self, x, dtheta0=None) -> np.ndarray:
        """(ψ̂, ∇ψ̂ (6), ∇²ψ̂ (36)) per row of x = (Fe11, Fe12, Fe21, Fe22, Fe33, θ), (rows, 43);
        `dtheta0`: the texture δθ0 per row (θ0 = constant + δθ0), None: none."""
        x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1, NG)
        rows = x.shape[0]
        out = np.empty((rows, NE))
        d = functools.partial(_doubles, self.ffi)
        self.lib.branch_energy(
            rows, d("k", self.constants(), self.lib.NK), self._texture(dtheta0, rows), d("x", x, rows * NG),
            d("out", out, rows * NE, True),
        )  # fmt: skip
        return out

    def update(
        self, mu, c, inv_dt, g, g_last, dFv_dg, Fv_n, Fv, tol=LOCAL_TOL, max_it=LOCAL_MAX_IT, dtheta0=None
    ) -> Update:
        """Backward Euler of every (branch, point) row over one step, to the state g (npts, NG).

        Fv (nb, npts, NV) is the start, moved first by the predictor
        dFv_dg (g - g_last) (dFv_dg (nb, npts, NV, NG), from the last `tangent`);
        Fv_n is the state at the start of the step; `dtheta0` (npts) the texture
        of the cross-linking director, None: none. The inputs are left as
        they are: the solution is a new array.
        """
        nb, npts = len(mu), len(g)
        rows = nb * npts
        fv = np.array(Fv, dtype=np.float64, order="C", copy=True)
        S, psi, D, stats = np.empty((npts, NG)), np.empty(npts), np.empty(npts), np.empty(3)
        d = functools.partial(_doubles, self.ffi)
        failed = self.lib.branch_update(
            npts, nb, d("k", self.constants(), self.lib.NK), self._texture(dtheta0, npts), d("c", c, nb),
            d("mu", mu, nb), float(inv_dt),
            d("g", g, npts * NG), d("g_last", g_last, npts * NG), d("dFv_dg", dFv_dg, rows * NV * NG),
            d("Fv_n", Fv_n, rows * NV), d("Fv", fv, rows * NV, True), float(tol), int(max_it),
            d("S", S, npts * NG, True), d("psi", psi, npts, True), d("D", D, npts, True), d("stats", stats, 3, True),
        )  # fmt: skip
        return Update(fv, S, psi, D, int(failed), int(stats[0]), int(stats[1]), float(stats[2]))

    def tangent(self, mu, c, g, Fv_n, Fv, dtheta0=None):
        """(dFv/dg (nb, npts, NV, NG), A (npts, NG, NG)) at the state of an update to g.

        dFv/dg = -(∂R/∂Fv)^{-1} ∂R/∂g is the next update's predictor and
        A = Σ_b ∂S/∂g + ∂S/∂Fv dFv/dg; a singular ∂R/∂Fv leaves NaN in A.
        `dtheta0` as in `update`.
        """
        nb, npts = len(mu), len(g)
        rows = nb * npts
        dFv_dg, A = np.empty((nb, npts, NV, NG)), np.empty((npts, NG, NG))
        d = functools.partial(_doubles, self.ffi)
        self.lib.branch_tangent(
            npts, nb, d("k", self.constants(), self.lib.NK), self._texture(dtheta0, npts), d("c", c, nb),
            d("mu", mu, nb), d("g", g, npts * NG),
            d("Fv_n", Fv_n, rows * NV), d("Fv", Fv, rows * NV), d("dFv_dg", dFv_dg, rows * NV * NG, True),
            d("A", A, npts * NG * NG, True),
        )  # fmt: skip
        return dFv_dg, A
