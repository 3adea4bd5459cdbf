"""Thresholds and modes from response curves (numpy only, no dolfinx).

Algorithms (each tested on synthetic curves in tests/test_analysis.py):

- Fréedericksz transition, from θ(φ) with initial angle θ0: the director turns
  toward the field (along y), and since n and -n are one director the target is
  the field direction nearest θ0, θt = 90° + k·180° (θ0 = 120° turns down to
  90°, θ0 = -30° to -90°; `field_direction`). With the span θt - θ0 (signed):
  onset where (θ - θ0)/span first reaches `onset_fraction` (5 %),
  mid-transition 1/2, completion `complete_fraction` (95 %). Crossings are
  linearly interpolated between recorded steps; NaN if never reached, and when
  θ0 is already along the field (span 0). Where θ0 is perpendicular to it (0°,
  ±180°: both directions are as near) the span's sign is the one the curve turns.
- Buckling critical voltage, from a response r(φ) (the mid-line amplitude
  max|u_y|): the abrupt change of slope, i.e. the start of the contiguous
  range of slopes above 20 % of the steepest slope of the jump.
- Buckling mode: the mid-line deflection w(x) of a clamped-clamped beam is
  projected on the clamped-clamped beam eigenmodes (Euler-Bernoulli); the mode
  number is the one with the largest normalized coefficient, taken at the
  first step where the amplitude reaches half its maximum (the formed buckle).
- Bending reversals: voltages where the tip rotation changes direction, i.e.
  interior extrema of rotation(φ) whose swing on both sides exceeds `min_swing`.
"""

from __future__ import annotations

import math

import numpy as np


def first_crossing(x, y, level):
    """Smallest x where y first reaches `level` from below (linear interpolation)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    above = np.nonzero(y >= level)[0]
    if above.size == 0:
        return float("nan")
    i = above[0]
    if i == 0:
        return float(x[0])
    x0, x1, y0, y1 = x[i - 1], x[i], y[i - 1], y[i]
    return float(x0 + (level - y0) * (x1 - x0) / (y1 - y0))


def field_direction(theta0):
    """The field direction (90° + k·180°) nearest the director angle θ0 [deg]; where
    two are equally near (θ0 = 0°, ±180°), the one above θ0."""
    return 90.0 + 180.0 * math.floor((theta0 - 90.0) / 180.0 + 0.5)


def freedericksz_thresholds(phi, theta, theta0, onset_fraction=0.05, complete_fraction=0.95):
    """Onset, mid-transition and completion voltages (units of `phi`) from θ(φ) [deg],
    as fractions of the turn from θ0 to the nearest field direction (module text)."""
    dtheta = np.asarray(theta, float) - theta0
    span = field_direction(theta0) - theta0
    if abs(abs(span) - 90.0) < 1e-9 and dtheta.size:
        # θ0 perpendicular to the field: it turns either way, the curve says which
        span = math.copysign(90.0, dtheta[np.argmax(np.abs(dtheta))])
    if abs(span) < 1e-9:
        nan = float("nan")
        return {"onset": nan, "mid": nan, "complete": nan}
    progress = dtheta / span
    return {
        "onset": first_crossing(phi, progress, onset_fraction),
        "mid": first_crossing(phi, progress, 0.5),
        "complete": first_crossing(phi, progress, complete_fraction),
    }


def slope_change(phi, response, fraction=0.2):
    """Start of the abrupt rise of a response r(φ): the jump's steepest point is found,
    and the critical φ is where the contiguous run of slopes above `fraction` of
    that steepest slope begins. Smooth pre-buckling growth (much smaller slopes)
    is not mistaken for the jump."""
    phi, r = np.asarray(phi, float), np.abs(np.asarray(response, float))
    if phi.size < 3 or not np.any(r > 0):
        return float("nan")
    slope = np.gradient(r, phi)
    k = int(np.argmax(slope))
    j = k
    while j > 0 and slope[j - 1] > fraction * slope[k]:
        j -= 1
    return float(phi[j])


_BETA_L = np.array([4.730040745, 7.853204624, 10.995607838, 14.137165491, 17.278759657])


def clamped_modes(x, length, n_modes=4):
    """Clamped-clamped Euler-Bernoulli beam eigenmodes sampled at x (n_modes, len(x))."""
    s = np.asarray(x, float) / length
    modes = []
    for bl in _BETA_L[:n_modes]:
        sigma = (np.cosh(bl) - np.cos(bl)) / (np.sinh(bl) - np.sin(bl))
        z = bl * s
        modes.append(np.cosh(z) - np.cos(z) - sigma * (np.sinh(z) - np.sin(z)))
    return np.array(modes)


def buckling_mode(x, w, n_modes=4):
    """Mode number (1-based) and normalized coefficients of w(x) on clamped-clamped modes."""
    x, w = np.asarray(x, float), np.asarray(w, float)
    if not np.any(np.abs(w) > 0):
        return 0, np.zeros(n_modes)
    length = x[-1] - x[0]
    modes = clamped_modes(x - x[0], length, n_modes)
    coef = np.array([np.trapezoid(w * m, x) / np.sqrt(np.trapezoid(m * m, x)) for m in modes])
    coef /= np.sqrt(np.trapezoid(w * w, x))
    return int(np.argmax(np.abs(coef)) + 1), coef


def direction_changes(phi, rotation, min_swing=1.0):
    """Voltages where rotation(φ) turns (interior extrema with swings ≥ min_swing)."""
    phi, r = np.asarray(phi, float), np.asarray(rotation, float)
    out = []
    i_ext, direction = 0, 0
    for i in range(1, r.size):
        if direction >= 0 and r[i] > r[i_ext]:
            i_ext, direction = i, 1 if r[i] - r[0] >= min_swing or direction == 1 else direction
        elif direction <= 0 and r[i] < r[i_ext]:
            i_ext, direction = i, -1 if r[0] - r[i] >= min_swing or direction == -1 else direction
        if direction == 1 and r[i_ext] - r[i] >= min_swing:
            out.append(float(phi[i_ext]))
            direction, i_ext = -1, i
        elif direction == -1 and r[i] - r[i_ext] >= min_swing:
            out.append(float(phi[i_ext]))
            direction, i_ext = 1, i
    return out
