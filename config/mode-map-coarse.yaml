# The mode map from the perfect bilayer on a coarse mesh (56 × 4): which buckling mode
# becomes visible first (mid-line amplitude δ = 0.1 Ly) over ramp rate × electrode height ×
# Lx/Ly, with the growth rates of the two fastest modes. The quick look at config/mode-map.yaml
# (140 × 10, seeds of 1e-4 to 1e-2 Ly as well: hours on two cores).
#   snakemake --cores 2 --configfile config/mode-map-coarse.yaml
results: results/mode-map-coarse
ranks: 1
voltage_points: 201

sweeps:
  visible_map:
    case: config/cases/buckling-mode2.yaml
    set:
      geometry.nx: 56
      geometry.ny: 4
      loading.steps: 120
      loading.phi_max: 5400.0
      numerics.stability: inertia
      numerics.growth_rates: true
      numerics.branch_switching: false
      numerics.stop_at: visible
    grid:
      loading.rate: [10.0, 1.0, 0.1, 0.01]
      geometry.electrode_height: [0.3333333333333333, 0.5, 0.6666666666666666]
      geometry.aspect_ratio: [10.0, 14.0]

figures:
  visible_map: {kind: visible_mode_map, sweeps: [visible_map], title: "Visible mode of the perfect bilayer (coarse)"}
  visible_map_amplitudes: {kind: mode_amplitudes, sweeps: [visible_map], title: "Mode amplitudes (coarse)"}
