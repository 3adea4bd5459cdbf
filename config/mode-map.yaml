# The mode map from seeds (Figs 14, 16): which buckling mode becomes visible first, over
# ramp rate × electrode height × Lx/Ly × seed shape × seed amplitude ε (140 × 10 mesh).
#   snakemake --cores 2 --configfile config/mode-map.yaml
# Each path is run perfect, with a 1e-5 Ly seed of each shape (its linear response, which
# predicts the map for every seed of lce_core.analysis.seeding.LADDER, 1e-4 … 5e-2 Ly) and
# with a 1e-2 Ly seed of each shape (observed, the check): 120 runs, about 2.5 hours on two
# cores (docs/performance.md), a target of its own. config/mode-map-corners.yaml is its
# corners (40 runs), the default sweep (config/config.yaml, `seeded_quick`) a quick coarse
# variant, config/seeded.yaml the Fig 16 case with and without director viscosity. Settings as in config/seeded.yaml:
# growth rates, growth-resolving steps, no branch switching, each run ending once a mode
# is visible (δ = output.visibility_amplitude).
results: results/mode-map
ranks: 1
voltage_points: 201

sweeps:
  critical_map:
    # the critical point and mode of the step tangent (docs/stability.md) over the same
    # paths, perfect; a run ends there (24 runs, about 12 min on two cores)
    case: config/cases/buckling-mode2.yaml
    set: {numerics.stop_at: critical}
    grid:
      loading.rate: [10.0, 1.0, 0.1, 0.01]
      geometry.electrode_height: [0.3333333333333333, 0.5, 0.6666666666666666]
      geometry.aspect_ratio: [10.0, 14.0]
  seeded_map:
    case: config/cases/buckling-mode2.yaml
    set:
      numerics.stability: inertia
      numerics.growth_rates: true
      numerics.branch_switching: false
      numerics.stop_at: visible
      imperfection.0.kind: geometric
    grid:
      loading.rate: [10.0, 1.0, 0.1, 0.01]
      geometry.electrode_height: [0.3333333333333333, 0.5, 0.6666666666666666]
      geometry.aspect_ratio: [10.0, 14.0]
      imperfection.0.shape: [mode1, mode2]
      imperfection.0.amplitude: [0.0, 0.00001, 0.01]

figures:
  critical_map: {kind: mode_map, sweeps: [critical_map], title: "Critical mode from the tangent"}
  seeded_mode_map: {kind: seeded_mode_map, sweeps: [seeded_map], title: "Visible mode from a seed: observed and predicted from the linear response"}
