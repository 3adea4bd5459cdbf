# The coarse regression sweep: every case type on a coarse mesh with few steps, each
# run reaching the thresholds its case type produces, small enough for `make test`
# (tests/test_regression.py recomputes it, about 40 s on one core, and compares the
# table with tests/reference/thresholds-coarse.csv with the tolerances of
# config/config.yaml's regression section). A workflow config as well:
#   snakemake --cores 2 --configfile tests/reference/coarse.yaml   # → results/coarse/thresholds.csv
# Regenerated with the default sweep's reference by `make reference MSG="why"`.
results: results/coarse
ranks: 1
voltage_points: 121
figures: {}
sweeps:
  # onset, mid-transition, completion; θ0 = -30° and 120° turn toward -90° and 90°
  # (the mirror images of 30° and 60°, whose thresholds they share)
  coarse_freedericksz:
    case: config/cases/freedericksz-published.yaml
    set: {loading.phi_max: 8000.0, loading.steps: 100, output.fields: false}
    grid: {material.theta0: [5.0, 30.0, -30.0, 60.0, 120.0]}
  # two rotation reversals (Fig 9) on 20x2 quadrilaterals
  coarse_bending:
    case: config/cases/bending-published.yaml
    set:
      geometry.nx: 20
      geometry.ny: 2
      geometry.cell: quadrilateral
      loading.steps: 40
      loading.phi_max: 4000.0
      output.fields: false
    grid: {loading.rate: [1.0]}
  # the tangent's critical point (mode 1), branch switching (the case file's), a second
  # critical point (mode 2), and the post-hoc buckling voltage and mode of the buckle
  coarse_buckling:
    case: config/cases/buckling-published.yaml
    set:
      geometry.nx: 40
      geometry.ny: 4
      loading.steps: 40
      loading.phi_max: 4400.0
      output.midline_points: 41
      output.fields: false
    grid: {material.r: [1.5]}
  # stress at the final stretch, across and along the director
  coarse_uniaxial:
    case: config/cases/uniaxial-paper.yaml
    set: {geometry.nx: 10, geometry.ny: 2, loading.steps: 20, loading.stretch_max: 2.0, output.fields: false}
    grid: {material.theta0: [0.0, 45.0], loading.strain_rate: [0.1]}
  # Euler critical stretch of the clamped strip, L/h = 20: mode 1, and mode 2 with
  # mid-span held (past 2.05 times the first critical shortening)
  coarse_compression:
    case: config/cases/euler-strip.yaml
    set: {loading.shortening: 0.0236, loading.steps: 28, numerics.critical_rtol: 1.0e-5, output.fields: false}
    grid: {geometry.hold_midspan: [false, true]}
