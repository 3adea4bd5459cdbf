"""Where the unstable count rises: the critical point, located by bisection in load.

Between a stable and an unstable accepted state the load is bisected, each
midpoint reached by re-solving from the stable side (an equilibrium, not an
interpolation) and assessed by inertia only, until the bracket is within
`load_tolerance`. The new unstable mode is then taken from the eigenpairs of
the unstable end: where modes were already unstable on the stable side, the
negative mode least like any of them (B-overlap), else the lowest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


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
    # modes already unstable on the stable side: the new one is the negative mode
    # of the unstable side least like any of them
    old = []
    if count_stable > 0:
        solver.restore_state(lo)
        old = [v for _, v in stability.assess(all_negative=True).negative()]
    solver.restore_state(hi)
    negative = stability.assess(all_negative=True).negative()
    if not negative:
        raise RuntimeError("stability: no negative eigenpair converged at the critical point")
    overlap = [max((stability.overlap(v, w) for w in old), default=0.0) for _, v in negative]
    i = int(np.argmin(overlap)) if old else int(np.argmin([lam for lam, _ in negative]))
    lam, vec = negative[i]
    info = stability.classify(vec)
    cp = CriticalPoint(
        load=setup.load_value(hi["t"]),
        bracket=(setup.load_value(lo["t"]), setup.load_value(hi["t"])),
        eigenvalue=float(lam),
        vector=vec,
        **info,
    )
    return cp, hi
