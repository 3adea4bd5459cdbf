"""Stability along a run: every accepted step assessed, every rise of the count located.

The monitor keeps the last accepted state before each step; when the
unstable count of the new state is higher, the critical point is bisected
between the two (`lce_core.stability.locate`). It records per step the
count, the lowest eigenvalues and their mode labels, and the skew part of the
tangent (history variables and profiles); per run the events, the critical
point, the director folds and the smallest stability margin (dataset
attributes); and it can switch onto the branch of the first buckling mode by
adding that mode to the critical state.

Director folds: after the first (bisected) fold, a rise whose every new
negative mode is a fold is listed at its step without bisection, since the
director balance folds node after node as a transition sweeps a layer.

Mode exchanges: a step whose count does not rise but whose negative subspace
turns by more than 60° (one mode stabilised, another destabilised) is an event
of its own, listed at its step. Sets of modes are compared by principal angles
(`modes.compare_modes`), never eigenvector by eigenvector.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np

from lce_core.stability.analysis import MAX_NEGATIVE_PAIRS, Assessment, StabilityAnalysis
from lce_core.stability.locate import CriticalPoint, locate_critical
from lce_core.stability.modes import as_function, compare_modes, max_abs
from lce_core.stability.rate import MAX_MODES, GrowthAnalysis


class StabilityMonitor:
    """Stability of every accepted step of a run: the record, the critical points
    (each rise of the unstable count, bisected in load) and, optionally, branch
    switching onto the first buckling mode.

    The critical point of the run is its first instability that deforms the
    body (buckling or a localised mode); director folds are recorded as events
    of their own and never taken for it.
    """

    MAX_EVENTS = 8  # bisections per run; later rises are recorded in the count only
    MAX_FOLDS = 1  # director folds bisected (eigen mode); later ones are listed at their step

    def __init__(self, solver, numerics, dt, log=lambda m: None):
        self.solver = solver
        # the reference state's branches at the first step's Δt (the point data are
        # otherwise only filled by the first Newton iteration)
        solver.update_constitutive(dt)
        self.log = log
        self.analysis = StabilityAnalysis(solver, numerics["stability"], numerics["stability_eigenvalues"], dt)
        self.switch = numerics["branch_switching"]
        self.stop_at = numerics["stop_at"]
        self.amplitude = numerics["branch_switch_amplitude"]
        self.rtol = numerics["critical_rtol"]
        self.events: list[CriticalPoint] = []
        self.margin = (math.inf, math.nan, -2)  # lowest eigenvalue of a stable state, its load, its label
        self.switched = False
        self.time = 0.0  # assessments of the accepted steps [s]
        self.bisection_time = 0.0  # locating critical points: re-solves and assessments [s]
        self._before = None
        # growth of unstable modes (numerics.growth_rates): the rate operator's counts,
        # each unstable mode's rate and mode number, the onset and instantaneous points
        self.growth = (
            GrowthAnalysis(solver, numerics["stability_eigenvalues"], numerics["growth_rate_tolerance"])
            if numerics["growth_rates"]
            else None
        )
        self.onset = self.instantaneous = None  # CriticalPoint of each count's first rise
        self.growth_folds = {}  # "onset"/"instantaneous" → load of the first rise to director folds alone
        self.growth_unresolved = {}  # name → unstable director modes when the search for the point ended
        self._growth = self._assess_growth(None)
        self._last, self._last_t = self._assess(), solver.t  # the last assessment and its time
        self.log(
            f"stability ({self.analysis.mode}): {self._describe(self._last)} at the start "
            f"({self.analysis.expected_negatives} negatives owed to p and free φ)"
        )

    @property
    def fastest_growth(self) -> float:
        """The largest growth rate [1/s] of the last assessed state (NaN: none computed)."""
        if self._growth is None:
            return math.nan
        rates = np.asarray(self._growth[2], float)
        return float(np.nanmax(rates)) if np.any(~np.isnan(rates)) else math.nan

    @property
    def critical(self) -> CriticalPoint | None:
        """The first instability that is not a director fold (a rise of the count, or a mode
        exchange that brought in a mode deforming the body)."""
        return next((e for e in self.events if e.instability != "director-fold"), None)

    @property
    def stop_event(self) -> CriticalPoint | None:
        """The event at which `numerics.stop_at` ends the run, once it has been located.

        `critical`: the critical point (the path beyond it is an unstable
        equilibrium unless the branch is switched). `pullin`: the first localised
        mode; past it the smooth solution continues only as a mesh-scale
        pattern (a crease, a collapsing cell), so its load is the end of what
        the discretisation can represent.
        """
        if self.stop_at == "critical":
            return self.critical
        if self.stop_at == "pullin":
            return next((e for e in self.events if e.instability == "pullin"), None)
        return None

    def _assess(self, eigen=None):
        t0 = time.perf_counter()
        a = self.analysis.assess(eigen)
        self.time += time.perf_counter() - t0
        return a

    @staticmethod
    def _describe(a):
        eig = (
            ""
            if np.all(np.isnan(a.eigenvalues))
            else ", lowest eigenvalues " + " ".join(f"{v:.3e}" for v in a.eigenvalues)
        )
        return f"{a.unstable_count} unstable mode(s){eig}"

    def before_step(self):
        """Keep the last accepted state (a bisection starts there); past MAX_EVENTS bisected
        events only while an event still awaited (`numerics.stop_at`, the growth analysis'
        onset and instantaneous points) has not been located."""
        awaiting = self.stop_at != "never" and self.stop_event is None
        awaiting |= self.growth is not None and (self.onset is None or self.instantaneous is None)
        # folds listed at their step and mode exchanges were not bisected: they do not use up the budget
        bisected = sum(e.vector is not None and e.event == "rise" for e in self.events)
        if bisected < self.MAX_EVENTS or awaiting:
            self._before = self.solver.save_state()

    def after_step(self):
        """Assess the new state; where the unstable count rises, locate the critical point;
        where it does not, look for a mode exchange."""
        if self.growth is not None:
            self._after_step_growth()
        a = self._assess()
        if a.unstable_count <= self._last.unstable_count:
            self._mode_exchange(a)
        elif self._before is not None:
            if self._repeated_fold(a):
                self._last, self._last_t, self._before = a, self.solver.t, None
                return
            t0 = time.perf_counter()
            after = self.solver.save_state()
            cp, _ = locate_critical(
                self.solver, self.analysis, self._before, after, self._last.unstable_count, self.rtol, self.log
            )
            self.events.append(cp)
            self.log(
                f"  stability: critical load {self._load_label(cp.load)} "
                f"(bracket {self._load_label(cp.bracket[0])} - {self._load_label(cp.bracket[1])}): "
                f"{cp.instability}, mode {cp.mode}, eigenvalue {cp.eigenvalue:.3e}, "
                f"θ share {cp.director_share:.2f}, top-node share {cp.local_share:.2f}; across the bracket "
                "the eigenvalue nearest zero goes "
                f"{cp.bracket_eigenvalues[0]:.3e} → {cp.bracket_eigenvalues[1]:.3e} (symmetric part), "
                f"{cp.bracket_eigenvalues_nonsymmetric[0]:.3e} → {cp.bracket_eigenvalues_nonsymmetric[1]:.3e} "
                f"(full tangent); skew coupling of the two lowest modes {cp.skew_coupling:.3e} "
                f"({cp.skew_ratio:.2g} of their half gap)"
            )
            # a run that ends at this event is left at the step's end, not switched
            ending = self.stop_event is not None
            if self.switch and not self.switched and cp.instability == "buckling" and not ending:
                self._perturb(cp.vector)  # continue from the critical state
                self.switched = True
                a = self._assess()
            else:
                self.solver.restore_state(after)
            self.bisection_time += time.perf_counter() - t0
        self._last, self._last_t = a, self.solver.t
        self._before = None

    # ------------------------------------------------------------ growth
    def _assess_growth(self, last):
        """(relaxed count, instantaneous count, growth rates, their mode numbers) of the
        committed state. Rates only from the first located instability that deforms the
        body on (onset, instantaneous or step-resolution point): with relaxed branches the
        semi-soft director folds at a fraction of the fast-ramp voltage, node after node,
        and before a deforming mode appears the fastest modes are those folds."""
        if self.growth is None:
            return None
        g = self.growth
        t0 = time.perf_counter()
        relaxed = g.relaxed.assess(eigen=False).unstable_count
        # 𝒦(s) stiffens with s, so no mode is unstable at s = inf while none is at s → 0+
        instantaneous = g.instantaneous.assess(eigen=False).unstable_count if relaxed > 0 else 0
        rates = np.full(MAX_MODES, np.nan)
        modes = np.full(MAX_MODES, -2, dtype=np.int64)
        # rates from the first located instability that deforms the body on: before it the
        # fastest modes of the relaxed operator are director modes
        deforming = self.onset is not None or self.instantaneous is not None or self.critical is not None
        if relaxed > 0 and deforming:
            found = g.growth_rates(relaxed, None if last is None else last[2])
            rates[: found.size] = found
            for k, sk in enumerate(found):
                lam, vec = g.mode_of(k + 1, sk)
                if vec is not None:
                    info = g.classify(vec)
                    modes[k] = {"director-fold": -1, "pullin": 0}.get(info["instability"], info["mode"])
        self.time += time.perf_counter() - t0
        return relaxed, instantaneous, rates, modes

    def _deforms(self, analysis) -> bool:
        """Whether an unstable mode of `analysis` at the solver's state deforms the body
        (is not a director fold).

        The modes that have just crossed are among the few nearest zero, which one
        shift-invert solve at σ = 0 finds; only if none of those is negative are all
        negative ones sought. Asking for every negative pair where hundreds of director
        modes are negative (the relaxed operator at slow ramps) cost ~10 s a solve."""
        negative = analysis.assess(eigen=True).negative()
        if not negative:
            negative = analysis.assess(all_negative=True).negative()
        return any(analysis.classify(v)["instability"] != "director-fold" for _, v in negative)

    def _after_step_growth(self):
        """Growth record of the new state; the onset (the relaxed count's first rise to a
        mode that deforms the body) and the instantaneous count's first rise, bisected in
        load. Rises to director folds alone are listed at their step (`*_fold_load`)."""
        last, self._growth = self._growth, self._assess_growth(self._growth)
        if self._before is None:
            return
        after = None  # the accepted state, copied only when a bisection will move the solver
        for name, k, an in (("onset", 0, self.growth.relaxed), ("instantaneous", 1, self.growth.instantaneous)):
            if getattr(self, name) is not None or name in self.growth_unresolved or self._growth[k] <= last[k]:
                continue
            if not self._deforms(an):
                self.growth_folds.setdefault(name, self.solver.setup.load_value(self.solver.t))
                if self._growth[k] > MAX_NEGATIVE_PAIRS:
                    # more unstable director modes than an eigen solve returns: a deforming mode
                    # among them can no longer be told by its shape, so the point is not sought
                    self.growth_unresolved[name] = int(self._growth[k])
                continue
            t0 = time.perf_counter()
            after = after or self.solver.save_state()
            cp, _ = locate_critical(self.solver, an, self._before, after, last[k], self.rtol, self.log)
            self.solver.restore_state(after)
            self.bisection_time += time.perf_counter() - t0
            if cp.instability == "director-fold":  # the new mode is a fold: keep looking
                self.growth_folds.setdefault(name, cp.load)
                continue
            setattr(self, name, cp)
            self.log(
                f"  growth: {name} at {self._load_label(cp.load)} (bracket {self._load_label(cp.bracket[0])}"
                f" - {self._load_label(cp.bracket[1])}): {cp.instability}, mode {cp.mode}"
            )
        if after is not None and np.all(np.isnan(self._growth[2])):
            self._growth = self._assess_growth(None)  # the located point's state: rates from here on

    def _repeated_fold(self, a: Assessment) -> bool:
        """A rise of the count after the first director fold is listed at its step without
        bisection when every negative direction that is new (at more than 60° from the
        span of the modes negative before the step and the events' modes) is a director fold: the
        director balance folds node after node as the transition sweeps through a
        layer, and bisecting each would cost a run's worth of re-solves without telling
        more."""
        folds = sum(e.instability == "director-fold" for e in self.events)
        if folds < self.MAX_FOLDS:
            return False
        # Known: the modes negative before the step, and the events' modes. Without the
        # former, a mode that went negative at an earlier listed fold (or one of the
        # stable side's non-fold negatives) looked new at every later rise: each rise
        # was bisected, and the bisection, which compares with the stable side, then
        # found a fold (fig13_r, r = 2.3: 7 bisections). The negatives of the last
        # full assessment (the last rise's, a bisection's unstable end) stand for those
        # before the step while the count has not changed since; else they are computed.
        an = self.analysis
        if an.negative_modes is None or an.negative_count != self._last.unstable_count:
            after = self.solver.save_state()
            self.solver.restore_state(self._before)
            an.assess(all_negative=True)
            self.solver.restore_state(after)
        known = an.negative_modes + [e.vector for e in self.events if e.vector is not None]
        now = an.assess(all_negative=True)
        infos = [(lam, an.classify(v)) for lam, v in compare_modes(now.mass, now.negative(), known).new]
        if any(info["instability"] != "director-fold" for _, info in infos):
            return False
        if infos:
            lam, info = min(infos, key=lambda p: p[0])
            load = self.solver.setup.load_value(self.solver.t)
            before = self.solver.setup.load_value(self._before["t"])
            self.events.append(
                CriticalPoint(load=load, bracket=(before, load), eigenvalue=float(lam), vector=None, **info)
            )
            self.log(
                f"  stability: director fold between {self._load_label(before)} and "
                f"{self._load_label(load)} (not bisected)"
            )
        return True

    def _mode_exchange(self, a: Assessment):
        """Record a step at which the count did not rise but the negative subspace turned:
        a direction negative now is at more than 60° from the span of those negative at
        the last assessment (one mode stabilised as another destabilised, or a pair of
        near-degenerate modes traded places). Only where both sets are complete (every
        negative pair computed); the step is not bisected (the count does not change
        across it). After the first fold, exchanges among folds alone are left out: the
        transition sweeping on through a layer."""
        last = self._last
        now, before = a.negative(), last.negative()
        if not now or len(now) != a.unstable_count or len(before) != last.unstable_count:
            return
        turned = compare_modes(a.mass, now, [v for _, v in before])
        if not turned.new:
            return
        found = [(lam, v, self.analysis.classify(v)) for lam, v in turned.new]
        deforming = [f for f in found if f[2]["instability"] != "director-fold"]
        if not deforming and any(e.instability == "director-fold" for e in self.events):
            return
        lam, vec, info = (deforming or found)[0]
        setup = self.solver.setup
        load, previous = setup.load_value(self.solver.t), setup.load_value(self._last_t)
        self.events.append(
            CriticalPoint(
                load=load, bracket=(previous, load), eigenvalue=float(lam), vector=vec, event="exchange", **info
            )
        )
        self.log(
            f"  stability: mode exchange between {self._load_label(previous)} and {self._load_label(load)} "
            f"(count {last.unstable_count} → {a.unstable_count}, negative subspace turned by "
            f"{turned.largest_angle:.0f}°): {info['instability']}, "
            f"mode {info['mode']}, eigenvalue {lam:.3e} (not bisected)"
        )

    def _perturb(self, vec):
        """w ← w + a v on the unstable state, with the whole state moved consistently
        (`LCESolver.perturb`: committed iterate, Newmark displacement, branches; no
        velocity created): the next step follows the branch of that mode."""
        s = self.solver
        du = as_function(s, vec).x.array
        u = du[s.u_map]
        umax = max_abs(s.comm, u)
        i = int(np.argmax(np.abs(u))) if u.size else 0
        sign = 1.0 if (u.size == 0 or u[i] >= 0) else -1.0
        sign = s.comm.bcast(sign, root=0)
        scale = sign * self.amplitude / max(umax, 1e-300)
        s.perturb(scale * du)
        self.analysis.negative_modes = None  # the state has left the one they belong to
        self.log(f"  stability: branch switching, critical mode added with max |u| = {self.amplitude:g} Ly")

    def _load_label(self, load):
        s = self.solver
        if s.setup.electric:
            return f"{load * s.scales.potential:.1f} V"
        return f"λ = {load:.6f}"

    # ------------------------------------------------------------ output
    def record(self) -> dict:
        a = self._last
        labels = self._mode_labels(a)
        lowest = a.eigenvalues[0]
        # the smallest margin of a stable state: where an imperfect bifurcation (the
        # eigenvalue dips toward zero and recovers, no crossing) comes closest
        if a.unstable_count == 0 and np.isfinite(lowest) and lowest < self.margin[0]:
            self.margin = (float(lowest), self.solver.setup.load_value(self.solver.t), int(labels[0]))
        out = {
            "unstable_count": a.unstable_count,
            "stability_eigenvalues": a.eigenvalues.copy(),
            "stability_eigenmodes": labels,
            "tangent_asymmetry": a.asymmetry,
        }
        if self._growth is not None:
            relaxed, instantaneous, rates, modes = self._growth
            out.update(
                relaxed_unstable_count=relaxed,
                instantaneous_unstable_count=instantaneous,
                growth_rates=rates.copy(),
                growth_modes=modes.copy(),
            )
        return out

    def _mode_labels(self, a: Assessment) -> np.ndarray:
        """Per recorded eigenpair: its clamped-clamped mode number (global modes), 0 for a
        localised mode, -1 for a director mode, -3 for a mixed one; -2 where not computed."""
        labels = np.full(self.analysis.n_eigs, -2, dtype=np.int64)
        for i, v in enumerate(a.vectors[: self.analysis.n_eigs]):
            info = self.analysis.classify(v)
            labels[i] = {"director-fold": -1, "pullin": 0}.get(info["instability"], info["mode"])
        return labels

    def history_variables(self) -> dict:
        out = {
            "unstable_count": (
                "1",
                "negative eigenvalues of the quasi-static step tangent reduced on (u, θ): modes growing faster than "
                "one e-fold per nominal step",
            ),
            "tangent_asymmetry": ("1", "‖A - Aᵀ‖/‖A + Aᵀ‖ of the quasi-static tangent"),
        }
        if self.growth is not None:
            out.update(
                relaxed_unstable_count=(
                    "1",
                    "unstable modes of the relaxed operator K_eq (branches fully relaxed): modes growing at all",
                ),
                instantaneous_unstable_count=(
                    "1",
                    "unstable modes of the instantaneous operator (branches glassy, no dashpots, no inertia)",
                ),
            )
        return out

    def history_profiles(self) -> dict:
        n = self.analysis.n_eigs
        growth = {}
        if self.growth is not None:
            growth = {
                "growth_rates": (
                    "growth_mode",
                    np.arange(MAX_MODES),
                    "1/s",
                    "growth rate s_k of each unstable mode, fastest first, from the rate operator 𝒦(s) "
                    "(inf: nothing limits it; NaN: no such mode)",
                    "1",
                ),
                "growth_modes": (
                    "growth_mode",
                    np.arange(MAX_MODES),
                    "1",
                    "kind of each growing mode: clamped-clamped mode number of a global mode (1-8), 0 localised, "
                    "-1 director, -2 none, -3 mixed (no shape carries 80 % of the mid-line)",
                    "1",
                ),
            }
        return growth | {
            "stability_eigenmodes": (
                "eig",
                np.arange(n),
                "1",
                "kind of each recorded eigenpair: clamped-clamped mode number of a global mode (1-8; "
                "0 where the case has no mode numbering), 0 localised, -1 director, -2 not computed, -3 mixed",
                "1",
            ),
            "stability_eigenvalues": (
                "eig",
                np.arange(n),
                "1",
                "lowest eigenvalues of the quasi-static Hessian reduced on (u, θ), per unit "
                "L2-norm of (u/Ly, θ), in units of μ0/Ly² (NaN: not computed)",
                "1",
            ),
        }

    def _si(self, load):
        s = self.solver
        return load * s.scales.potential if s.setup.electric else load

    def _event(self, e: CriticalPoint) -> dict:
        return {
            "load": self._si(e.load),
            "instability": e.instability,
            "mode": e.mode,
            "eigenvalue": e.eigenvalue,
            "parity": None if math.isnan(e.parity) else e.parity,
            "location_m": [float(v) * self.solver.scales.length for v in e.location],
            "event": e.event,
            "eigenvalue_nonsymmetric": _finite_or_none(e.bracket_eigenvalues_nonsymmetric[1]),
            "skew_coupling": _finite_or_none(e.skew_coupling),
        }

    def attributes(self) -> dict:
        """critical_load [V or 1], critical_mode, instability, critical_location [m] (+ details).

        `instability` is "none" when the run stayed stable or only its director
        folded; the folds are in `director_fold_load` and the events list.
        """
        unit = "V" if self.solver.setup.electric else "1"
        folds = [e for e in self.events if e.instability == "director-fold"]
        out = {
            "stability_mode": self.analysis.mode,
            "stability_time_s": self.time,
            "stability_bisection_time_s": self.bisection_time,
            "stability_saddle_negatives": self.analysis.expected_negatives,
            "stability_events_json": json.dumps([self._event(e) for e in self.events]),
            "director_fold_load": self._si(folds[0].load) if folds else np.nan,
            "director_fold_load_units": unit,
            "critical_load_units": unit,
            "critical_location_units": "m",
            "stability_margin_min": self.margin[0] if math.isfinite(self.margin[0]) else np.nan,
            "stability_margin_load": self._si(self.margin[1]),
            "stability_margin_load_units": unit,
            "stability_margin_mode": self.margin[2],
            # step tangents whose extra branch relaxation failed and were linearised at Fv_n instead
            "stability_tangent_fallbacks": self.solver.tangent_fallbacks,
            "stability_tangent_fallbacks_units": "1",
        }
        if self.growth is not None:
            out["growth_relaxed_rate"] = self.growth.s_relaxed  # where the rate bisections start
            out["growth_relaxed_rate_units"] = "1/s"
            out["growth_factorisations"] = self.growth.factorisations
            for name in ("onset", "instantaneous"):
                e = getattr(self, name)
                out[f"{name}_load"] = np.nan if e is None else self._si(e.load)
                out[f"{name}_load_units"] = unit
                out[f"{name}_mode"] = 0 if e is None or e.instability != "buckling" else e.mode
                out[f"{name}_instability"] = "none" if e is None else e.instability
                out[f"{name}_fold_load"] = self._si(self.growth_folds[name]) if name in self.growth_folds else np.nan
                out[f"{name}_fold_load_units"] = unit
                if name in self.growth_unresolved:
                    out[f"{name}_note"] = (
                        f"not resolved: {self.growth_unresolved[name]} director modes unstable before any mode that "
                        "deforms the body"
                    )
        cp = self.critical
        if self.growth is not None:
            # beside onset and instantaneous, the step tangent's crossing named for what it is:
            # where a mode outgrows one e-fold per nominal step
            out["step_resolution_load"] = np.nan if cp is None else self._si(cp.load)
            out["step_resolution_load_units"] = unit
            out["step_resolution_mode"] = 0 if cp is None or cp.instability != "buckling" else cp.mode
        if cp is None:
            out.update(critical_load=np.nan, critical_mode=0, instability="none", critical_location=[np.nan, np.nan])
            return out
        out.update(
            critical_load=self._si(cp.load),
            critical_bracket=[self._si(b) for b in cp.bracket],
            critical_bracket_units=unit,
            critical_mode=cp.mode if cp.instability == "buckling" else 0,
            instability=cp.instability,
            critical_location=[float(v) * self.solver.scales.length for v in cp.location],
            critical_eigenvalue=cp.eigenvalue,
            critical_eigenvalue_units="1",
            critical_event=cp.event,
            # the crossing seen by the symmetric part and by the full tangent, at the (stable,
            # unstable) ends of the final bracket, and the two lowest modes' skew coupling
            critical_bracket_eigenvalues=[float(v) for v in cp.bracket_eigenvalues],
            critical_bracket_eigenvalues_units="1",
            critical_eigenvalue_nonsymmetric=cp.bracket_eigenvalues_nonsymmetric[1],
            critical_eigenvalue_nonsymmetric_units="1",
            critical_bracket_eigenvalues_nonsymmetric=[float(v) for v in cp.bracket_eigenvalues_nonsymmetric],
            critical_bracket_eigenvalues_nonsymmetric_units="1",
            critical_skew_coupling=cp.skew_coupling,
            critical_skew_coupling_units="1",
            critical_skew_ratio=cp.skew_ratio,
            critical_skew_ratio_units="1",
            critical_parity=cp.parity,
            critical_director_share=cp.director_share,
            critical_local_share=cp.local_share,
            critical_mode_coefficients=[float(c) for c in cp.mode_coefficients],
        )
        return out

    # ------------------------------------------------------------ checkpoint
    def checkpoint_state(self) -> dict:
        """Picklable state (this rank's part of the eigenvectors as arrays)."""

        def arr(v):
            return None if v is None else v.getArray(readonly=True).copy()

        events = [
            {f: getattr(e, f) for f in CriticalPoint.__dataclass_fields__} | {"vector": arr(e.vector)}
            for e in self.events
        ]
        last = self._last
        modes = self.analysis.negative_modes
        return {
            "events": events,
            "margin": self.margin,
            "switched": self.switched,
            "time": self.time,
            "bisection_time": self.bisection_time,
            "last": (last.unstable_count, last.eigenvalues.copy(), last.asymmetry),
            "negative_modes": None if modes is None else [arr(v) for v in modes],
            "negative_count": self.analysis.negative_count,
            "growth": self._growth,
            # the rates' extrapolation: a resumed run brackets them as the uninterrupted one
            "growth_past": None if self.growth is None else [(t, r.copy()) for t, r in self.growth._past],
            "onset": None if self.onset is None else self._point_state(self.onset),
            "instantaneous": None if self.instantaneous is None else self._point_state(self.instantaneous),
            "growth_folds": dict(self.growth_folds),
            "growth_unresolved": dict(self.growth_unresolved),
        }

    @staticmethod
    def _point_state(e):
        return {f: getattr(e, f) for f in CriticalPoint.__dataclass_fields__} | {"vector": None}

    def restore_checkpoint(self, state: dict):
        def vec(a):
            if a is None:
                return None
            v = self.analysis.A.createVecRight()
            v.getArray()[:] = a
            return v

        self.events = [CriticalPoint(**(e | {"vector": vec(e["vector"])})) for e in state["events"]]
        self.margin, self.switched = state["margin"], state["switched"]
        self.time, self.bisection_time = state["time"], state["bisection_time"]
        count, values, asym = state["last"]
        self._last = Assessment(count, values, asym)
        modes = state.get("negative_modes")
        self.analysis.negative_modes = None if modes is None else [vec(a) for a in modes]
        self.analysis.negative_count = state.get("negative_count", -1)
        self._growth = state.get("growth")
        if self.growth is not None:
            self.growth._past = list(state.get("growth_past") or [])
        self.growth_folds = dict(state.get("growth_folds", {}))
        self.growth_unresolved = dict(state.get("growth_unresolved", {}))
        for name in ("onset", "instantaneous"):
            e = state.get(name)
            setattr(self, name, None if e is None else CriticalPoint(**e))

    def destroy(self):
        self.analysis.destroy()
        if self.growth is not None:
            self.growth.destroy()


def _finite_or_none(x):
    return float(x) if math.isfinite(x) else None
