"""Growth rates of unstable modes from the rate operator 𝒦(s) (docs/stability.md).

Linearised about a state on the path, a perturbation growing like e^{st}
meets 𝒦(s) = K_eq + Σ_i A_i(Δt = 1/s) + s (γ1 M_θ + η0 K_KV) + s² ρ M_u
(`LCESolver.assemble_rate_operator`). Its symmetric part stiffens as s grows
(branches less relaxed, dashpots and inertia larger), so the unstable count of
𝒦(s), negatives of its LDLᵀ factor less the n_p + n_φ,free the saddle point
owes, is the number of modes growing faster than s, and each mode's growth
rate s_k is where the count falls below k: found by bisection in log s on the
count alone.

Two limits bound every rate:

- relaxed (s → 0+): the branches fully relaxed, their stress gone with their
  stiffness, no dashpots: K_eq (`LCESolver.assemble_rate_operator` at s = 0
  says why this and not the s → 0 limit of the frozen branches). Its count
  rises where growth of any rate begins: the onset of instability.

The branches are linearised about their committed state with its stress
frozen, which holds for rates above those at which that stress relaxes; below
the rates of prestressed branches 𝒦(s) need not be monotone (docs/stability.md).
The bisections start at s_relaxed = RELAXED_FACTOR / τ_max.
- instantaneous (s = ∞): branches glassy, no dashpots, no inertia. Past its
  rise nothing in the constitutive model limits growth; only inertia
  (s² ρ) and the dashpots do, and without them s_k = ∞.
"""

from __future__ import annotations

import math

import numpy as np

from lce_core.stability.analysis import StabilityAnalysis
from lce_core.stability.tangent import RateTangent

RELAXED_FACTOR = 1e-4  # s τ_max where the rate bisections start: a branch keeps ~RELAXED_FACTOR/2 of its modulus
S_MAX = 1e12  # 1/s: a growth rate beyond this is reported as inf (nothing limits it)
BRACKET_FACTOR = 1.25  # first half-width (as a factor) of a bracket about the last rate
# ... and about a rate extrapolated from the last two states: on the Fig 16 case at 0.01 1/s
# (45 V steps) the mode-1 rate is within 2-9 % of its log-linear extrapolation from 1 kV on,
# where a step moves it by 6-40 %
PREDICTED_FACTOR = 1.1
EXTRAPOLATION_LIMIT = 2.0  # beyond this factor from the last rate (a rate just born) no extrapolation
MAX_MODES = 2  # growth rates computed per state (the fastest ones): each costs a bisection


def relaxed_rate(branches) -> float:
    """The s [1/s] standing for s → 0+: RELAXED_FACTOR over the longest relaxation time."""
    taus = [tau for _, tau in branches]
    return RELAXED_FACTOR / max(taus) if taus else RELAXED_FACTOR


