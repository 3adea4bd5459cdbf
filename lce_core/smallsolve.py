"""Batched solves of the small dense systems of the pointwise branch problems.

Every Newton iteration solves one 5×5 system per (branch, point) row, up to
10⁵ of them: the local backward-Euler update (one right-hand side) and the
condensation of the branch tangent (six). numpy's batched `linalg.solve`
calls LAPACK once per row, 0.3-1 µs each; the loop below, compiled once per
machine by the C compiler that FFCx uses as well ($CC, else `cc`), does the
same Gaussian elimination with partial pivoting for all rows in one call,
about three times faster (measured on 45 000 rows of the buckling mesh). A
singular row (a zero pivot) gives non-finite values in that row, where
LAPACK would raise; the callers check finiteness.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shlex
import subprocess
import tempfile
from pathlib import Path

import numpy as np

_SOURCE = r"""
#include <math.h>

/* A (rows, n, n) and B (rows, n, m), row-major; B <- A^{-1} B row by row.
   A is overwritten by its LU factors. n <= 16. */
void solve_batch(long rows, int n, int m, double *A, double *B)
{
    for (long r = 0; r < rows; ++r) {
        double *a = A + r * n * n, *b = B + r * n * m;
        for (int k = 0; k < n; ++k) {
            int p = k;
            double big = fabs(a[k * n + k]);
            for (int i = k + 1; i < n; ++i)
                if (fabs(a[i * n + k]) > big) { big = fabs(a[i * n + k]); p = i; }
            if (p != k) {
                for (int j = 0; j < n; ++j) { double t = a[k*n+j]; a[k*n+j] = a[p*n+j]; a[p*n+j] = t; }
                for (int j = 0; j < m; ++j) { double t = b[k*m+j]; b[k*m+j] = b[p*m+j]; b[p*m+j] = t; }
            }
            double inv = 1.0 / a[k * n + k];
            for (int i = k + 1; i < n; ++i) {
                double f = a[i * n + k] * inv;
                if (f == 0.0) continue;
                for (int j = k + 1; j < n; ++j) a[i * n + j] -= f * a[k * n + j];
                for (int j = 0; j < m; ++j) b[i * m + j] -= f * b[k * m + j];
            }
        }
        for (int k = n - 1; k >= 0; --k) {
            double inv = 1.0 / a[k * n + k];
            for (int j = 0; j < m; ++j) {
                double s = b[k * m + j];
                for (int i = k + 1; i < n; ++i) s -= a[k * n + i] * b[i * m + j];
                b[k * m + j] = s * inv;
            }
        }
    }
}
"""

FLAGS = ["-O2", "-shared", "-fPIC"]  # portable: the cache may be shared by unlike machines
_lib = None


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "lce_core"


def load():
    """The compiled loop, built on first use (atomic: concurrent ranks cannot see half a file).

    Called when the branches are set up, so a missing compiler is reported
    there, on every rank, before any collective operation."""
    global _lib
    if _lib is not None:
        return _lib
    key = hashlib.sha256(" ".join([_SOURCE, *FLAGS, platform.machine()]).encode()).hexdigest()[:16]
    cache = _cache_dir()
    so = cache / f"smallsolve-{key}.so"
    if not so.exists():
        cache.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=cache) as tmp:
            src, out = Path(tmp) / "smallsolve.c", Path(tmp) / "smallsolve.so"
            src.write_text(_SOURCE)
            cc = os.environ.get("CC") or "cc"
            try:
                cmd = [*shlex.split(cc), *FLAGS, str(src), "-o", str(out), "-lm"]
                subprocess.run(cmd, check=True, capture_output=True, text=True)
            except (OSError, subprocess.CalledProcessError) as exc:
                detail = getattr(exc, "stderr", "") or str(exc)
                raise RuntimeError(f"compiling the batched solver with {cc!r} failed: {detail.strip()}") from exc
            os.replace(out, so)
    lib = ctypes.CDLL(str(so))
    dptr = ctypes.POINTER(ctypes.c_double)
    lib.solve_batch.argtypes = [ctypes.c_long, ctypes.c_int, ctypes.c_int, dptr, dptr]
    lib.solve_batch.restype = None
    _lib = lib
    return lib


def solve(A, B):
    """X with A[r] X[r] = B[r] for every row r: A (rows, n, n), B (rows, n) or (rows, n, m).

    Same result as `np.linalg.solve` (to round-off); A and B are not modified.
    """
    A = np.array(A, dtype=np.float64, order="C", copy=True)
    vector = np.ndim(B) == A.ndim - 1
    X = np.array(B, dtype=np.float64, order="C", copy=True)
    if vector:
        X = X[..., None]
    rows, n = A.shape[0], A.shape[1]
    if A.shape != (rows, n, n) or X.ndim != 3 or X.shape[:2] != (rows, n):
        raise ValueError(f"solve: shapes {A.shape} and {np.shape(B)} do not form batched n×n systems")
    if n > 16:
        raise ValueError(f"solve: systems up to 16×16, got {n}×{n}")
    if rows:
        dptr = ctypes.POINTER(ctypes.c_double)
        load().solve_batch(rows, n, X.shape[2], A.ctypes.data_as(dptr), X.ctypes.data_as(dptr))
    return X[..., 0] if vector else X
