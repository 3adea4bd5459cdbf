# Which buckling mode the Fig 16 case shows, from a seed (docs/stability.md, "The visible mode").
#   snakemake --cores 2 --configfile config/seeded.yaml
# The Fig 16 case (Lx/Ly 14, y_e Ly/3, r 1.5, θ0 5°) seeded with a clamped-clamped mode
# shape of amplitude ε Ly, at the fast and the slow ramp, without director viscosity (the
# paper's equations) and with γ1 = 1000 Pa·s. Each run resolves the growth of its fastest
# mode (numerics.growth_step_fraction, default 0.2) and ends once a mode is visible
# (it stops at twice δ = output.visibility_amplitude = 0.1 Ly), so thresholds.csv holds
# the observed mode and voltage of every run and its predicted ones: from the path's linear
# response to a 1e-5 Ly seed of the same shape (predicted_*), and from the perfect run's
# forced amplitudes plus the seed grown at its growth rates (rate_predicted_*). Branch
# switching is off: the seed, not the bisected eigenvector, starts the buckle.
results: results/seeded
ranks: 1
voltage_points: 201

sweeps:
  seeded:
    case: config/cases/buckling-mode2.yaml
    set: &seeded
      numerics.stability: inertia
      numerics.growth_rates: true
      numerics.branch_switching: false
      numerics.stop_at: visible
      imperfection.0.kind: geometric
    grid:
      loading.rate: [10.0, 0.01]
      material.rotational_viscosity: [0.0, 1000.0]
      imperfection.0.shape: [mode1, mode2]
      # 0: the perfect case on the same path; 1e-5: the linear-response seed, from which
      # the prediction of every larger seed of its shape is scaled (docs/stability.md)
      imperfection.0.amplitude: &amplitudes [0.0, 0.00001, 0.0001, 0.001, 0.01]
  seeded_halved:
    # every seed with the nominal steps halved (400 instead of 200 to 9 kV)
    case: config/cases/buckling-mode2.yaml
    set:
      <<: *seeded
      loading.steps: 400
    grid:
      loading.rate: [10.0, 0.01]
      material.rotational_viscosity: [0.0, 1000.0]
      imperfection.0.shape: [mode1, mode2]
      imperfection.0.amplitude: *amplitudes

  seeded_quartered:
    # the slow ramp once more with 800 nominal steps: there the path converges at first
    # order in the step (docs/stability.md), so 200 → 400 moves a visible voltage by ~1 %
    # and 400 → 800 by half of that
    case: config/cases/buckling-mode2.yaml
    set:
      <<: *seeded
      loading.steps: 800
    grid:
      loading.rate: [0.01]
      material.rotational_viscosity: [0.0, 1000.0]
      imperfection.0.shape: [mode1, mode2]
      imperfection.0.amplitude: *amplitudes

  seeded_large:
    # how large a mode-2 seed shows mode 2 first: the perfect case forces 0.08-0.09 Ly of
    # mode 2 at 10 1/s by 2.2-2.5 kV, short of δ = 0.1 Ly
    case: config/cases/buckling-mode2.yaml
    set:
      <<: *seeded
    grid:
      loading.rate: [10.0, 0.01]
      material.rotational_viscosity: [0.0, 1000.0]
      imperfection.0.shape: [mode2]
      imperfection.0.amplitude: [0.0, 0.00001, 0.02, 0.05]

figures:
  seeded_modes: {kind: seeded_modes, sweeps: [seeded], title: "Fig 16 case: predicted and observed mode from a seed"}
  seeded_visible: {kind: visible_voltage, sweeps: [seeded], title: "Fig 16 case: visible voltage against the seed"}
  seeded_amplitudes: {kind: mode_amplitudes, sweeps: [seeded_large], title: "Fig 16 case: mode amplitudes, perfect and with large mode-2 seeds"}
  seeded_response: {kind: seed_response, sweeps: [seeded], title: "Fig 16 case: mode-1 response per unit seed against the seed grown at the rates"}
