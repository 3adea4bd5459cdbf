# The mode map at its corners, checked against seeded runs (Figs 14, 16): the fast and the
# slow ramp × the lowest and highest electrode × the shorter and the longer strip, each path
# run perfect, seeded with 1e-5 Ly in mode-1 and in mode-2 shape (its linear response, from
# which every seed of lce_core.analysis.seeding.LADDER is predicted) and seeded with 1e-2 Ly
# in each shape (observed, the check).
#   snakemake --cores 2 --configfile config/mode-map-corners.yaml
# 40 runs, about 50 min on two cores (docs/performance.md). config/mode-map.yaml is the
# whole map (4 rates × 3 heights × 2 ratios × 2 shapes × 3 seeds), hours on two cores.
# Settings as in config/seeded.yaml: growth rates, growth-resolving steps, no branch
# switching, each run ending once a mode is visible (δ = output.visibility_amplitude).
results: results/mode-map-corners
ranks: 1
voltage_points: 201

sweeps:
  corners:
    case: config/cases/buckling-mode2.yaml
    set:
      numerics.stability: inertia
      numerics.growth_rates: true
      numerics.branch_switching: false
      numerics.stop_at: visible
      imperfection.0.kind: geometric
    grid:
      loading.rate: [10.0, 0.01]
      geometry.electrode_height: [0.3333333333333333, 0.6666666666666666]
      geometry.aspect_ratio: [10.0, 14.0]
      imperfection.0.shape: [mode1, mode2]
      imperfection.0.amplitude: [0.0, 0.00001, 0.01]

figures:
  corners_mode_map: {kind: seeded_mode_map, sweeps: [corners], title: "Visible mode at the map's corners: observed and predicted"}
