"""When a growing buckling mode becomes visible: predicted from its growth rate, observed on the mid-line.

A mode k seeded with amplitude ε_k (in Ly) and growing at s_k(t) [1/s] has
grown by the factor exp A_k(t), A_k(t) = ∫ s_k dt from where its growth
began; it is visible once its amplitude reaches δ (in Ly), where
A_k = ln(δ/ε_k). The predicted observed mode is the first to get there. On a
ramp V(t) = V̇ t the visible voltage therefore moves with the seed like
V̇ ln(1/ε)/s_k: straight against ln ε, with the growth rate in its slope.

Observed: the mid-line deflection w(x, t) projected on the clamped–clamped
shapes (each scaled to max |φ| = 1, so a coefficient is the mode's amplitude);
a mode is visible at the first load where its amplitude reaches δ.

Pure numpy on the history's arrays: no dolfinx.
"""

from __future__ import annotations

import json
import math

import numpy as np

from lce_core.cases.thresholds import clamped_modes


def modal_amplitudes(x, deflection, n_modes: int = 4) -> np.ndarray:
    """Least-squares amplitudes (time, n_modes) of w(x, t) on the clamped–clamped shapes
    φ_1 … φ_n_modes scaled to max |φ| = 1, in the units of `deflection`."""
    x = np.asarray(x, float)
    shapes = clamped_modes(x - x[0], x[-1] - x[0], n_modes)
    shapes /= np.max(np.abs(shapes), axis=1, keepdims=True)
    w = np.atleast_2d(np.asarray(deflection, float))
    amps, *_ = np.linalg.lstsq(shapes.T, w.T, rcond=None)
    return amps.T


def shape_amplitudes(x, deflection, seeded=None, n_modes: int = 4) -> np.ndarray:
    """Amplitudes (time, n_modes) of the clamped–clamped modes in the mid-line's shape: the
    displacement's `modal_amplitudes` plus `seeded` (a geometric seed's amplitude of each mode,
    `seeds_vector`, in the deflection's units), the seed being part of the shape but not of
    the displacement."""
    amps = modal_amplitudes(x, deflection, n_modes)
    if seeded is not None:
        amps = amps + np.asarray(seeded, float)[None, :n_modes]
    return amps


def _crossing(load, y, level) -> float:
    """The load where y(load) first reaches `level` (linear between the two steps), NaN if never."""
    above = np.flatnonzero(np.asarray(y) >= level)
    if above.size == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(load[0])
    y0, y1 = y[i - 1], y[i]
    return float(load[i - 1] + (level - y0) / (y1 - y0) * (load[i] - load[i - 1]))


def observed_visible(load, x, deflection, delta: float, n_modes: int = 4, seeded=None) -> tuple[int, float]:
    """(mode, load) of the first mode whose mid-line amplitude reaches `delta` (units of
    `deflection`); (0, NaN) if none does. The amplitude is that of the mid-line's shape, the
    displacement's `modal_amplitudes` plus `seeded` (the seed's amplitude of each mode, as
    `seeds_vector`, in the same units): a geometric seed is part of the shape but not of
    the displacement. It grows exponentially, so the crossing is interpolated in log amplitude."""
    amps = np.abs(shape_amplitudes(x, deflection, seeded, n_modes))
    best = (0, math.nan)
    tiny = 1e-300
    for k in range(n_modes):
        v = _crossing(load, np.log(np.maximum(amps[:, k], tiny)), math.log(delta))
        if math.isfinite(v) and not v >= best[1]:
            best = (k + 1, v)
    return best


def amplification(time, rates, modes, k: int) -> np.ndarray:
    """A_k(t) = ∫ s_k dt [1] along the history: s_k is the recorded growth rate of the
    slot labelled mode k at each step (0 where no growing slot carries that label)."""
    rates, modes = np.asarray(rates, float), np.asarray(modes)
    s = np.where((modes == k) & np.isfinite(rates) & (rates > 0), rates, 0.0).max(axis=1)
    t = np.asarray(time, float)
    return np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(t))])


def predicted_visible(load, time, rates, modes, seeds: dict, delta: float) -> tuple[int, float]:
    """(mode, load) of the first seeded mode predicted to reach `delta`: A_k = ln(δ/ε_k),
    with `seeds` {mode k: ε_k} in the units of `delta`; (0, NaN) if none gets there."""
    best = (0, math.nan)
    for k, eps in seeds.items():
        if not eps > 0:
            continue
        if eps >= delta:
            v = float(load[0])
        else:
            v = _crossing(load, amplification(time, rates, modes, k), math.log(delta / eps))
        if math.isfinite(v) and not v >= best[1]:
            best = (int(k), v)
    return best


