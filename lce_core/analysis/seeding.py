"""Predicted visibility of seeded runs from the other runs of their sweep.

A sweep that holds a path (every override equal but the imperfection's) perfect and seeded
predicts each seeded run from that path, never from the run itself (but its seed):

- `superposed_visible`: the perfect run's forced mid-line amplitudes plus the seed grown at
  its growth rates (predicted_from = perfect run and seed; also rate_predicted_*);
- `linear_response_visible`: the perfect run plus the path's response to a seed of the same
  shape at most a `RESPONSE_RATIO`-th as large, scaled to the seed (predicted_from = linear
  response), which takes precedence;
- `response_ladder`: the same linear response for the seeds of `LADDER` that were not run, a
  map over the path axes × seed shape × seed amplitude in the sweep's dataset.

lce_core.cases.visibility has the formulas and docs/stability.md the physics.
"""

from __future__ import annotations

import json

import numpy as np

from lce_core.cases.visibility import linear_response_visible, seeds_vector, superposed_visible
from lce_core.study.sweeps import axis_name

RESPONSE_RATIO = 10  # a linear-response seed is at most this fraction of the seed it predicts
LADDER = (1e-4, 1e-3, 1e-2, 2e-2, 5e-2)  # seeds [Ly] of the predicted map of a sweep with responses


class SeedPaths:
    """The runs of a sweep with a mid-line, indexed by path: the perfect run and the single-shape
    seeds of each."""

    def __init__(self, runs, hist):
        self._usable = [
            (run, h, seeds_vector(json.loads(h.attrs["parameters_json"])))
            for run, h in zip(runs, hist)
            if "midline_deflection" in h and h.sizes.get("time", 0) > 1
        ]

    @staticmethod
    def path(run) -> dict:
        return {k: v for k, v in run.get("overrides", {}).items() if not k.startswith("imperfection.")}

    @staticmethod
    def _n_perturbing(h) -> int:  # imperfection entries that perturb anything (an amplitude of 0 is none)
        return sum(float(e.get("amplitude", 0)) > 0 for e in json.loads(h.attrs.get("param_imperfection", "[]")))

    def _on(self, run):
        return [(h, e) for r, h, e in self._usable if self.path(r) == self.path(run)]

    def perfect(self, run):
        """The history of the perfect run on `run`'s path, or None."""
        return next((h for h, _ in self._on(run) if self._n_perturbing(h) == 0), None)

    def response(self, run, j: int, largest: float):
        """(ε_ref, history, seeds) of the smallest run on `run`'s path seeded in mode j alone with
        0 < ε_ref ≤ `largest` [Ly], or None."""
        found = [
            (e[j - 1], h, e) for h, e in self._on(run)
            if self._n_perturbing(h) == 1 and np.count_nonzero(e) == 1 and 0 < e[j - 1] <= largest
        ]  # fmt: skip
        return min(found, key=lambda c: c[0]) if found else None


def _scales(h) -> tuple[float, float]:
    """(Ly [m], δ [Ly]) of a run."""
    parameters = json.loads(h.attrs["parameters_json"])
    return h.attrs["param_geometry_Lx"] / h.attrs["param_geometry_aspect_ratio"], float(
        parameters.get("output.visibility_amplitude", 0.1)  # runs from before the field: its default
    )


def _midline(h, seeds, Ly) -> dict:
    """The arrays `superposed_visible` and `linear_response_visible` take, of one history (m, kV)."""
    return {
        "time": h["time"].values, "load": h["phi"].values / 1e3, "x": h["x"].values,
        "deflection": h["midline_deflection"].values, "seeded": np.asarray(seeds, float) * Ly,
        "rates": h["growth_rates"].values if "growth_rates" in h else None,
        "modes": h["growth_modes"].values if "growth_modes" in h else None,
    }  # fmt: skip


def _responses(paths: SeedPaths, run, eps, Ly) -> dict | None:
    """{mode j: response run as `linear_response_visible` takes it} for every seeded mode of
    `eps` [Ly], each at most a `RESPONSE_RATIO`-th of the seed; None if one is missing."""
    out = {}
    for j in np.flatnonzero(eps) + 1:
        found = paths.response(run, int(j), eps[j - 1] / RESPONSE_RATIO)
        if found is None:
            return None
        e_ref, h, e = found
        out[int(j)] = dict(_midline(h, e, Ly), eps=e_ref * Ly)
    return out


