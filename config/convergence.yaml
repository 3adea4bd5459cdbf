# Quick convergence studies and a formulation comparison on coarse meshes (about
# 3.5 minutes on 2 cores):
#   snakemake --cores 2 --configfile config/convergence.yaml
# Each study runs its case on the levels (coarse to fine) and writes
# results/convergence-quick/convergence/<study>.csv (+ .units.json, .png): every
# threshold per level, its relative change, the observed order p from the three
# finest levels and the Richardson-extrapolated value. The comparison writes
# results/convergence-quick/comparisons/<name>.csv (+ .units.json, .png): the
# curve gaps of each run from the reference run and each run's localisation
# record. config/paper.yaml holds the studies on the published meshes.
results: results/convergence-quick
ranks: 1
voltage_points: 121
figures: {}

convergence:
  freedericksz_mesh:
    # Fréedericksz transition and the corner-cell collapse (10.8 kV on the published 10×4)
    case: config/cases/freedericksz-published.yaml
    set: {loading.steps: 150}                   # 80 V steps to 12 kV
    levels:
      - {geometry.nx: 5, geometry.ny: 2}
      - {geometry.nx: 10, geometry.ny: 4}       # published
      - {geometry.nx: 20, geometry.ny: 8}
      # 40 x 16 diverges at 4.89 kV (Newton stalls at |R| = 1.2e-5, just above numerics.newton_stall_tol)
    thresholds: [freedericksz_onset_kV, freedericksz_mid_kV, freedericksz_complete_kV, collapse_kV]
  freedericksz_steps:
    # time-step refinement on the published mesh (the 150-step level is the published-mesh level above)
    case: config/cases/freedericksz-published.yaml
    levels:
      - {loading.steps: 75}
      - {loading.steps: 150}
      - {loading.steps: 300}
    thresholds: [freedericksz_mid_kV, collapse_kV]
  bending_mesh:
    # reversal voltages of the tip rotation, instability from the tangent, collapse (coarse quads)
    case: config/cases/bending-published.yaml
    set: {geometry.cell: quadrilateral, loading.phi_max: 5400.0, loading.steps: 72}   # 75 V steps
    levels:
      - {geometry.nx: 40, geometry.ny: 4}
      - {geometry.nx: 60, geometry.ny: 6}
      - {geometry.nx: 80, geometry.ny: 8}
    thresholds: ["rotation_reversals_kV[0]", "rotation_reversals_kV[1]", critical_kV, collapse_kV]
  buckling_mesh:
    # post-hoc buckling voltage, critical voltage from the tangent and the collapse (100 V steps)
    case: config/cases/buckling-published.yaml
    set: {loading.steps: 60}
    levels:
      - {geometry.nx: 40, geometry.ny: 4}
      - {geometry.nx: 60, geometry.ny: 6}       # diverges at 4.76 kV, after the buckle: no collapse_kV
      - {geometry.nx: 80, geometry.ny: 8}
      # 20 x 2 buckles first in mode 2 (5.02 kV from the tangent): not yet in the asymptotic range
    thresholds: [buckling_critical_kV, critical_kV, critical_mode, collapse_kV]

comparisons:
  bending_formulations:
    # two-field against three-field on coarse quadrilaterals (75 V steps), against
    # three-field on the finest; γ1 = 1000 Pa·s carries every level through the director fold
    case: config/cases/bending-published.yaml
    set: {geometry.cell: quadrilateral, material.rotational_viscosity: 1000.0, loading.phi_max: 4500.0,
          loading.steps: 60, numerics.stability: "off"}
    runs:
      two-field-40x4: {numerics.formulation: two-field, geometry.nx: 40, geometry.ny: 4}
      three-field-40x4: {numerics.formulation: three-field, geometry.nx: 40, geometry.ny: 4}
      two-field-80x8: {numerics.formulation: two-field}
      three-field-80x8: {numerics.formulation: three-field}
      two-field-160x16: {numerics.formulation: two-field, geometry.nx: 160, geometry.ny: 16}
      three-field-160x16: {numerics.formulation: three-field, geometry.nx: 160, geometry.ny: 16}
    reference: three-field-160x16
    curves: [tip_rotation, theta, lambda1]
    up_to: [2.5, 3.0, 3.5, 4.0, 4.5]
