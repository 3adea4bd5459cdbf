# Fréedericksz transition and uniform thinning (Section 7.2, Figs 6-8),
# with the options of the published scripts: μ0 = 0.7 MPa, μ_a = μ0/7,
# five Maxwell branches, inertia (ρ = 1100 kg/m³), 200 steps to 12 kV.
case: freedericksz
preset: published
title: Fréedericksz transition, published-script options
material:
  r: 1.5
  theta0: 5.0
geometry:
  Lx: 0.34e-3
  aspect_ratio: 10
  nx: 10
  ny: 4
  cell: quadrilateral
loading:
  rate: 1.0
  phi_max: 12000.0
  steps: 200
numerics:
  quadrature_degree: 4
  inertia: true
