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
  projected on the first eight clamped-clamped beam eigenmodes (Euler-Bernoulli;
  fewer where the sampling has under four points a half-wave); the mode number
  is the one whose squared normalized coefficient (its share of ||w||^2) is at
  least 0.8, else MIXED_MODE (-3): no single mode describes w. Post hoc it is
  taken at the first step where the amplitude reaches half its maximum (the
  formed buckle).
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


MODE_SHAPES = 8  # clamped-clamped shapes a deflection is projected on (fewer where the sampling is coarse)
REPORTED_COEFFICIENTS = 4  # coefficients returned: tables and attributes compare them element by element
SINGLE_MODE_SHARE = 0.8  # one shape carrying this share of ||w||^2 gives the mode number
SAMPLES_PER_HALF_WAVE = 4  # a shape is resolved by the sampling when it has this many samples per half-wave
MIXED_MODE = -3  # mode "number" of a deflection no single clamped-clamped shape dominates


def clamped_roots(n_modes):
    """β_n L, n = 1..n_modes: the roots of cos βL cosh βL = 1 (βL > 0), by Newton from the
    asymptote (n + 1/2)π, which is within 1.8e-2 of the first root and 3e-9 of the sixth."""
    roots = []
    for n in range(1, n_modes + 1):
        b = (n + 0.5) * math.pi
        for _ in range(50):
            # cos b - 1/cosh b: the same roots, without cosh b's overflow of the product
            step = (math.cos(b) - 1.0 / math.cosh(b)) / (-math.sin(b) + math.tanh(b) / math.cosh(b))
            b -= step
            if abs(step) < 1e-14 * b:
                break
        roots.append(b)
    return np.array(roots)


def clamped_modes(x, length, n_modes=4):
    """Clamped-clamped Euler-Bernoulli beam eigenmodes sampled at x (n_modes, len(x))."""
    s = np.asarray(x, float) / length
    modes = []
    for bl in clamped_roots(n_modes):
        # cosh z - cos z - σ (sinh z - sin z) with σ = (cosh βL - cos βL)/(sinh βL - sin βL)
        # written as e^-z + (1 - σ) sinh z - cos z + σ sin z: cosh z - σ sinh z cancels
        # to ~e^-z from values ~e^βL/2 (βL = 26.7 at n = 8 would lose 11 digits)
        one_minus_sigma = (math.cos(bl) - math.sin(bl) - math.exp(-bl)) / (math.sinh(bl) - math.sin(bl))
        sigma = 1.0 - one_minus_sigma
        z = bl * s
        modes.append(np.exp(-z) + one_minus_sigma * np.sinh(z) - np.cos(z) + sigma * np.sin(z))
    return np.array(modes)


def resolved_modes(n_samples, n_modes=MODE_SHAPES):
    """How many of the first n_modes clamped-clamped shapes n_samples evenly spaced points
    resolve: shape n has half-waves of about L/(n + 1/2), each to carry
    SAMPLES_PER_HALF_WAVE samples (four times the Nyquist rate: the sampled extrema
    within 8 % of the shape's, so a mode number is not read from an aliased shape);
    at least one."""
    n = int((n_samples - 1) / SAMPLES_PER_HALF_WAVE - 0.5)
    return max(1, min(n_modes, n))


def buckling_mode(x, w, n_modes=MODE_SHAPES, n_reported=REPORTED_COEFFICIENTS):
    """Mode number (1-based) of w(x) on clamped-clamped modes, and its normalized coefficients.

    w is projected on the first n_modes shapes the sampling resolves
    (`resolved_modes`); coefficient k is (w, m_k)/(||w|| ||m_k||), so its square is
    the share of ||w||^2 in shape k. The mode number is the shape with the largest
    share if that share is at least SINGLE_MODE_SHARE, else MIXED_MODE (no single
    mode describes w); 0 if w vanishes. Returned coefficients: the first n_reported
    (NaN for shapes not resolved), a fixed length whatever the sampling.
    """
    x, w = np.asarray(x, float), np.asarray(w, float)
    coef = np.full(n_reported, np.nan)
    if not np.any(np.abs(w) > 0):
        coef[:] = 0.0
        return 0, coef
    length = x[-1] - x[0]
    modes = clamped_modes(x - x[0], length, resolved_modes(x.size, n_modes))
    c = np.array([np.trapezoid(w * m, x) / np.sqrt(np.trapezoid(m * m, x)) for m in modes])
    c /= np.sqrt(np.trapezoid(w * w, x))
    k = min(n_reported, c.size)
    coef[:k] = c[:k]
    best = int(np.argmax(c**2))
    mode = best + 1 if c[best] ** 2 >= SINGLE_MODE_SHARE else MIXED_MODE
    return mode, coef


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
