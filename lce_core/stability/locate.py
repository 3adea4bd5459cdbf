"""Where the unstable count rises: the critical point, located by bisection in load.

Between a stable and an unstable accepted state the load is bisected, each
midpoint reached by re-solving from the stable side (an equilibrium, not an
interpolation) and assessed by inertia only, until the bracket is within
`load_tolerance`. The new unstable mode is then taken from the eigenpairs of
the unstable end: where modes were already unstable on the stable side, the
lowest direction of the negative subspace at more than 60° from theirs
(principal angles, `modes.compare_modes`), else the lowest mode.

At the two ends of the final bracket (not at every bisection: an LU each) the
eigenvalue nearest zero of the full, non-symmetric tangent is recorded beside
that of its symmetric part, and at the unstable end the skew coupling of the
two lowest modes: the energy test sees only the symmetric part, the next step
solves with A.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lce_core.stability.modes import compare_modes


@dataclass
class CriticalPoint:
    """A loss of stability of a run, located by bisection in load (or listed at its step)."""

    load: float  # load of the first unstable state (nondimensional)
    bracket: tuple  # (stable, unstable) loads
    eigenvalue: float
    instability: str  # one of classify.INSTABILITIES
    mode: int  # clamped-clamped mode number of a global mode, else 0
    parity: float  # +1 symmetric, -1 antisymmetric about mid-span (global modes)
    location: tuple  # (x, y) [nondimensional] of the largest amplitude
    director_share: float
    local_share: float
    mode_coefficients: np.ndarray
    vector: object = field(repr=False, default=None)
    # "rise": the count rose (bisected, or listed at its step); "exchange": the count did
    # not rise but the negative subspace turned by more than 60° in a step (at its step)
    event: str = "rise"
    # lowest |eigenvalue| at the (stable, unstable) ends of the final bracket: of the symmetric
    # part and of the full non-symmetric tangent (its real part); NaN where not computed
    bracket_eigenvalues: tuple = (math.nan, math.nan)
    bracket_eigenvalues_nonsymmetric: tuple = (math.nan, math.nan)
    # at the unstable end: κ = (v1ᵀAv2 - v2ᵀAv1)/(2‖v1‖_B‖v2‖_B) of the two lowest modes, and
    # 2|κ|/|λ2 - λ1| (≥ 1: A restricted to their span has a complex pair)
    skew_coupling: float = math.nan
    skew_ratio: float = math.nan


def load_tolerance(setup, load, rtol):
    """Bisection tolerance on the load: `rtol` of its change from the reference
    state, and never coarser than 5 V for an electric load (nondimensional units)."""
    if setup.electric:
        return min(rtol * abs(load), 5.0 / setup.case.scales.potential)
    return rtol * abs(load - 1.0)


def _step_to_mid_load(solver, start, span, max_parts=4) -> bool:
    """From the saved state `start`, reach its load + span in one step, else in 2 or 4
    (near a critical load Newton converges or stagnates on differences of round-off;
    a shorter step from a closer predictor is the cheap second chance)."""
    parts = 1
    while parts <= max_parts:
        solver.restore_state(start)
        if all(solver.try_step(span / parts) is not None for _ in range(parts)):
            return True
        parts *= 2
    return False


def locate_critical(
    solver, stability, stable, unstable, count_stable, rtol=2e-3, log=lambda m: None, max_bisections=30
):
    """Bisect in load between a stable and an unstable saved state, re-solving
    from the stable side each time (not interpolating).

    `stability` is the run's StabilityAnalysis; `count_stable` the unstable
    count on the stable side (a rise above it is the new instability).
    Returns (critical point, state of the first unstable point found). The
    solver is left in that unstable state.
    """
    setup = solver.setup
    lo, hi = stable, unstable
    for _ in range(max_bisections):
        l_lo, l_hi = setup.load_value(lo["t"]), setup.load_value(hi["t"])
        if abs(l_hi - l_lo) <= load_tolerance(setup, l_hi, rtol):
            break
        if not _step_to_mid_load(solver, lo, 0.5 * (hi["t"] - lo["t"])):  # keep the bracket
            log(f"  stability: bisection step failed ({solver.last_failure}); bracket kept")
            break
        a = stability.assess(eigen=False)
        if a.unstable_count > count_stable:
            hi = solver.save_state()
        else:
            lo = solver.save_state()
    # the final bracket. Stable end: the modes already unstable there (the new one is the
    # negative direction of the unstable end least like them), and the eigenvalue nearest
    # zero of the symmetric and of the full tangent.
    solver.restore_state(lo)
    a = stability.assess(eigen=True, all_negative=count_stable > 0)
    old = [v for _, v in a.negative()] if count_stable > 0 else []
    sym_lo, full_lo = _nearest_zero(a.values), stability.nonsymmetric_eigenvalue()
    solver.restore_state(hi)
    a = stability.assess(all_negative=True)
    negative = a.negative()
    if not negative:
        raise RuntimeError("stability: no negative eigenpair converged at the critical point")
    found = compare_modes(a.mass, negative, old)
    lam, vec = found.new[0] if found.new else found.farthest
    full_hi = stability.nonsymmetric_eigenvalue()
    skew, ratio = math.nan, math.nan
    if len(a.vectors) >= 2:
        skew = stability.skew_coupling(a.vectors[0], a.vectors[1])
        ratio = 2.0 * abs(skew) / max(abs(a.values[1] - a.values[0]), 1e-300)
    if abs(full_hi.imag) > 1e-8 * max(abs(full_hi), 1e-300):
        log(f"  stability: the full tangent's eigenvalue nearest zero is complex ({full_hi:.3e})")
    info = stability.classify(vec)
    cp = CriticalPoint(
        load=setup.load_value(hi["t"]),
        bracket=(setup.load_value(lo["t"]), setup.load_value(hi["t"])),
        eigenvalue=float(lam),
        vector=vec,
        bracket_eigenvalues=(sym_lo, _nearest_zero(a.values)),
        bracket_eigenvalues_nonsymmetric=(float(full_lo.real), float(full_hi.real)),
        skew_coupling=float(skew),
        skew_ratio=float(ratio),
        **info,
    )
    return cp, hi


def _nearest_zero(values) -> float:
    return float(min(values, key=abs)) if len(values) else math.nan
