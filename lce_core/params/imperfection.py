"""What the entries of a case's `imperfection:` list mean: their shapes φ(x), numpy only.

An entry {kind, shape, k, amplitude ε} perturbs the reference state by ε φ(x):

- geometric: the node heights, y → y + ε Ly φ(x) (in the nondimensional
  coordinates of the case types, lengths in Ly: y + ε φ(x));
- director: the cross-linking director angle, θ0(x) = θ0 + ε φ(x), ε in
  degrees, which is also the initial director θ(t = 0).

For the mode shapes φ is mode n = 1, 2, 3 of a clamped-clamped Euler-Bernoulli
beam on [0, Lx] (`lce_core.cases.thresholds.clamped_modes`, the modes the
buckling thresholds project on), scaled to max |φ| = 1. Entries add; an
amplitude of 0 is no entry at all. The eigenvector shape needs a solver and a
spectrum: `lce_core.stability.seeds` computes it on the perfect case and
`lce_core.fem.imperfection` applies it.

Here, below every solver, so that the model layer (the texture of the
cross-linking director in `lce_core.model.constants`) and the finite elements
(`lce_core.fem.imperfection`) evaluate the one definition.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from lce_core.cases.thresholds import clamped_modes

MODES = {"mode1": 1, "mode2": 2, "mode3": 3}
KINDS = ("geometric", "director")


def _raw_mode(n: int, x, length: float) -> np.ndarray:
    """Mode n of `clamped_modes` at x ∈ [0, length], evaluated on the half of the span nearer x's end.

    Mode n is symmetric (n odd) or antisymmetric (n even) about mid-span, and
    at s = x/L = 0 every term of `clamped_modes` vanishes exactly: evaluated
    there, φ(0) = φ(L) = 0 to the last bit, so a node on a clamped end stays on
    its line whatever the rounding far along the span.
    """
    x = np.clip(np.asarray(x, float), 0.0, length)
    far = x > 0.5 * length
    near = np.where(far, length - x, x)
    values = clamped_modes(near, length, n)[n - 1]
    return np.where(far, (-1.0) ** (n + 1), 1.0) * values


@functools.cache
def _peak(n: int) -> float:
    """max |φ_n| of the unscaled mode on [0, 1], to round-off: a grid, then golden sections on the
    bracket of its largest sample (|φ_n| is unimodal there)."""
    s = np.linspace(0.0, 0.5, 2001)  # half the span: |φ_n| is symmetric about mid-span
    i = int(np.argmax(np.abs(_raw_mode(n, s, 1.0))))
    a, b = s[max(i - 1, 0)], s[min(i + 1, s.size - 1)]
    f = lambda t: abs(float(_raw_mode(n, t, 1.0)))  # noqa: E731
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(80):
        c, d = b - g * (b - a), a + g * (b - a)
        a, b = (a, d) if f(c) > f(d) else (c, b)
    return max(f(0.5 * (a + b)), float(np.abs(_raw_mode(n, s, 1.0)).max()))


def mode_shape(shape: str, x, length: float) -> np.ndarray:
    """φ(x) of a mode shape (`mode1`, `mode2`, `mode3`) on [0, length]: the clamped-clamped beam mode
    n with max |φ| = 1 and the sign of `clamped_modes` (mode 1 bulges to +y)."""
    n = MODES[shape]
    return _raw_mode(n, x, length) / _peak(n)


def entries(case, kind: str) -> list[dict]:
    """The entries of `kind` that perturb anything: amplitude > 0 (0 is off)."""
    return [e for e in case.imperfection if e["kind"] == kind and e["amplitude"] > 0.0]


def mode_entries(case, kind: str) -> list[dict]:
    """The entries of `kind` with a mode shape (numpy can evaluate them; no eigenvector)."""
    return [e for e in entries(case, kind) if e["shape"] in MODES]


def height_offset(case, x) -> np.ndarray:
    """Σ ε φ(x) over the geometric mode entries: the shift of the node heights at x, in units of Ly
    (x nondimensional too, in [0, Lx/Ly])."""
    lx = case.geometry["aspect_ratio"]
    out = np.zeros(np.shape(x))
    for e in mode_entries(case, "geometric"):
        out += e["amplitude"] * mode_shape(e["shape"], x, lx)
    return out


def director_offset(case, x) -> np.ndarray:
    """δθ0(x) = Σ ε φ(x) [rad] over the director entries: the texture of the cross-linking director,
    θ0(x) = θ0 + δθ0(x) (x nondimensional, in [0, Lx/Ly])."""
    lx = case.geometry["aspect_ratio"]
    out = np.zeros(np.shape(x))
    for e in mode_entries(case, "director"):
        out += math.radians(e["amplitude"]) * mode_shape(e["shape"], x, lx)
    return out
