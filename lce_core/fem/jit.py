"""The one JIT policy of the project (FFCx kernels and lce_core's own C, compiled by gcc).

Every kernel is built for the host (-march=native) with gcc's fast-math
reassociation but IEEE NaN/inf semantics kept (-fno-finite-math-only: a NaN
from an invalid state must still reach the convergence checks). Measured on
buckling-published (one rank): the residual assembles in 9 ms instead of
17-25 ms at plain -O1 and the Jacobian in 24 ms instead of 41 ms, for the
same compile time (8-10 s cold); values move by a few ulp. The global forms
use `numerics.jit_opt` (default -O2; -O0 turns the host flags off too, for
debugging), pointwise kernels evaluated in every Newton iteration at least -O2.

Host-specific code must not be loaded on another processor, so the FFCx
cache lives in a subdirectory per processor model and feature set (a home
directory shared by unlike cluster nodes keeps one cache per node type).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from lce_core.model.native import cache_root, processor

HOST_FLAGS = ["-march=native", "-ffast-math", "-fno-finite-math-only"]


def cache_dir() -> Path:
    return cache_root() / "fenics" / f"host-{hashlib.sha256(processor().encode()).hexdigest()[:12]}"


def form_options(opt: str = "-O2") -> dict:
    """jit_options of the global forms and of expressions evaluated once per step."""
    flags = [opt] if opt == "-O0" else [opt, *HOST_FLAGS]
    return {"cffi_extra_compile_args": flags, "cffi_libraries": ["m"], "cache_dir": cache_dir()}


def hot_options(base: dict | None = None) -> dict:
    """jit_options of the pointwise kernels evaluated in every Newton iteration."""
    return dict(base or form_options(), cffi_extra_compile_args=["-O2", *HOST_FLAGS])
