"""The one JIT policy of the project (FFCx kernels compiled by gcc).

Large forms (the residual and tangent of the mixed problem) are compiled at
`numerics.jit_opt` (default -O1: measured ~3x faster to compile than dolfinx's
-O2, with the same assembly speed). Small pointwise kernels that run ~10^4
times per simulation (branch updates, material points) are compiled at
-O2 -march=native, which evaluates them 2x faster for a few seconds more,
and with gcc's fast-math reassociation but IEEE NaN/inf semantics kept
(-fno-finite-math-only: a NaN from an invalid state must still reach the
convergence checks): the branch kernel then runs about 20 % faster and its
values move by a few ulp (measured 5e-15 on the buckling mesh).
"""

from __future__ import annotations

HOT_FLAGS = ["-O2", "-march=native", "-ffast-math", "-fno-finite-math-only"]


def form_options(opt: str = "-O1") -> dict:
    """jit_options of the global forms and of expressions evaluated once per step."""
    return {"cffi_extra_compile_args": [opt], "cffi_libraries": ["m"]}


def hot_options(base: dict | None = None) -> dict:
    """jit_options of the pointwise kernels evaluated in every Newton iteration."""
    return dict(base or form_options(), cffi_extra_compile_args=list(HOT_FLAGS))