class GrowthAnalysis:
    """Counts of the rate operator and growth rates of a solver's committed state.

    `relaxed` and `instantaneous` are StabilityAnalysis objects on the two
    limiting operators (their `assess` gives counts and eigenpairs, and the
    critical-point bisection works with them as with the step tangent);
    `at(s)` counts modes growing faster than s.
    """

    def __init__(self, solver, n_eigs: int = 4, rtol: float = 1e-2):
        self.solver = solver
        self.rtol = rtol  # relative tolerance of a growth rate (numerics.growth_rate_tolerance)
        self.s_relaxed = relaxed_rate(solver.constants.branches)
        self.relaxed = StabilityAnalysis(solver, "inertia", n_eigs, tangent=RateTangent(solver, 0.0))
        self.instantaneous = StabilityAnalysis(solver, "inertia", n_eigs, tangent=RateTangent(solver, math.inf))
        # the eigenpair nearest zero is the one mode_of needs; a second guards a near tie
        self._rate = StabilityAnalysis(solver, "eigen", 2, tangent=RateTangent(solver, 1.0))
        self.factorisations = 0
        self._eigen_at = {}  # mode k → (s, Assessment with eigenpairs) of its bisection's last count
        self._past = []  # (t, rates) of the last two states whose rates were computed

    def at(self, s: float, keep_for: int | None = None) -> int:
        """Modes growing faster than s [1/s]: the unstable count of 𝒦(s); with `keep_for` = k,
        the same factorisation's eigenpairs nearest zero are kept for `mode_of(k, …)`."""
        self._rate.tangent.s = s
        self.factorisations += 1
        a = self._rate.assess(eigen=keep_for is not None)
        if keep_for is not None:
            self._eigen_at[keep_for] = (s, a)
        return a.unstable_count

    def growth_rates(self, n_unstable: int, guess=None) -> np.ndarray:
        """The growth rates [1/s] of the n_unstable fastest-growing modes (at most
        MAX_MODES), descending; inf where nothing limits the growth.

        `n_unstable` is the relaxed count (modes growing at any rate); `guess`,
        the last state's rates, brackets each bisection when the path is smooth:
        about the rate extrapolated from the last two states (`predicted`) where
        there are two, else about the last rate itself.
        """
        n = min(n_unstable, MAX_MODES)
        rates = np.full(n, np.nan)
        t = self.solver.t
        for k in range(1, n + 1):
            hint, factor = None, BRACKET_FACTOR
            if guess is not None and k <= len(guess) and np.isfinite(guess[k - 1]):
                hint = float(guess[k - 1])
                predicted = self._predicted(k, t, hint)
                if predicted is not None:
                    hint, factor = predicted, PREDICTED_FACTOR
            rates[k - 1] = self._rate_of(k, hint, rates[k - 2] if k > 1 else math.inf, factor)
        self._past = [*self._past[-1:], (t, rates.copy())]
        return rates

    def _predicted(self, k: int, t: float, last: float):
        """Mode k's rate at time t extrapolated linearly in (t, log s) from the last two states
        whose rates were computed, the later one's rate being `last`; None without two such
        states before t (a resumed run, a state revisited by a bisection)."""
        if len(self._past) < 2:
            return None
        (t0, r0), (t1, r1) = self._past
        if not (t0 < t1 < t) or k > min(len(r0), len(r1)):
            return None
        a, b = float(r0[k - 1]), float(r1[k - 1])
        if not (0 < a < math.inf and 0 < b < math.inf) or not math.isclose(b, last, rel_tol=1e-12):
            return None
        step = (t - t1) / (t1 - t0) * math.log(b / a)
        return b * math.exp(step) if abs(step) <= math.log(EXTRAPOLATION_LIMIT) else None

    def _rate_of(self, k: int, hint, above: float, factor: float = BRACKET_FACTOR) -> float:
        """sup {s: count(s) ≥ k}, bisected in log s until the bracket's geometric mean is
        within `rtol` of every point of it (`above`: the rate of mode k - 1, an upper
        bound).

        With `hint` (the last state's rate, or one extrapolated) the bracket starts as
        hint·[1/F, F] (F = `factor`) and widens geometrically (F², F⁴, … outward) until
        it holds the rate: rates move by 10-60 % a step on the published ramps, so this
        takes about three counts where the whole range [s_relaxed, S_MAX] takes about
        twelve. The last halving's count also gives the eigenpairs nearest zero there,
        within the tolerance of the rate, which `mode_of` then takes instead of a
        factorisation of its own.
        """
        self._eigen_at.pop(k, None)
        lo, hi = self.s_relaxed, min(above, S_MAX)  # count(lo) ≥ k by the caller's n_unstable
        if hint is not None and lo < hint < hi:
            lo, hi = self._bracket(k, hint, lo, hi, factor)
        if hi >= S_MAX and self.at(S_MAX) >= k:
            return math.inf
        if math.isinf(hi):
            hi = S_MAX
        width = 2.0 * math.log1p(self.rtol)
        while math.log(hi / lo) > width:
            mid = math.sqrt(lo * hi)
            last = math.log(hi / lo) <= 2.0 * width  # this halving ends the bisection
            if self.at(mid, keep_for=k if last else None) >= k:
                lo = mid
            else:
                hi = mid
        return math.sqrt(lo * hi)

    def _bracket(self, k: int, hint: float, lo: float, hi: float, factor: float) -> tuple[float, float]:
        """A bracket [a, b] ⊂ [lo, hi] with count(a) ≥ k > count(b), grown about `hint`."""
        if self.at(hint) >= k:  # the rate is above the hint: widen upward
            a = hint
            while True:
                b = min(a * factor, hi)
                if b >= hi or self.at(b) < k:
                    return a, b
                a, factor = b, factor * factor
        b = hint  # the rate is below the hint: widen downward
        while True:
            a = max(b / factor, lo)
            if a <= lo or self.at(a) >= k:
                return a, b
            b, factor = a, factor * factor

    def mode_of(self, k: int, s: float):
        """(eigenvalue, eigenvector) of mode k (1: the fastest) growing at s [1/s]: the
        eigenpair of 𝒦(s) nearest zero, which crosses zero there; where nothing limits
        the growth (s = inf), the k-th most negative one of the instantaneous operator."""
        if math.isfinite(s):
            kept = self._eigen_at.get(k)
            if kept is not None and abs(math.log(kept[0] / s)) <= math.log1p(self.rtol):
                a = kept[1]  # the last halving's eigenpairs, within the rate's tolerance of s
            else:
                self._rate.tangent.s = s
                a = self._rate.assess(eigen=True)
            if not a.values:
                return math.nan, None
            i = int(np.argmin(np.abs(a.values)))
            return a.values[i], a.vectors[i]
        negative = self.instantaneous.assess(all_negative=True).negative()
        return negative[k - 1] if k <= len(negative) else (math.nan, None)

    def classify(self, vec) -> dict:
        return self._rate.classify(vec)

    def destroy(self):
        for an in (self.relaxed, self.instantaneous, self._rate):
            an.destroy()
