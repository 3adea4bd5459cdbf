"""Uniaxial driver and fit: trends of Fig 5, and recovery of known branch moduli."""

import numpy as np
import pandas as pd
import pytest

from lce_core.calibrate.fit import UniaxialFit
from lce_core.calibrate.material_point import MaterialPoint
from lce_core.params.case import build_case


@pytest.fixture(scope="module")
def uniaxial():
    case = build_case({"case": "uniaxial", "preset": "paper"})
    return case, MaterialPoint(case, 1)


def test_uniaxial_response_trends_of_fig5(uniaxial):
    """Higher rate → higher stress; θ0 = 60° shows a softer (semi-soft) response than θ0 = 0."""
    case, mp = uniaxial
    lam = np.linspace(1.0, 2.0, 41)
    fast, _ = mp.uniaxial(lam, 0.1, theta0=45.0)
    slow, _ = mp.uniaxial(lam, 0.001, theta0=45.0)
    assert np.all(fast[1:] > slow[1:])
    s0, _ = mp.uniaxial(lam, 0.01, theta0=0.0)
    s60, res = mp.uniaxial(lam, 0.01, theta0=60.0)
    assert s60[20] < 0.8 * s0[20]
    theta = np.degrees(res["g"][:, 0, 5])
    assert np.all(np.diff(theta) <= 1e-9) and theta[-1] < 40.0  # the director turns toward the stretch


def test_fit_recovers_branch_moduli_from_synthetic_data():
    truth = [{"mu": 2.0e6, "tau": 1.0}, {"mu": 0.5e6, "tau": 20.0}]
    case = build_case({"case": "uniaxial", "preset": "paper", "material": {"branches": truth}})
    mp = MaterialPoint(case, 1)
    rows = []
    for rate in (0.1, 0.01):
        lam = np.linspace(1.02, 1.8, 14)
        grid = np.unique(np.concatenate([[1.0], np.linspace(1.0, 1.8, 29), lam]))
        stress, _ = mp.uniaxial(grid, rate, theta0=30.0)
        for l_, s_ in zip(lam, np.interp(lam, grid, stress)):
            rows.append({"stretch": l_, "engineering_stress": s_, "strain_rate": rate, "theta0": 30.0})
    data = pd.DataFrame(rows)
    start = build_case(
        {
            "case": "uniaxial",
            "preset": "paper",
            "material": {"branches": [{"mu": 1.0e6, "tau": 1.0}, {"mu": 1.0e6, "tau": 20.0}]},
        }
    )
    fit = UniaxialFit(start, data)
    branches, sol = fit.run()
    assert [b["mu"] for b in branches] == pytest.approx([2.0e6, 0.5e6], rel=1e-3)
