"""Threshold and mode algorithms on synthetic curves with known answers."""

import numpy as np
import pytest

from lce_core.cases.thresholds import (
    buckling_mode,
    clamped_modes,
    direction_changes,
    freedericksz_thresholds,
    slope_change,
)


def test_freedericksz_thresholds_of_a_tanh_transition():
    phi = np.linspace(0, 10, 401)
    theta0 = 5.0
    theta = theta0 + (90 - theta0) * 0.5 * (1 + np.tanh((phi - 5.0) / 0.5))
    th = freedericksz_thresholds(phi, theta, theta0)
    assert th["mid"] == pytest.approx(5.0, abs=1e-3)
    # tanh crossing of 5 % and 95 % levels: 5 ± 0.5 artanh(0.9)
    assert th["onset"] == pytest.approx(5.0 - 0.5 * np.arctanh(0.9), abs=2e-3)
    assert th["complete"] == pytest.approx(5.0 + 0.5 * np.arctanh(0.9), abs=2e-3)


def test_freedericksz_thresholds_are_nan_when_the_director_never_turns():
    phi = np.linspace(0, 5, 50)
    assert np.isnan(freedericksz_thresholds(phi, np.full(50, 5.0), 5.0)["onset"])


def test_slope_change_finds_the_kink_of_a_piecewise_response():
    phi = np.linspace(0, 6, 241)
    r = np.where(phi < 4.2, 1e-3 * phi, 1e-3 * 4.2 + 0.5 * (phi - 4.2))
    assert slope_change(phi, r) == pytest.approx(4.2, abs=0.05)


def test_slope_change_ignores_smooth_growth_before_the_jump():
    """Exponential pre-buckling growth, a dip, then the jump (as a bilayer with r = 2.1 does)."""
    phi = np.linspace(0, 6, 301)
    r = 1e-3 * np.exp(phi) * (phi < 3.7) + 1e-3 * np.exp(3.7) * np.exp(-(phi - 3.7)) * (phi >= 3.7)
    r = r + np.where(phi > 4.9, 0.4 * (1 - np.exp(-(phi - 4.9) / 0.2)), 0.0)
    assert slope_change(phi, r) == pytest.approx(4.9, abs=0.05)


def test_buckling_mode_identifies_clamped_modes():
    x = np.linspace(0, 3.4, 101)
    m = clamped_modes(x, 3.4)
    assert buckling_mode(x, m[0])[0] == 1
    assert buckling_mode(x, 0.3 * m[0] + m[1])[0] == 2
    assert buckling_mode(x, -m[2] + 0.2 * m[1])[0] == 3


def test_direction_changes_of_a_two_sided_bending_history():
    phi = np.linspace(0, 6, 601)
    rot = np.where(phi < 2, -5 * phi, np.where(phi < 3, -10 + 30 * (phi - 2), 20 - 40 * (phi - 3)))
    turns = direction_changes(phi, rot)
    assert turns == pytest.approx([2.0, 3.0], abs=0.02)
