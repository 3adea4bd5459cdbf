"""Load-step control: which Δt the next step tries.

Two rules, one class:

- **Robustness** (always): a step whose Newton solve fails is halved and
  retried, down to nominal / 2^max_cuts (below that the run has diverged);
  after `grow_after` easy steps (≤ `EASY_ITERATIONS` Newton iterations) Δt
  doubles back toward its cap.
- **Error control** (`tolerance` > 0): the local error estimate of an accepted
  step is the distance between the predictor (linear extrapolation of the
  last step, O(Δt²) from the solution) and the converged state. A step whose
  estimate exceeds the tolerance is redone shorter, by safety·(tol/e)^(1/2)
  (e = C Δt²). An accepted step sizes the next one as Δt·safety·(tol/e)^(1/2),
  limited to [1/5, 2]× per step and to `dt_max` and never larger right after
  a rejection; while C = e/Δt² is rising (on the way into a transition) it is
  extrapolated, C_{n+1} = C_n²/C_{n-1}, which multiplies that by
  (C_{n-1}/C_n)^(1/2) (Gustafsson's predictive rule, used here only to brake:
  the elementary rule alone overshoots there and every second step is redone).
  So steps shrink through transitions and near instabilities and grow where
  the response is smooth.
  With tolerance 0 the steps are the nominal ones.
- **Growth** (`limit_growth`): while a mode of the state grows at a finite rate
  s_max [1/s], no step is longer than fraction/s_max, so that the mode is
  grown by the time integration rather than skipped by an implicit step that
  stays on the unstable root (the rate operator, docs/stability.md).

Every attempt is recorded (`records`): time, Δt, outcome, iterations, error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

EASY_ITERATIONS = 5  # a step this cheap counts toward growing Δt back
SAFETY = 0.9  # aim a little below the tolerance
MIN_FACTOR, MAX_FACTOR = 0.2, 2.0


class StepFloor(RuntimeError):
    """The step has been cut to its floor and still fails."""


@dataclass
class StepController:
    duration: float  # T [s]
    dt_nominal: float  # T / loading.steps
    max_cuts: int
    grow_after: int
    tolerance: float = 0.0  # local error tolerance; 0: fixed nominal steps
    dt_max: float | None = None  # cap with error control (default: the nominal step)
    dt: float = field(init=False)
    easy: int = field(init=False, default=0)
    records: list = field(init=False, default_factory=list)
    growth_cap: float = field(init=False, default=math.inf)  # fraction / s_max [s]

    def __post_init__(self):
        self.dt = self.dt_nominal
        self.dt_min = self.dt_nominal / 2.0**self.max_cuts
        if self.dt_max is None:
            self.dt_max = self.dt_nominal

    @property
    def error_control(self) -> bool:
        return self.tolerance > 0.0

    def finished(self, t: float) -> bool:
        return t >= self.duration * (1.0 - 1e-12)

    def proposal(self, t: float) -> float:
        """Δt of the next attempt from time t (never past the end of the ramp)."""
        return min(self.dt, max(self.growth_cap, self.dt_min), self.duration - t)

    def limit_growth(self, s_max: float, fraction: float):
        """Cap the next steps at fraction / s_max while a mode grows at s_max [1/s]
        (NaN or 0: nothing grows; inf: nothing limits the growth, which no step resolves,
        so no cap; fraction 0: off)."""
        finite = math.isfinite(s_max) and s_max > 0.0 and fraction > 0.0
        self.growth_cap = fraction / s_max if finite else math.inf

    def failed(self, t: float, dt: float) -> float:
        """The attempt of size dt failed to converge: the next, halved Δt (or StepFloor)."""
        self.records.append((t, dt, "failed", 0, math.nan))
        if dt / 2.0 < self.dt_min * (1.0 - 1e-12):
            raise StepFloor(f"Δt = {dt:.3e} s is the floor nominal/2^{self.max_cuts}")
        return dt / 2.0

    def too_inaccurate(self, t: float, dt: float, error: float) -> float | None:
        """After a converged attempt: None to accept it, else the shorter Δt to redo it with."""
        if not self.error_control or not math.isfinite(error) or error <= self.tolerance:
            return None
        if dt / 2.0 < self.dt_min * (1.0 - 1e-12):
            return None  # at the floor: accept, the error is recorded
        self.records.append((t, dt, "rejected", 0, error))
        return max(dt * max(SAFETY * math.sqrt(self.tolerance / error), MIN_FACTOR), self.dt_min)

    def accepted(self, t: float, dt: float, iterations: int, cuts: int, error: float = math.nan):
        """Record an accepted step and choose the Δt the next one tries."""
        self.records.append((t, dt, "accepted", iterations, error))
        if self.error_control and math.isfinite(error):
            previous, redone = self._since_last_accepted()
            self.dt = min(max(dt * self._factor(error, dt, previous), self.dt_min), self.dt_max)
            if cuts or redone:
                self.dt = min(self.dt, dt)
            return
        if cuts:
            self.dt, self.easy = dt, 0
        elif iterations <= EASY_ITERATIONS:
            self.easy += 1
            if self.easy >= self.grow_after and self.dt < self.dt_max:
                self.dt, self.easy = min(2.0 * self.dt, self.dt_max), 0

    def _since_last_accepted(self):
        """(record of the accepted step before the current one or None, whether the
        current one was redone for accuracy), read from the records."""
        redone = False
        for rec in reversed(self.records[:-1]):
            if rec[2] == "accepted":
                return rec, redone
            redone = redone or rec[2] == "rejected"
        return None, redone

    def _factor(self, error: float, dt: float, previous) -> float:
        """Growth of Δt after an accepted step of size dt with estimate `error` (rules above)."""
        if error == 0.0:
            return MAX_FACTOR
        factor = SAFETY * math.sqrt(self.tolerance / error)
        constant = error / dt**2
        last = previous[4] / previous[1] ** 2 if previous is not None else math.nan
        if math.isfinite(last) and constant > last > 0.0:
            factor *= math.sqrt(last / constant)
        return min(max(factor, MIN_FACTOR), MAX_FACTOR)

    def checkpoint_state(self) -> dict:
        return {"dt": self.dt, "easy": self.easy, "records": list(self.records), "growth_cap": self.growth_cap}

    def restore_checkpoint(self, state: dict):
        self.dt, self.easy, self.records = state["dt"], state["easy"], list(state["records"])
        self.growth_cap = state.get("growth_cap", math.inf)
