# Every sweep behind the paper's figures, on the published meshes and steps.
#   snakemake --cores 2 --configfile config/paper.yaml
results: results/paper
ranks: 1
voltage_points: 201

sweeps:
  # The bilayer sweeps whose figures need no per-step spectrum assess stability by
  # the inertia count alone (critical points, their modes and branch switching are
  # the same as with `eigen`, which also records the lowest eigenpairs of every
  # step and, from them, the stability margin of a run without a crossing):
  # fig16_rate keeps `eigen` for its eigenvalue paths. The maps over electrode
  # height × Lx/Ly × ramp rate have a target of their own: config/mode-map.yaml.
  fig7_theta0:
    case: config/cases/freedericksz-published.yaml
    grid: {material.theta0: [5.0, 30.0, 45.0, 60.0]}
  fig7_r:
    case: config/cases/freedericksz-published.yaml
    grid: {material.r: [1.5, 1.7, 1.9, 2.1, 2.3]}
  fig8_rate:
    case: config/cases/freedericksz-published.yaml
    grid: {loading.rate: [10.0, 1.0, 0.1, 0.01]}
  fig10_r:
    case: config/cases/bending-published.yaml
    set: {numerics.stability: inertia}
    grid: {material.r: [1.5, 1.7, 1.9, 2.1, 2.3]}
  fig10_theta0:
    case: config/cases/bending-published.yaml
    set: {numerics.stability: inertia}
    grid: {material.theta0: [5.0, 30.0, 45.0, 60.0]}
  fig11_rate:
    case: config/cases/bending-published.yaml
    set: {numerics.stability: inertia}
    grid: {loading.rate: [10.0, 1.0, 0.1, 0.01]}
  fig13_r:
    case: config/cases/buckling-published.yaml
    set: {numerics.stability: inertia}
    grid: {material.r: [1.5, 1.7, 1.9, 2.1, 2.3]}
  fig13_theta0:
    case: config/cases/buckling-published.yaml
    set: {numerics.stability: inertia}
    grid: {material.theta0: [5.0, 30.0, 45.0, 60.0]}
  fig15_rate:
    case: config/cases/buckling-published.yaml
    set: {numerics.stability: inertia}
    grid: {loading.rate: [10.0, 1.0, 0.1, 0.01]}
  fig16_rate:
    # with growth rates of the two fastest modes (docs/stability.md, the rate operator),
    # on the nominal steps (growth-resolving steps would multiply them past the buckle)
    case: config/cases/buckling-mode2.yaml
    set: {numerics.growth_rates: true, numerics.growth_step_fraction: 0.0}
    grid: {loading.rate: [10.0, 1.0, 0.1, 0.01]}
  fig5_uniaxial:
    case: config/cases/uniaxial-paper.yaml
    grid: {material.theta0: [0.0, 30.0, 45.0, 60.0], loading.strain_rate: [0.1, 0.01, 0.001]}

figures:
  fig5_uniaxial: {kind: stress_stretch, sweeps: [fig5_uniaxial], title: "Uniaxial tension (Fig 5)"}
  fig7_freedericksz: {kind: voltage_response, sweeps: [fig7_theta0, fig7_r], title: "Fig 7"}
  fig8_freedericksz_rate: {kind: voltage_response, sweeps: [fig8_rate], title: "Fig 8"}
  fig10_bending: {kind: voltage_response, sweeps: [fig10_r, fig10_theta0], responses: [lambda1, tip_rotation], title: "Fig 10"}
  fig11_bending_rate: {kind: voltage_response, sweeps: [fig11_rate], title: "Fig 11"}
  fig13_buckling: {kind: voltage_response, sweeps: [fig13_r, fig13_theta0], responses: [lambda1, midline_amplitude], title: "Fig 13"}
  fig15_buckling_rate: {kind: voltage_response, sweeps: [fig15_rate], title: "Fig 15"}
  fig16_buckling_rate: {kind: voltage_response, sweeps: [fig16_rate], title: "Fig 16"}
  fig16_eigenvalues: {kind: eigenvalue_paths, sweeps: [fig16_rate], title: "Fig 16 case: lowest eigenvalues"}
  fig16_growth: {kind: growth_rates, sweeps: [fig16_rate], title: "Fig 16 case: growth rates of the fastest modes"}

