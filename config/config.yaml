# Quick default sweep: every case type on coarse meshes (about 2 minutes on 2 cores).
# config/paper.yaml holds the full sweeps behind the paper's figures.
results: results
ranks: 1                  # MPI ranks per simulation
voltage_points: 121       # points of the common load axis in the datasets

sweeps:
  freedericksz_theta0:
    case: config/cases/freedericksz-published.yaml
    set: {loading.phi_max: 10000.0, loading.steps: 125}
    grid: {material.theta0: [5.0, 30.0, 45.0, 60.0]}
  freedericksz_r:
    case: config/cases/freedericksz-published.yaml
    set: {loading.phi_max: 10000.0, loading.steps: 125}
    grid: {material.r: [1.5, 1.9, 2.3]}
  freedericksz_rate:
    case: config/cases/freedericksz-published.yaml
    set: {loading.phi_max: 10000.0, loading.steps: 125}
    grid: {loading.rate: [10.0, 1.0, 0.1, 0.01]}
  bending_rate:
    case: config/cases/bending-published.yaml
    set: {geometry.nx: 40, geometry.ny: 4, geometry.cell: quadrilateral, loading.steps: 60, loading.phi_max: 4500.0}
    grid: {loading.rate: [1.0, 0.1]}
  buckling_r:
    case: config/cases/buckling-published.yaml
    set: {geometry.nx: 40, geometry.ny: 4, loading.steps: 60}
    grid: {material.r: [1.5, 2.1]}
  buckling_modes:
    # mode selection from the tangent (Figs 14, 16) on a coarse mesh: ramp rate × electrode height
    case: config/cases/buckling-mode2.yaml
    set: {geometry.nx: 56, geometry.ny: 4, loading.steps: 120, loading.phi_max: 5400.0}
    grid: {loading.rate: [10.0, 0.01], geometry.electrode_height: [0.3333333333333333, 0.5]}
  seeded_quick:
    # the visible mode from a seed (config/seeded.yaml, coarse): the perfect case, the 1e-5 Ly
    # mode-1 seed whose linear response predicts larger ones, and a mode-1 seed of 1e-3 Ly, at
    # the fast and the slow ramp, each ending once a mode is visible
    case: config/cases/buckling-mode2.yaml
    set: {geometry.nx: 56, geometry.ny: 4, loading.steps: 120, loading.phi_max: 5400.0, numerics.stability: inertia,
          numerics.growth_rates: true, numerics.branch_switching: false, numerics.stop_at: visible,
          imperfection.0.kind: geometric, imperfection.0.shape: mode1}
    grid: {loading.rate: [10.0, 0.01], imperfection.0.amplitude: [0.0, 0.00001, 0.001]}
  uniaxial:
    case: config/cases/uniaxial-paper.yaml
    set: {loading.steps: 30, geometry.nx: 10, geometry.ny: 2}
    grid: {material.theta0: [0.0, 45.0], loading.strain_rate: [0.1, 0.01]}

figures:
  fig5_uniaxial:
    kind: stress_stretch
    sweeps: [uniaxial]
    title: "Uniaxial tension (Fig 5)"
  fig7_freedericksz:
    kind: voltage_response
    sweeps: [freedericksz_theta0, freedericksz_r]
    title: "Fréedericksz transition: θ0 and r (Fig 7)"
  fig8_freedericksz_rate:
    kind: voltage_response
    sweeps: [freedericksz_rate]
    title: "Fréedericksz transition: ramp rate (Fig 8)"
  fig11_bending_rate:
    kind: voltage_response
    sweeps: [bending_rate]
    responses: [lambda1, theta, tip_rotation]
    title: "Bilayer bending: ramp rate (Fig 11)"
  fig13_buckling:
    kind: voltage_response
    sweeps: [buckling_r]
    responses: [lambda1, theta, midline_amplitude]
    title: "Clamped-clamped buckling: r (Fig 13)"
  mode_map:
    kind: mode_map
    sweeps: [buckling_modes]
    title: "Critical mode from the tangent, Lx/Ly = 14 (coarse; Figs 14, 16)"
  seeded_amplitudes:
    kind: mode_amplitudes
    sweeps: [seeded_quick]
    title: "Mode amplitudes of the mid-line shape, perfect and seeded (coarse; Figs 14, 16)"
  buckling_eigenvalues:
    kind: eigenvalue_paths
    sweeps: [buckling_modes]
    title: "Lowest eigenvalues of the quasi-static Hessian (coarse)"

