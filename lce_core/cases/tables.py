"""Parameter tables of the paper and of the published scripts (SI units).

Pure data: the presets of `lce_core.params.presets` and the case types'
adjustments (`lce_core.cases`) are built from these.
"""

MU0 = 0.7e6  # Pa, Table 1

# Table 1; μ_a, η0 and γ1 are not in it (see `lce_core.params.presets`)
TABLE1 = {
    "mu0": MU0,
    "bulk_ratio": 1000.0,
    "k1": 0.44e6,
    "k2": 0.1,
    "r": 1.5,
    "theta0": 5.0,
    "frank": 1e-11,
    "a0": 0.075,
    "ap": 0.0,
    "m": 0.3,
    "eps_perp": 7.0,
    "eps_par": 18.5,
    "eta0": 0.0,
    "density": 1100.0,
    "rotational_viscosity": 0.0,
}

TAU = [0.2, 1.0, 6.0, 42.0, 336.0, 2500.0]  # s, Table 2

# Table 2: μ_(i)/μ0, six branches
PAPER_BRANCHES = [{"mu": f * MU0, "tau": t} for f, t in zip([7.206, 4.164, 2.288, 1.047, 0.648, 0.409], TAU)]

# Moduli of the published scripts (MPa): Table 2 times μ0 = 0.7 MPa, first five branches.
PUBLISHED_BRANCHES = [{"mu": v * 1e6, "tau": t} for v, t in zip([5.044, 2.915, 1.601, 0.7327, 0.4539], TAU)]

# The electro-active samples of Section 7 (Figs 4, 6-16)
ELECTRIC_GEOMETRY = {
    "Lx": 0.34e-3,
    "aspect_ratio": 10.0,
    "nx": 10,
    "ny": 4,
    "cell": "quadrilateral",
    "electrode_height": 0.5,
    "grading": 1.0,
}
ELECTRIC_LOADING = {"rate": 1.0, "phi_max": 12e3, "steps": 200}

# The bilayers of the published scripts (Sections 7.3, 7.4)
PUBLISHED_BILAYER_MATERIAL = {"mu0": 1.56e6, "mu_a": 1.56e6 / 16.0, "a0": 0.08, "k1": 0.0, "k2": 0.0}