def superposed_visible(perfect: dict, eps, delta: float, n_modes: int = 4) -> tuple[int, float]:
    """(mode, load) of the first mode predicted to reach `delta` once the perfect case is seeded
    with `eps`, by linear superposition about the perfect case's path:
    P_k(t) = a_k(t) + ε_k exp A_k(t).

    a_k is the perfect run's mid-line amplitude of mode k (what the loading itself forces:
    on the Fig 16 case the θ0 tilt drives mode 2 and the bilayer's asymmetry mode 1), ε_k
    exp A_k the seed grown at the perfect run's growth rates (`amplification`). Without a
    forced part this is A_k = ln(δ/ε_k) (`predicted_visible`). `perfect` holds the arrays
    time, load, x, deflection, rates and modes of the perfect run; `eps` the seed's
    amplitude of each mode and `delta` in the deflection's units. (0, NaN) if no mode gets
    there before the perfect run ends.
    """
    t = np.asarray(perfect["time"], float)
    forced = modal_amplitudes(perfect["x"], perfect["deflection"], n_modes)
    eps = np.asarray(eps, float)
    best = (0, math.nan)
    for k in range(n_modes):
        eps_k = float(eps[k]) if k < eps.size else 0.0
        grown = eps_k * np.exp(amplification(t, perfect["rates"], perfect["modes"], k + 1)) if eps_k else 0.0
        amp = np.abs(forced[:, k] + grown)
        v = _crossing(perfect["load"], np.log(np.maximum(amp, 1e-300)), math.log(delta))
        if math.isfinite(v) and not v >= best[1]:
            best = (k + 1, v)
    return best


def linear_response_visible(perfect: dict, responses: dict, eps, delta: float, n_modes: int = 4) -> tuple[int, float]:
    """(mode, load) of the first mode predicted to reach `delta` once the perfect case is seeded
    with `eps`, from the path's linear response to each seeded shape:
    P_k(V) = a_k(V) + Σ_j (ε_j / ε_ref,j) (b_k^(j)(V) − a_k(V)).

    a_k is the perfect run's shape amplitude of mode k, b_k^(j) that of a run on the same path
    seeded with a small ε_ref,j in shape j alone (the seed itself included in both), so
    (b^(j) − a)/ε_ref,j is the derivative of the path with respect to that seed. Unlike
    ε_k exp ∫ s_k dt (`superposed_visible`) it holds what a geometric seed does besides
    starting the growth: the load keeps acting on the crooked shape, before the onset
    (quasi-static amplification) and after it, and a seed in one beam shape loads the
    others. `perfect` holds load, x and deflection; `responses` {shape j: dict with eps (in
    the deflection's units), load, x, deflection, seeded (the `seeds_vector` in those units)};
    `eps` the seeds of modes 1 … in the deflection's units. The prediction ends with the
    shorter of the runs: (0, NaN) if no mode gets there before.
    """
    load = np.asarray(perfect["load"], float)
    base = shape_amplitudes(perfect["x"], perfect["deflection"], None, n_modes)
    total = base.copy()
    end = load[-1]
    eps = np.asarray(eps, float)
    for j, eps_j in enumerate(eps, start=1):
        if not eps_j:
            continue
        ref = responses[j]
        ref_load = np.asarray(ref["load"], float)
        b = shape_amplitudes(ref["x"], ref["deflection"], ref["seeded"], n_modes)
        b_on_load = np.column_stack([np.interp(load, ref_load, b[:, k]) for k in range(n_modes)])
        total += (eps_j / float(ref["eps"])) * (b_on_load - base)
        end = min(end, ref_load[-1])
    keep = load <= end
    best = (0, math.nan)
    for k in range(n_modes):
        amp = np.abs(total[keep, k])
        v = _crossing(load[keep], np.log(np.maximum(amp, 1e-300)), math.log(delta))
        if math.isfinite(v) and not v >= best[1]:
            best = (k + 1, v)
    return best


def seeds(parameters: dict) -> dict:
    """{mode n: ε_n} of a run's geometric mode-shape imperfections (fractions of Ly; entries
    of one shape add)."""
    out: dict = {}
    for entry in parameters.get("imperfection") or []:
        shape = str(entry.get("shape", ""))
        if entry.get("kind") == "geometric" and shape.startswith("mode") and float(entry.get("amplitude", 0)) > 0:
            n = int(shape[len("mode") :])
            out[n] = out.get(n, 0.0) + float(entry["amplitude"])
    return out


def seeds_vector(parameters: dict, n_modes: int = 4) -> np.ndarray:
    """The seed amplitude of modes 1 … n_modes (fractions of Ly; 0 where unseeded): `seeds` as an array."""
    out = np.zeros(n_modes)
    for n, eps in seeds(parameters).items():
        if n <= n_modes:
            out[n - 1] = eps
    return out


def visibility_thresholds(ds, load) -> dict:
    """observed_mode / observed_visible_kV from the mid-line, and, with growth rates and a
    seeded mode, predicted_mode / predicted_visible_kV (`load` in kV)."""
    parameters = json.loads(ds.attrs["parameters_json"])
    delta = float(parameters.get("output.visibility_amplitude", 0.1))  # runs from before the field: its default
    Ly = ds.attrs["param_geometry_Lx"] / ds.attrs["param_geometry_aspect_ratio"]
    mode, v = observed_visible(
        load, ds["x"].values, ds["midline_deflection"].values, delta * Ly, seeded=seeds_vector(parameters) * Ly
    )
    out = {"observed_mode": mode, "observed_visible_kV": v}
    seeded = seeds(parameters)
    if "growth_rates" in ds and seeded:
        mode, v = predicted_visible(
            load, ds["time"].values, ds["growth_rates"].values, ds["growth_modes"].values, seeded, delta
        )
        out.update(predicted_mode=mode, predicted_visible_kV=v, predicted_from="seed alone")
    return out