def predict_seeded_runs(rows, runs, hist):
    """predicted_mode / predicted_visible_kV / predicted_from (and rate_predicted_*,
    response_seed_over_Ly) of every seeded run of a sweep with its perfect path, into `rows`."""
    paths = SeedPaths(runs, hist)
    for row, run, h in zip(rows, runs, hist):
        if "midline_deflection" not in h or h.sizes.get("time", 0) < 2:
            continue
        eps = seeds_vector(json.loads(h.attrs["parameters_json"]))
        ref = paths.perfect(run)
        if not eps.any() or ref is None:
            continue
        Ly, delta = _scales(h)
        perfect = _midline(ref, np.zeros_like(eps), Ly)
        if perfect["rates"] is not None:
            mode, v = superposed_visible(perfect, eps * Ly, delta * Ly)
            row.update(predicted_mode=mode, predicted_visible_kV=v, predicted_from="perfect run and seed")
            row.update(rate_predicted_mode=mode, rate_predicted_visible_kV=v)
        responses = _responses(paths, run, eps, Ly)
        if responses:
            mode, v = linear_response_visible(perfect, responses, eps * Ly, delta * Ly)
            row.update(predicted_mode=mode, predicted_visible_kV=v, predicted_from="linear response")
            row.update(response_seed_over_Ly=max(float(r["eps"]) / Ly for r in responses.values()))


def response_ladder(ds, runs, hist, axes):
    """response_predicted_mode / response_predicted_visible_kV (path axes × seed_shape ×
    seed_amplitude) in `ds`: each path's linear response scaled to every seed of `LADDER` in
    each shape it has a response for, whether or not that seed was run. Nothing where the
    sweep holds no perfect run with a response."""
    if not runs:
        return
    paths = SeedPaths(runs, hist)
    seed_keys = [k for k in runs[0].get("overrides", {}) if k.startswith("imperfection.")]
    path_axes = [a for a in axes if not any(axis_name(k) == a for k in seed_keys)]
    values = {a: sorted({r["params"][a] for r in runs}) for a in path_axes}
    n_shapes = 4
    mode = np.full([len(values[a]) for a in path_axes] + [n_shapes, len(LADDER)], np.nan)
    kv = np.full_like(mode, np.nan)
    found = np.zeros(n_shapes, bool)
    done = set()
    for run in runs:
        key = json.dumps(SeedPaths.path(run), sort_keys=True)
        ref = paths.perfect(run)
        if key in done or ref is None:
            continue
        done.add(key)
        Ly, delta = _scales(ref)
        perfect = _midline(ref, np.zeros(n_shapes), Ly)
        at = tuple(values[a].index(run["params"][a]) for a in path_axes)
        for j in range(1, n_shapes + 1):
            for i, eps_j in enumerate(LADDER):
                eps = np.zeros(n_shapes)
                eps[j - 1] = eps_j
                responses = _responses(paths, run, eps, Ly)
                if responses:
                    found[j - 1] = True
                    mode[at + (j - 1, i)], kv[at + (j - 1, i)] = linear_response_visible(
                        perfect, responses, eps * Ly, delta * Ly
                    )
    if not found.any():
        return
    keep = np.flatnonzero(found)
    dims = (*path_axes, "seed_shape", "seed_amplitude")
    for a in path_axes:  # the sweep's dataset has them; a bare one gets them here
        if a not in ds.coords:
            ds.coords[a] = (a, values[a])
    ds.coords["seed_shape"] = (
        "seed_shape",
        [f"mode{j + 1}" for j in keep],
        {"long_name": "clamped-clamped seed shape"},
    )
    ds.coords["seed_amplitude"] = ("seed_amplitude", list(LADDER), {"units": "1 (Ly)", "long_name": "seed amplitude ε"})
    ds["response_predicted_mode"] = (
        dims, mode[..., keep, :],
        {"units": "mode number", "long_name": "first mode predicted to reach δ from the path's linear response to the seed (0: none)"},
    )  # fmt: skip
    ds["response_predicted_visible_kV"] = (
        dims, kv[..., keep, :],
        {"units": "kV", "long_name": "voltage where the predicted mode reaches δ, from the path's linear response to the seed"},
    )  # fmt: skip
