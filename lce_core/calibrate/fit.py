"""Fit Maxwell-branch moduli (and optionally relaxation times) to uniaxial data.

Data: a CSV with columns `stretch` [1], `engineering_stress` [Pa],
`strain_rate` [1/s] and `theta0` [deg], one row per measured point, any number
of curves (one per strain rate and θ0). The model is the material-point
uniaxial driver (`MaterialPoint.uniaxial`), i.e. the solver's constitutive code
without a mesh. Parameters are fitted in log space (positivity) by
`scipy.optimize.least_squares` on stress residuals scaled by the largest
measured stress.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from lce_core.calibrate.material_point import MaterialPoint
from lce_core.params.case import Case, ParameterError

COLUMNS = ("stretch", "engineering_stress", "strain_rate", "theta0")


def read_data(path) -> pd.DataFrame:
    try:
        df = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise ParameterError(f"cannot read data file {path}: {exc}") from None
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise ParameterError(f"{path}: missing column(s) {', '.join(missing)}; required: {', '.join(COLUMNS)}")
    return df


class UniaxialFit:
    def __init__(self, case: Case, data: pd.DataFrame, fit_tau=False, substeps=2):
        self.case = case
        self.data = data
        self.fit_tau = fit_tau
        self.mp = MaterialPoint(case, 1)
        self.mu0 = case.material["mu0"]
        self.groups = []
        for (rate, th0), g in data.groupby(["strain_rate", "theta0"]):
            g = g.sort_values("stretch")
            lam = g["stretch"].to_numpy()
            # model stretches: the data points refined by `substeps`, starting at λ = 1
            grid = np.unique(np.concatenate([[1.0], np.linspace(1.0, lam.max(), substeps * len(lam) + 1), lam]))
            self.groups.append((rate, th0, grid, lam, g["engineering_stress"].to_numpy()))
        self.scale = float(np.abs(data["engineering_stress"]).max())
        self.evaluations = 0

    def _set(self, x):
        nb = len(self.mp.viscous.branches)
        mu = np.exp(x[:nb])
        tau = np.exp(x[nb:]) if self.fit_tau else [t for _, t in self.mp.viscous.branches]
        self.mp.viscous.branches = [(m, t) for m, t in zip(mu, tau)]

    def residuals(self, x):
        self._set(x)
        self.evaluations += 1
        out = []
        for rate, th0, grid, lam, sig in self.groups:
            stress, _ = self.mp.uniaxial(grid, rate, theta0=th0)
            out.append((np.interp(lam, grid, stress) - sig) / self.scale)
        return np.concatenate(out)

    def initial(self):
        x = [math.log(m) for m, _ in self.mp.viscous.branches]
        if self.fit_tau:
            x += [math.log(t) for _, t in self.mp.viscous.branches]
        return np.array(x)

    def run(self, x0=None, **kw):
        sol = least_squares(self.residuals, self.initial() if x0 is None else x0, x_scale=1.0, diff_step=1e-6, **kw)
        self._set(sol.x)
        branches = [{"mu": float(m * self.mu0), "tau": float(t)} for m, t in self.mp.viscous.branches]
        return branches, sol