snapshots:
  fig6_snapshots: {sweep: fig7_theta0, run: theta0~5, loads: [0.0, 3.5, 4.5, 5.5, 7.0, 8.2], title: "Fig 6"}
  fig9_snapshots: {sweep: fig11_rate, run: rate~1, title: "Fig 9"}
  fig12_snapshots: {sweep: fig15_rate, run: rate~1, title: "Fig 12"}
  fig14_snapshots: {sweep: fig16_rate, run: rate~10, title: "Fig 14"}

# Convergence of the thresholds (workflow/rules/convergence.smk): the published
# mesh (or step count) of each case, coarser and finer levels; the published
# level is the run of the sweeps above (same case), computed once.
convergence:
  freedericksz_mesh:
    case: config/cases/freedericksz-published.yaml
    levels:
      - {geometry.nx: 5, geometry.ny: 2}
      - {geometry.nx: 10, geometry.ny: 4}      # published
      - {geometry.nx: 20, geometry.ny: 8}
      - {geometry.nx: 40, geometry.ny: 16}
    thresholds: [freedericksz_onset_kV, freedericksz_mid_kV, freedericksz_complete_kV, collapse_kV]
  freedericksz_steps:
    case: config/cases/freedericksz-published.yaml
    levels:
      - {loading.steps: 100}
      - {loading.steps: 200}                   # published
      - {loading.steps: 400}
    thresholds: [freedericksz_mid_kV, collapse_kV]
  bending_mesh:
    case: config/cases/bending-published.yaml
    set: {numerics.stability: inertia}   # as the sweeps, which share the published level
    levels:
      - {geometry.nx: 40, geometry.ny: 4}
      - {geometry.nx: 80, geometry.ny: 8}      # published (triangles)
      - {geometry.nx: 160, geometry.ny: 16}    # with γ1 = 0 its director fold (~2.7 kV) is near-singular: full Newton diverged there
    thresholds: ["rotation_reversals_kV[0]", "rotation_reversals_kV[1]", critical_kV, collapse_kV]
  buckling_mesh:
    case: config/cases/buckling-published.yaml
    set: {numerics.stability: inertia}   # as the sweeps, which share the published level
    levels:
      - {geometry.nx: 50, geometry.ny: 5}
      - {geometry.nx: 100, geometry.ny: 10}    # published
      - {geometry.nx: 150, geometry.ny: 15}
    thresholds: [buckling_critical_kV, critical_kV, critical_mode, buckling_mode, collapse_kV]
  buckling_mode2_mesh:
    case: config/cases/buckling-mode2.yaml
    levels:
      - {geometry.nx: 70, geometry.ny: 5}
      - {geometry.nx: 140, geometry.ny: 10}    # the shipped mesh (the paper's: 126 x 9)
      - {geometry.nx: 210, geometry.ny: 15}
    thresholds: [critical_kV, critical_mode, buckling_critical_kV, buckling_mode, collapse_kV]

# Curve comparisons (workflow/rules/comparison.smk): the two volumetric
# formulations on the published bending mesh and two refinements, against
# three-field on the finest. γ1 = 1000 Pa·s (a director viscosity, as in the
# buckling cases) so that every level passes the director fold near 2.7 kV.
comparisons:
  bending_formulations:
    case: config/cases/bending-published.yaml
    set: {material.rotational_viscosity: 1000.0, loading.phi_max: 4500.0, loading.steps: 150, numerics.stability: "off"}
    runs:
      two-field-80x8: {numerics.formulation: two-field}            # published mesh
      three-field-80x8: {numerics.formulation: three-field}
      two-field-160x16: {numerics.formulation: two-field, geometry.nx: 160, geometry.ny: 16}
      three-field-160x16: {numerics.formulation: three-field, geometry.nx: 160, geometry.ny: 16}
      two-field-320x32: {numerics.formulation: two-field, geometry.nx: 320, geometry.ny: 32}
      three-field-320x32: {numerics.formulation: three-field, geometry.nx: 320, geometry.ny: 32}
      # cells 4x smaller at the clamp and the electrodes, where two-field's in-cell volume change sits
      two-field-160x16-graded: {numerics.formulation: two-field, geometry.nx: 160, geometry.ny: 16, geometry.grading: 4.0}
      three-field-160x16-graded: {numerics.formulation: three-field, geometry.nx: 160, geometry.ny: 16, geometry.grading: 4.0}
    reference: three-field-320x32
    curves: [tip_rotation, theta, lambda1]
    up_to: [2.5, 3.0, 3.5, 4.0, 4.5]