snapshots:
  fig6_freedericksz_snapshots:
    sweep: freedericksz_theta0
    run: theta0~5
    loads: [0.0, 3.5, 4.5, 5.5, 7.0, 8.2]
    title: "Fréedericksz transition and thinning, θ0 = 5° (Fig 6)"
  fig9_bending_snapshots:
    sweep: bending_rate
    run: rate~1
    title: "Bilayer bending, rate 1 (Fig 9)"

# Regression of the threshold table: `snakemake --cores 2 regress` compares
# results/thresholds.csv with the reference of this sweep, regenerated only on
# purpose (`make reference MSG="why"`, logged in tests/reference/CHANGELOG.md).
regression:
  reference: tests/reference/thresholds.csv
  # not thresholds: the number of accepted steps follows the step control; a run
  # that ends differently shows in `status` and `final_load`
  # margin_*: where the lowest eigenvalue of a stable state is smallest, a
  # diagnostic of imperfect bifurcations; on a flat eigenvalue path (a
  # cantilever's soft mode) its voltage is ill-conditioned, so it is not regressed
  ignore: [steps, margin_kV, margin_stretch, margin_mode]
  # passes when |new - ref| <= abs + rel·|ref|, abs in the threshold's unit; a
  # column not listed here is compared exactly and reported as such
  tolerances:
    status: exact                         # kind of ending: completed, diverged, collapsed, unstable, failed
    final_load: {rel: 0.02}               # kV (stretch in tension); a collapse moves by about a step
    freedericksz_onset_kV: {abs: 0.02}    # interpolated between 80 V steps
    freedericksz_mid_kV: {abs: 0.02}
    freedericksz_complete_kV: {abs: 0.03}
    buckling_critical_kV: {abs: 0.1}      # a recorded step (100 V on the coarse mesh)
    buckling_mode: exact
    mode_coefficients: {abs: 0.05}        # each projection coefficient of the formed buckle
    max_deflection_over_Ly: {rel: 0.1}    # at the last step, so it follows final_load
    rotation_reversals_kV: {abs: 0.08}    # each reversal, a recorded step (75 V)
    n_rotation_reversals: exact
    stress_at_final_stretch_Pa: {rel: 0.01}
    critical_kV: {abs: 0.01}              # from the tangent, bisected to 0.2 % or 5 V
    critical_stretch: {abs: 1.0e-4}
    critical_mode: exact
    instability: exact                    # buckling, pullin, director-fold or none
    observed_mode: exact                  # the first mode whose mid-line amplitude reaches δ Ly
    observed_visible_kV: {abs: 0.1}       # interpolated between recorded steps
    predicted_mode: exact                 # the first mode predicted to reach δ (predicted_from says how)
    predicted_visible_kV: {abs: 0.1}
    predicted_from: exact                 # seed alone, perfect run and seed, or linear response
    rate_predicted_mode: exact            # the perfect run's amplitudes plus the seed grown at its rates
    rate_predicted_visible_kV: {abs: 0.1}
    response_seed_over_Ly: exact          # the smaller seed whose linear response predicts the run
    onset_kV: {abs: 0.01}                 # from the rate operator's counts, bisected like critical_kV
    onset_mode: exact
    instantaneous_kV: {abs: 0.01}
    instantaneous_mode: exact
    step_resolution_kV: {abs: 0.01}
    step_resolution_mode: exact

